"""
The installed plant executables, started as a user would, in their own processes.

``tank_plant`` runs with an installed parameters file and a namespace; the
test drives ``inflow``, reads ``level`` and ``state``, calls ``reset`` and
``pause``, and stops it with SIGINT or SIGTERM (exit status 0, no
traceback).  Bad parameters at start end with one ``error:`` line and exit
status 2.  Two namespaced instances run side by side independently.
"""

import signal
import subprocess
import time

from conftest import installed, share
from dynsim_ros.nodes.service_calls import call
from plant_harness import spin_for, spin_until, stamp_ns
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

pytestmark = [pytest.mark.ros, pytest.mark.usefixtures('ros_module')]

#: tank_lab.yaml: area 0.01 m^2, resistance 400 s/m^2, rim 0.4 m, starts empty.
LAB_AREA, LAB_RESISTANCE = 0.01, 400.0


def start(executable, *ros_args):
    """Start an installed executable with ROS arguments; return the process."""
    return subprocess.Popen([installed(executable), '--ros-args', *ros_args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop(proc, sig=signal.SIGINT, timeout=10.0):
    """Send ``sig``; return ``(returncode, stderr)``."""
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        raise AssertionError(f'the node did not stop on {sig!r}:\n{err}')
    return proc.returncode, err


class Client:
    """A test node talking to one plant in namespace ``ns``."""

    def __init__(self, ns, name):
        self.node = Node(name)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.levels, self.states = [], []
        self.subs = [
            self.node.create_subscription(Float64, f'{ns}/level',
                                          lambda m: self.levels.append(m.data), 10),
            self.node.create_subscription(JointState, f'{ns}/state', self.states.append, 10)]
        self.inflow = self.node.create_publisher(Float64, f'{ns}/inflow', 10)
        self.reset = self.node.create_client(Trigger, f'{ns}/reset')
        self.pause = self.node.create_client(SetBool, f'{ns}/pause')

    def spin_until(self, condition, timeout=15.0, what='condition'):
        """Spin until ``condition()``; fail after ``timeout`` s."""
        spin_until(self.executor, condition, timeout, what, step=0.01)

    def spin_for(self, seconds):
        """Spin for ``seconds``."""
        spin_for(self.executor, seconds, step=0.01)

    def connected(self):
        """Return whether the plant's topics and services are matched."""
        return (self.inflow.get_subscription_count() > 0
                and all(s.get_publisher_count() > 0 for s in self.subs)
                and self.reset.service_is_ready() and self.pause.service_is_ready())

    def call(self, client, request):
        """Call a service; return the response."""
        return call(lambda: client.call_async(request),
                    lambda dt: self.executor.spin_once(timeout_sec=dt), 20.0, client.srv_name)

    def close(self):
        """Destroy the node."""
        self.executor.shutdown(timeout_sec=0.0)
        self.node.destroy_node()


def test_tank_plant_with_config_and_namespace():
    """Drive, read, reset, pause and resume a namespaced tank_plant, then Ctrl-C it."""
    proc = start('tank_plant', '--params-file', share('config', 'tank_lab.yaml'),
                 '-r', '__ns:=/cell1')
    client = Client('/cell1', 'console_test_client')
    try:
        client.spin_until(lambda: client.connected() or proc.poll() is not None,
                          what='the plant to come up')
        assert proc.poll() is None, stop(proc)[1]
        # The level topic may connect a moment after the state topic: wait for both.
        client.spin_until(lambda: len(client.states) > 3 and len(client.levels) > 3,
                          what='states and levels')
        # Empty at start: the lab file's initial level (the default would be 1.2192 m).
        assert client.levels[0] == 0.0 and client.states[0].position[0] == 0.0
        inflow = 1e-3
        while not any(m.position[0] > 0.01 for m in client.states):
            client.inflow.publish(Float64(data=inflow))
            client.spin_for(0.05)
            assert len(client.states) < 2000, 'the level does not rise'
        # The derivative published is the lab tank's (F - H/R)/A.
        msg = client.states[-1]
        level = msg.position[0]
        assert msg.velocity[0] == pytest.approx((inflow - level / LAB_RESISTANCE) / LAB_AREA,
                                                rel=1e-9)
        assert client.levels[-1] == pytest.approx(level, abs=0.01)

        count = len(client.states)
        response = client.call(client.reset, Trigger.Request())
        assert response.success
        # States in flight from before the reset may come first: wait for the reset frame.
        client.spin_until(lambda: any(m.position[0] == 0.0 for m in client.states[count:]),
                          what='the empty tank after reset')

        assert client.call(client.pause, SetBool.Request(data=True)).success
        client.spin_for(0.2)
        frozen = len(client.states)
        client.spin_for(0.5)
        assert len(client.states) == frozen, 'states published while paused'
        resumed_at = time.time()
        assert client.call(client.pause, SetBool.Request(data=False)).success
        client.spin_until(lambda: len(client.states) > frozen + 5, what='states after resume')
        first = stamp_ns(client.states[frozen].header.stamp) * 1e-9
        assert abs(first - resumed_at) < 0.5, 'resume did not re-anchor the time'
        stamps = [stamp_ns(m.header.stamp) for m in client.states[frozen:frozen + 6]]
        assert all(b - a == 10_000_000 for a, b in zip(stamps, stamps[1:]))
        code, err = stop(proc, signal.SIGINT)
        assert code == 0, err
        assert 'Traceback' not in err, err
        # The start-up line gives the root error of rk4 at 0.01 s on lambda = -1/(A R):
        # to leading order (lambda h)^4 / 120.
        z = 0.01 / (LAB_AREA * LAB_RESISTANCE)
        reported = float(err.split('root error ')[1].split(';')[0])
        assert reported == pytest.approx(z ** 4 / 120, rel=0.01)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        client.close()


@pytest.mark.parametrize('executable', ['tank_plant', 'two_tank_plant', 'table_plant',
                                        'aircraft_pitch_plant', 'lti_plant'])
def test_sigterm_exits_cleanly(executable):
    """Every plant executable ends on SIGTERM with status 0 and no traceback."""
    proc = start(executable)
    probe = Node('console_sigterm_probe')
    try:
        executor = SingleThreadedExecutor()
        executor.add_node(probe)
        got = []
        probe.create_subscription(JointState, 'state', got.append, 10)
        deadline = time.monotonic() + 15.0
        while not got and time.monotonic() < deadline and proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        assert got, f'{executable} published no state'
        code, err = stop(proc, signal.SIGTERM)
        assert code == 0, err
        assert 'Traceback' not in err, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        probe.destroy_node()


@pytest.mark.parametrize('args,words', [
    (['-p', 'area:=-1.0'], ["'area'", '-1.0', '> 0']),
    (['-p', 'integrator:=rk9'], ["'integrator'", "'rk9'", "'rk4'"]),
    (['-p', 'input_policy:=subframe'], ['subframe', 'rk4']),
    (['-p', 'aera:=1.0'], ["'aera'", 'unknown', 'area']),
    (['-p', 'failsafe_inputs:=[1.0, 2.0]'], ["'failsafe_inputs'", 'one value per input']),
    # the tank's inflow range is [0, max_inflow], max_inflow 10 m^3/s by default
    (['-p', 'failsafe_inputs:=[-1.0]'], ["'failsafe_inputs'", 'inflow: [0, 10]']),
    (['-p', 'step_size:=0.0'], ["'step_size'", '>= 0.0001']),
    (['-p', 'max_catch_up_frames:=0'], ["'max_catch_up_frames'", '>= 1']),
    (['-p', 'resistance:=0.01', '-p', 'integrator:=euler', '-p', 'step_size:=0.1'],
     ['unstable', 'euler', 'allow_unstable']),
])
def test_bad_parameters_at_start(args, words):
    """A bad value at start: one error line naming parameter and range, exit status 2."""
    proc = subprocess.run([installed('tank_plant'), '--ros-args', *args],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith('tank_plant: error: ')
    for word in words:
        assert word in lines[0], lines[0]
    assert 'Traceback' not in proc.stderr


def test_unstable_step_runs_when_allowed():
    """With allow_unstable the same configuration starts (and warns)."""
    proc = start('tank_plant', '-p', 'resistance:=0.01', '-p', 'integrator:=euler',
                 '-p', 'step_size:=0.1', '-p', 'allow_unstable:=true')
    client = Client('', 'console_unstable_client')
    try:
        client.spin_until(lambda: client.states or proc.poll() is not None,
                          what='the plant to publish')
        assert proc.poll() is None
        code, err = stop(proc)
        assert code == 0 and 'unstable' in err, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        client.close()


def test_namespaced_instances_side_by_side():
    """Two tank plants in /cell1 and /cell2 follow their own inflows."""
    procs = [start('tank_plant', '--params-file', share('config', 'tank_lab.yaml'),
                   '-r', f'__ns:=/{ns}') for ns in ('cell1', 'cell2')]
    clients = [Client(f'/{ns}', f'console_side_{ns}') for ns in ('cell1', 'cell2')]
    try:
        for client in clients:
            client.spin_until(client.connected, what='the plants to come up')
        for _ in range(40):
            clients[0].inflow.publish(Float64(data=2e-3))
            clients[1].inflow.publish(Float64(data=0.0))
            for client in clients:
                client.spin_for(0.025)
        for client in clients:
            client.spin_until(lambda c=client: len(c.states) > 10, what='states')
        assert clients[0].states[-1].position[0] > 0.05
        assert clients[1].states[-1].position[0] == 0.0
        for proc in procs:
            code, err = stop(proc)
            assert code == 0 and 'Traceback' not in err, err
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
        for client in clients:
            client.close()
