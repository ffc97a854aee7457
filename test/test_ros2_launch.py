"""
Every shipped launch file under the real ``ros2 launch``, every argument.

Each case runs ``ros2 launch dynsim_ros <scenario>.launch.py ARG:=VALUE ...``
itself, in a ROS domain of its own, several at once.  With
``controller:=external`` the example controller runs beside it
(``examples/hil/pitch_controller.py`` for aircraft_pitch,
``test/external_pid.py`` for the others), and where the clock starts paused
(lockstep with an external controller) the test unpauses it
(``/clock/pause`` false) once the controller's publisher is discovered.
A probe in the same domain then checks that every node is in the graph and
that the loop runs: the plant's ``state`` frames keep coming, measurements
and commands arrive (in lockstep the frames alone: a lockstep plant makes
none without the command of the instant); that their
stamps are on the time the arguments promise (the system clock; the
simulated time of our clock node, which starts at 0; or, with
``use_sim_time:=true clock:=none``, the ``/clock`` that something else
publishes: the probe does, from 1000 s); that ``params_file`` reached the
plant and ``real_time_factor`` the clock (``ros2 param``'s services).  Then
ONE SIGINT goes to the ``ros2 launch`` process only: it must exit 0 with
every process it started reporting "process has finished cleanly".

Trimmed, as stated here: aircraft_pitch runs the full product clock (none,
paced, lockstep) x controller (builtin, external) x use_sim_time (false,
true), with ``real_time_factor:=2.0`` on half of its paced cases and a
``params_file`` on half of all; tank, two_tank and table run three cases
each that together give every value of every argument.  A value that is
not allowed stops the launch with a message naming it.
"""

import os
import re
import signal
import subprocess
import sys
import threading
import time

from builtin_interfaces.msg import Time
from conftest import ctrl_c, kill_with_stacks, LOADED_CATCH_UP, REPO, spare_domains
from dynsim_ros.loop.online.launching import launch_nodes, paused_launch
from dynsim_ros.loop.scenario import load_scenario
import pytest
from rcl_interfaces.srv import GetParameters
from rclpy.clock import Clock as RclClock, ClockType
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data
import ros_probe
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool

pytestmark = pytest.mark.ros_tools('ros2', 'launch_ros')

#: (scenario, clock, controller, use_sim_time, real_time_factor, params_file given).
CASES = [('aircraft_pitch', clock, controller, sim, rate, params)
         for i, (clock, controller, sim) in enumerate(
             (c, k, s) for c in ('none', 'paced', 'lockstep') for k in ('builtin', 'external')
             for s in ('false', 'true'))
         for rate in ['2.0' if clock == 'paced' and i % 2 else '1.0']
         for params in [i % 2 == 0]] + [
    (name, *case) for name in ('tank', 'two_tank', 'table') for case in (
        ('none', 'external', 'true', '1.0', False),
        ('paced', 'builtin', 'false', '0.5', True),
        ('lockstep', 'external', 'false', '1.0', True))]

#: Launches run at once.
PARALLEL = 4

#: No case starts later than this after the first [s]: the cases left are reported as not
#: run, and every case's thread ends before the test does (within the pytest timeout
#: below, above this plus one case's longest waits), never running on into later tests.
START_BUDGET = 300.0

#: Longest waits on a loaded machine [s]: for the loop to run, for launch to stop.
RUN_TIMEOUT, STOP_TIMEOUT = 90.0, 60.0

#: The longest a case can take [s]: its three waits, the stop, the kills and the probe.
CASE_LONGEST = 3 * RUN_TIMEOUT + STOP_TIMEOUT + 60.0

#: Frames and commands that show the loop runs.
FRAMES, COMMANDS = 30, 10

#: Start of the /clock the probe publishes with use_sim_time:=true clock:=none [s].
PROBE_CLOCK = 1000.0

CONTROLLERS = {'aircraft_pitch': REPO / 'examples' / 'hil' / 'pitch_controller.py'}
EXTERNAL_PID = REPO / 'test' / 'external_pid.py'

#: Node name of the external controller: test/external_pid.py's, the example's.
CONTROLLER_NAMES = ('user_pid', 'pitch_controller')


def _seconds(stamp):
    """Return a ``builtin_interfaces/Time`` in seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


class Probe(ros_probe.Probe):
    """A probe in a launch's domain: the plant's frames, measurements, commands."""

    def __init__(self, domain, namespace, lockstep):
        super().__init__('launch_probe', namespace, domain)
        self.stamps, self.commands, self.measurements = [], [], []
        self.node.create_subscription(JointState, 'state',
                                      lambda m: self.stamps.append(_seconds(m.header.stamp)),
                                      qos_profile_sensor_data)
        if lockstep:
            # A lockstep plant makes no frame without the command of the instant, itself
            # made from the measurement: its frames are the proof.
            return
        for topic, got in (('command', self.commands), ('measurement', self.measurements)):
            self.node.create_subscription(Float64, topic, lambda m, got=got: got.append(m.data),
                                          qos_profile_sensor_data)

    def publish_clock(self):
        """Publish ``/clock`` from :data:`PROBE_CLOCK` on, 10 ms per 10 ms (a simulator)."""
        pub = self.node.create_publisher(Clock, '/clock', 10)
        ticks = [0]

        def tick():
            ticks[0] += 1
            ns = int(PROBE_CLOCK * 1e9) + ticks[0] * 10_000_000
            pub.publish(Clock(clock=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)))
        self.node.create_timer(0.01, tick, clock=RclClock(clock_type=ClockType.STEADY_TIME))

    def parameter(self, node, name):
        """Return one parameter's value of ``node`` (its full name)."""
        value = self.call(GetParameters, f'{node}/get_parameters',
                          GetParameters.Request(names=[name])).values[0]
        return {2: value.integer_value, 3: value.double_value}.get(value.type)


def _wait(condition, timeout, what, procs):
    """Wait for ``condition()``; fail naming ``what``, or a process that ended."""
    end = time.monotonic() + timeout
    while not condition():
        for name, proc in procs:
            assert proc.poll() is None, f'{name} ended (status {proc.returncode}) before {what}'
        assert time.monotonic() < end, f'timed out waiting for {what}'
        time.sleep(0.05)


def _run_case(case, tmp):
    """Run one launch case; return None if it kept every promise, else what went wrong."""
    scenario, clock, controller, sim, rate, with_params = case
    label = ' '.join([f'{scenario}.launch.py', f'clock:={clock}', f'controller:={controller}',
                      f'use_sim_time:={sim}', f'real_time_factor:={rate}']
                     + (['params_file:=...'] if with_params else []))
    ((domain, lock),) = spare_domains(1)
    nodes = launch_nodes(scenario, sim, controller, clock, rate)
    plant = next(n for n in nodes if n['executable'].endswith('_plant'))
    plant_fqn = f"{plant['namespace']}/{plant['name']}"
    args = [f'clock:={clock}', f'controller:={controller}', f'use_sim_time:={sim}',
            f'real_time_factor:={rate}']
    if with_params:
        path = tmp / f'{scenario}_{clock}_{controller}_{sim}.yaml'
        path.write_text(f'{plant_fqn}:\n  ros__parameters:\n'
                        f'    max_catch_up_frames: {LOADED_CATCH_UP}\n')
        args.append(f'params_file:={path}')
    # PYTHONFAULTHANDLER: a launch that hangs prints its stacks on SIGABRT (kill_with_stacks).
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_LOG_DIR=str(tmp / 'ros_log'),
               PYTHONUNBUFFERED='1', PYTHONFAULTHANDLER='1')
    stem = re.sub(r'[^\w.-]+', '_', label)
    log = tmp / f'{stem}.launch.log'
    procs, probe = [], None
    try:
        with open(log, 'wb') as out:
            launch = subprocess.Popen(['ros2', 'launch', 'dynsim_ros', f'{scenario}.launch.py',
                                       *args], stdin=subprocess.DEVNULL, stdout=out,
                                      stderr=subprocess.STDOUT, env=env, start_new_session=True)
        procs.append(('ros2 launch', launch))
        sim_time = clock != 'none' or sim == 'true'
        probe = Probe(domain, plant['namespace'], lockstep=clock == 'lockstep')
        if clock == 'none' and sim == 'true':
            probe.publish_clock()
        if controller == 'external':
            script = CONTROLLERS.get(scenario, EXTERNAL_PID)
            # At the scenario's controller period: a lockstep clock counts its commands so.
            period = load_scenario(scenario).sample_time('controller')
            with open(tmp / f'{stem}.controller.log', 'wb') as out:
                procs.append(('controller', subprocess.Popen(
                    [sys.executable, str(script), '--ros-args', '-r',
                     f"__ns:={plant['namespace']}", '-p', f'use_sim_time:={sim_time}',
                     '-p', f'sample_time:={period}'],
                    stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT, env=env)))
        ours = {f"{n['namespace'].rstrip('/')}/{n['name']}" for n in nodes}
        _wait(lambda: ours <= probe.nodes(), RUN_TIMEOUT,
              f'every node of the launch ({sorted(ours)})', procs)
        if paused_launch(clock, controller):
            # The graph settles (doc/scenario.md): the plant's lockstep subscription of the
            # controller's (volatile) command has turned volatile, as loop waits for it.
            # Endpoints are discovered apart from nodes: wait for the plant's and (when it
            # counts commands) the clock's subscription, each of them volatile.
            command = f"{plant['namespace']}/command"
            readers = {(plant['namespace'], plant['name'])}
            if any(p.startswith(command + ':') for p in nodes[0]['parameters'][0].get(
                    'participants', ())):
                readers.add(('/', 'clock'))

            def settled():
                subs = {(sub.node_namespace, sub.node_name): sub.qos_profile.durability
                        for sub in probe.node.get_subscriptions_info_by_topic(command)}
                # ... and the controller's measurement and setpoint subscriptions are known.
                inputs = [{sub.node_name for sub in probe.node.get_subscriptions_info_by_topic(
                    f"{plant['namespace']}/{topic}")} - {'launch_probe'}
                    for topic in ('measurement', 'setpoint')]
                return probe.node.count_publishers(command) > 0 and all(
                    subs.get(reader) == DurabilityPolicy.VOLATILE for reader in readers) and (
                    CONTROLLER_NAMES[scenario in CONTROLLERS] in set.intersection(*inputs))
            _wait(settled, RUN_TIMEOUT, "the graph of the controller's topics", procs)
            # Then a moment for the pairs to match: a measurement sent while the controller's
            # reader was matching was never acknowledged and stalled the clock (2 of 21 runs).
            time.sleep(1.0)
            assert probe.call(SetBool, '/clock/pause', SetBool.Request(data=False)).success
        _wait(lambda: len(probe.stamps) >= FRAMES and (
            clock == 'lockstep' or (len(probe.commands) >= COMMANDS
                                    and len(probe.measurements) >= COMMANDS)), RUN_TIMEOUT,
              f'{FRAMES} plant frames, {COMMANDS} commands and measurements', procs)
        stamps = list(probe.stamps)
        assert stamps[-1] > stamps[0], f'the plant time does not advance: {stamps[:5]}'
        now = time.time()
        if clock != 'none':
            assert stamps[-1] < 1e5, f'stamps not on simulated time: {stamps[-1]}'
        elif sim == 'true':
            assert PROBE_CLOCK <= stamps[0] <= stamps[-1] < PROBE_CLOCK + RUN_TIMEOUT * 2, (
                f"stamps not on the probe's /clock: {stamps[0]}..{stamps[-1]}")
        else:
            assert abs(stamps[-1] - now) < 30.0, f'stamps not on the system clock: {stamps[-1]}'
        if with_params:
            assert probe.parameter(plant_fqn, 'max_catch_up_frames') == LOADED_CATCH_UP
        if clock != 'none':
            assert probe.parameter('/clock', 'real_time_factor') == float(rate)
        ctrl_c(launch)
        try:
            status = launch.wait(STOP_TIMEOUT)
        except subprocess.TimeoutExpired:
            status = 'none (hung, killed)'
        text = log.read_text(errors='replace')
        started = set(re.findall(r'\[INFO\] \[([\w.-]+)\]: process started with pid', text))
        clean = set(re.findall(r'\[INFO\] \[([\w.-]+)\]: process has finished cleanly', text))
        expected = {n['executable'] for n in nodes}
        assert {s.rsplit('-', 1)[0] for s in started} == expected, f'started: {started}'
        assert status == 0 and started == clean and 'Traceback' not in text, (
            f'launch status {status}; not clean: {sorted(started - clean)}\n{text[-3000:]}')
        return None
    except Exception as err:  # noqa: B902 - every failure of a case is reported, none lost
        tail = log.read_text(errors='replace')[-2500:] if log.exists() else ''
        return f'{label}: {type(err).__name__}: {err}\n{tail}'
    finally:
        for name, proc in reversed(procs):
            if proc.poll() is None:
                if name == 'ros2 launch':
                    ctrl_c(proc)
                else:
                    proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(10.0)
                except subprocess.TimeoutExpired:
                    kill_with_stacks(proc)  # launch and the nodes it started
        if probe is not None:
            probe.close()
        lock.close()


@pytest.mark.timeout(START_BUDGET + CASE_LONGEST)
def test_every_launch_file_and_argument(tmp_path):
    """Each case: all processes start, the loop runs, one SIGINT stops everything cleanly."""
    shipped = sorted(p.name[:-len('.launch.py')]
                     for p in (REPO / 'launch').glob('*.launch.py'))
    assert sorted({case[0] for case in CASES}) == shipped
    results = [f'not started within {START_BUDGET:g} s (the cases before took that long)'
               ] * len(CASES)
    pending = list(enumerate(CASES))
    guard = threading.Lock()
    last_start = time.monotonic() + START_BUDGET

    def worker():
        while True:
            with guard:
                if not pending or time.monotonic() > last_start:
                    return
                index, case = pending.pop(0)
            results[index] = _run_case(case, tmp_path)
    threads = [threading.Thread(target=worker) for _ in range(PARALLEL)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    problems = [r for r in results if r is not None]
    assert not problems, f'{len(problems)} of {len(CASES)} cases:\n' + '\n\n'.join(problems)


@pytest.mark.parametrize('args, message', [
    (['clock:=bogus'], "launch argument clock:='bogus' is not allowed: one of none, paced, "
     'lockstep'),
    (['clock:=lockstep', 'real_time_factor:=2.0'], "launch argument real_time_factor:='2.0' "
     'is not allowed with clock:=lockstep: it paces clock:=paced only'),
])
def test_a_value_not_allowed_stops_the_launch(tmp_path, args, message):
    """A value not allowed (or one that would do nothing): launch fails naming the argument."""
    env = dict(os.environ, ROS_LOG_DIR=str(tmp_path))
    proc = subprocess.run(['ros2', 'launch', 'dynsim_ros', 'tank.launch.py', *args],
                          capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode != 0
    assert message in proc.stdout + proc.stderr, proc.stdout + proc.stderr
    assert 'process started' not in proc.stdout + proc.stderr
