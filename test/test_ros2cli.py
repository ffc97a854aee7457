"""
Our executables and nodes under the real ros2cli: run, param, service, topic.

``ros2 run dynsim_ros <executable>`` is stopped as a terminal's Ctrl-C
stops it: one SIGINT to its process group (``ros2 run`` waits for its
child, which gets the signal too).  Every executable that ``ros2 pkg
executables dynsim_ros`` lists is run: a node reaches a running state (it
is in the graph; ``record`` says it records) and exits 0 on SIGINT; a CLI
tool does a quick real job and exits 0.  The ``ros2`` daemon this module
starts is stopped at its end.
"""

from concurrent.futures import ThreadPoolExecutor
import os
import re
import signal
import subprocess
import time

from conftest import LOADED_CATCH_UP, REPO, share
from dynsim_ros.models import MODELS
from dynsim_ros.nodes.entry import MAINS
from dynsim_ros.settings.plant import executable
import pytest
from rclpy.qos import QoSProfile
import ros_probe
from rosgraph_msgs.msg import Clock

pytestmark = pytest.mark.ros_tools('ros2')

#: Longest wait for a node to show in the graph or a command to finish, loaded [s].
TIMEOUT = 90.0

#: The plant the param, service and topic checks use, and its frame period [s].
PLANT_NS, PLANT_STEP = '/cli', 0.02


def ros2(*args, timeout=TIMEOUT):
    """Run ``ros2 ARGS``; return the completed process (text)."""
    return subprocess.run(['ros2', *args], capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


class RosRun:
    """``ros2 run dynsim_ros EXECUTABLE ARGS`` in a process group of its own."""

    def __init__(self, tmp, name, *args):
        self.name = name
        self.log = tmp / f'{name}.{len(list(tmp.iterdir()))}.log'
        with open(self.log, 'wb') as out:
            self.proc = subprocess.Popen(['ros2', 'run', 'dynsim_ros', name, *args],
                                         stdin=subprocess.DEVNULL, stdout=out,
                                         stderr=subprocess.STDOUT, start_new_session=True)

    def output(self):
        """Return what it printed so far."""
        return self.log.read_text(errors='replace')

    def stop(self):
        """Ctrl-C (SIGINT to the group); return (status, output)."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
        try:
            status = self.proc.wait(TIMEOUT)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
            status = 'hung (killed)'
        return status, self.output()


class Probe(ros_probe.Probe):
    """The test's probe: the graph and ``/clock`` (reliable, every tick)."""

    def __init__(self):
        super().__init__('cli_probe')
        self.clock = []
        self.node.create_subscription(Clock, '/clock', lambda m: self.clock.append(
            m.clock.sec + m.clock.nanosec * 1e-9), QoSProfile(depth=100))


def _wait(condition, what, runs=()):
    """Wait for ``condition()``; fail naming ``what`` or a run that ended."""
    end = time.monotonic() + TIMEOUT
    while not condition():
        for run in runs:
            assert run.proc.poll() is None, f'{run.name} ended: {run.output()[-2000:]}'
        assert time.monotonic() < end, f'timed out waiting for {what}'
        time.sleep(0.1)


@pytest.fixture(scope='module')
def probe():
    """Return the probe; at the end, stop the ros2 daemon (ros2 param, service, pkg start it)."""
    made = Probe()
    yield made
    made.close()
    stopped = ros2('daemon', 'stop')
    assert stopped.returncode == 0, stopped.stdout + stopped.stderr


@pytest.fixture(scope='module')
def running(probe, tmp_path_factory):
    """Run a tank plant in /cli (step 0.02 s) and a paused clock by ``ros2 run``."""
    tmp = tmp_path_factory.mktemp('running')
    runs = {'plant': RosRun(tmp, 'tank_plant', '--ros-args', '-r', f'__ns:={PLANT_NS}',
                            '-p', f'step_size:={PLANT_STEP}',
                            '-p', f'max_catch_up_frames:={LOADED_CATCH_UP}'),
            'clock': RosRun(tmp, 'clock', '--ros-args', '-p', 'start_paused:=true')}
    _wait(lambda: {f'{PLANT_NS}/tank', '/clock'} <= probe.nodes(), 'the plant and the clock',
          runs.values())
    yield runs
    stopped = [run.stop() for run in runs.values()]  # all of them, then judge
    for status, output in stopped:
        assert status == 0 and 'Traceback' not in output, output


#: The shipped campaign example; ``campaign FILE --run 0`` is one offline run.
CAMPAIGN = REPO / 'examples' / 'campaign' / 'aircraft_pitch_robustness.yaml'

#: Node executable -> ros2 run arguments after the name (besides --ros-args -r __ns:=...),
#: and the node's name; plants and the FMU come from the registry.
NODE_ARGS = {'sensor': ([], 'sensor'), 'controller': ([], 'controller'),
             'signal': ([], 'signal'), 'clock': ([], 'clock'),
             'plant_host': (['tank:/run_host'], None),
             'loop_host': (['tank_plant'], 'tank')}


def test_every_executable_runs(probe, fmus, tmp_path):
    """Each node executable reaches a running state and exits 0 on Ctrl-C; each CLI tool runs."""
    listed = ros2('pkg', 'executables', 'dynsim_ros')
    assert listed.returncode == 0, listed.stderr
    names = {line.split()[1] for line in listed.stdout.splitlines() if line.strip()}
    nodes = set(MAINS) | {executable(plant) for plant in MODELS}
    tools = {'simulate', 'advise', 'loop', 'report', 'campaign'}
    assert names == nodes | tools, f'ros2 pkg executables: {sorted(names)}'
    runs, expect = [], {}
    for name in sorted(nodes - {'record'}):
        ns = f'/run_{name}'
        args, node = NODE_ARGS.get(name, ([], name[:-len('_plant')]))
        extra = []
        if name == 'lti_plant':
            extra = ['--params-file', share('config', 'lti_first_order.yaml'), '-r',
                     '__node:=lti']
        if name == 'fmu_plant':
            extra = ['-p', f"fmu_path:={fmus['tank_cs']}"]
        # plant_host takes the namespaces from PLANT:NAMESPACE and refuses __ns.
        ros_args = ['-r', f'__ns:={ns}'] if name != 'plant_host' else ['--log-level', 'info']
        runs.append(RosRun(tmp_path, name, *args, '--ros-args', *ros_args, *extra))
        expect[runs[-1]] = f'{ns}/{node}' if node else '/run_host/tank'
    record = RosRun(tmp_path, 'record', '-o', str(tmp_path / 'bag'), '/run_signal/signal')
    runs.append(record)
    try:
        _wait(lambda: set(expect.values()) <= probe.nodes()
              and 'recording into' in record.output(),
              f'every node in the graph ({sorted(set(expect.values()) - probe.nodes())} '
              'missing)', runs)
    finally:
        stopped = [(run.name, *run.stop()) for run in runs]
    bad = [f'{name}: status {status}\n{output[-1500:]}' for name, status, output in stopped
           if status != 0 or 'Traceback' in output]
    assert not bad, '\n'.join(bad)
    bag = tmp_path / 'run'
    # The offline tools at once; then loop alone (a real-time run: its health is judged)
    # and report, which reads the loop's bag.
    with ThreadPoolExecutor() as pool:
        tools = [(argv, pool.submit(ros2, 'run', 'dynsim_ros', *argv)) for argv in (
            ['simulate', 'tank', '--duration', '1'], ['advise', 'tank'],
            ['campaign', str(CAMPAIGN), '--run', '0'])]
        results = [(argv, future.result()) for argv, future in tools]
    results += [(argv, ros2('run', 'dynsim_ros', *argv)) for argv in (
        ['loop', 'tank', '--duration', '1', '--record', str(bag)], ['report', str(bag)])]
    for argv, done in results:
        assert done.returncode == 0 and 'Traceback' not in done.stderr, (
            f'{argv}: status {done.returncode}\n{done.stdout[-1500:]}\n{done.stderr[-1500:]}')


def _param(*args):
    """Run ``ros2 param ARGS``; return its output (asked again while the CLI finds no node)."""
    end = time.monotonic() + TIMEOUT
    while True:
        done = ros2('param', *args)
        # The CLI's own discovery may not have reached the node yet on a loaded machine.
        if 'Node not found' not in done.stderr + done.stdout or time.monotonic() > end:
            return done.stdout + done.stderr
        time.sleep(0.5)


@pytest.mark.parametrize('node, name, value, refused, shown', [
    (f'{PLANT_NS}/tank', 'area', 0.9290304, -1.0, 'cross-sectional area of the tank'),
    ('/clock', 'real_time_factor', 1.0, 0.0, 'simulated seconds per wall second'),
])
def test_param_describe_get_set(running, node, name, value, refused, shown):
    """``ros2 param describe/get/set``: the description, the value, a refusal with its reason."""
    described = _param('describe', node, name)
    assert f'Parameter name: {name}' in described and 'Type: double' in described, described
    assert shown in described, described
    assert f'Double value is: {value}' in _param('get', node, name)
    answer = _param('set', node, name, str(refused))
    # The reason: ours ('... is not allowed: ...') or rclpy's check of the descriptor's range.
    assert 'Setting parameter failed' in answer and name in answer and (
        'allowed' in answer or 'range' in answer), answer
    assert f'Double value is: {value}' in _param('get', node, name)
    assert 'Set parameter successful' in _param('set', node, name, str(value * 2))
    assert f'Double value is: {value * 2}' in _param('get', node, name)


def test_service_call_step_advances_a_paused_clock(running, probe):
    """``ros2 service call /clock/step std_srvs/srv/Trigger``: one tick per call, 0.01 s apart."""
    _wait(lambda: probe.node.count_publishers('/clock') == 1, 'only the paused clock on /clock')
    time.sleep(1.0)
    probe.clock.clear()  # the earlier test's clock ran; this one has published nothing
    for calls in (1, 2, 3):
        done = ros2('service', 'call', '/clock/step', 'std_srvs/srv/Trigger')
        assert done.returncode == 0 and 'success=True' in done.stdout, done.stdout + done.stderr
        _wait(lambda: len(probe.clock) >= calls, f'tick {calls}')
    time.sleep(0.5)
    # The first step publishes the start tick, each next one 0.01 s (step_size) later.
    assert probe.clock == pytest.approx([0.0, 0.01, 0.02], abs=1e-9)


def test_topic_hz_of_a_plant_value(running):
    """``ros2 topic hz`` of the plant's level: near 1 / step_size (bounds for a loaded machine)."""
    proc = subprocess.Popen(['ros2', 'topic', 'hz', f'{PLANT_NS}/level', '--window', '100'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True, stdin=subprocess.DEVNULL)
    time.sleep(8.0)
    os.killpg(proc.pid, signal.SIGINT)
    try:
        output = proc.communicate(timeout=TIMEOUT)[0]
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        output = proc.communicate()[0]
    rates = [float(r) for r in re.findall(r'average rate: ([\d.]+)', output)]
    assert rates, output
    assert 0.5 / PLANT_STEP < rates[-1] < 1.5 / PLANT_STEP, output
