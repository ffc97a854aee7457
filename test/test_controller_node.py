"""Tests of the ``controller`` node over real DDS (in-process nodes and the executable)."""

import math
import signal
import subprocess
import time

from conftest import installed
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from dynsim_ros.nodes.controller_node import ControllerNode
from dynsim_ros.nodes.service_calls import call
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import Float64

pytestmark = pytest.mark.ros


class Probe:
    """A test node around a controller node: publishes inputs, records outputs."""

    def __init__(self, **params):
        self.controller = ControllerNode(parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        self.node = rclpy.create_node('probe')
        self.commands, self.setpoints, self.diagnostics = [], [], []
        self.node.create_subscription(
            Float64, 'command', lambda m: self.commands.append((time.monotonic(), m.data)), 50)
        self.node.create_subscription(
            Float64, 'setpoint', lambda m: self.setpoints.append(m.data), 50)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        self.measurement = self.node.create_publisher(Float64, 'measurement', 10)
        self.setpoint = self.node.create_publisher(Float64, 'setpoint', 10)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.controller)
        self.executor.add_node(self.node)

    def _on_diag(self, msg):
        """Keep the controller's statuses as (level, message, values dict)."""
        for status in msg.status:
            if status.name == '/controller: controller':
                values = {kv.key: kv.value for kv in status.values}
                self.diagnostics.append((status.level, status.message, values))

    def spin_until(self, predicate, timeout=10.0, every=None):
        """Spin both nodes until ``predicate()`` holds; call ``every()`` each round."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if every is not None:
                every()
            self.executor.spin_once(timeout_sec=0.01)
            if predicate():
                return True
        return False

    def spin_for(self, seconds, every=None):
        """Spin both nodes for ``seconds`` of wall time."""
        self.spin_until(lambda: False, timeout=seconds, every=every)

    def feed(self, value):
        """Return a callable that publishes ``value`` as the measurement."""
        return lambda: self.measurement.publish(Float64(data=value))

    def last_command(self):
        """Return the last command received, or None."""
        return self.commands[-1][1] if self.commands else None

    def destroy(self):
        """Destroy both nodes."""
        self.executor.shutdown()
        self.controller.destroy_node()
        self.node.destroy_node()


@pytest.fixture
def probe(ros):
    """Return a factory of Probes that are destroyed after the test."""
    made = []

    def make(**params):
        made.append(Probe(**params))
        return made[-1]
    yield make
    for p in made:
        p.destroy()


def test_publishes_failsafe_then_controls_at_sample_time(probe):
    """Failsafe before a measurement, kp (r - y) after; one command per sample."""
    p = probe(type='pid', kp=2.0, sample_time=0.05, initial_setpoint=1.0,
              failsafe_command=-7.0)
    assert p.spin_until(lambda: len(p.commands) >= 3)
    assert {c for _, c in p.commands} == {-7.0}
    assert p.spin_until(lambda: p.last_command() == pytest.approx(2.0 * (1.0 - 0.25)),
                        every=p.feed(0.25))
    start = len(p.commands)
    t0 = time.monotonic()
    p.spin_for(2.0, every=p.feed(0.25))
    rate = (len(p.commands) - start) / (time.monotonic() - t0)
    assert 0.4 * 20.0 < rate < 1.25 * 20.0  # loose: the machine is shared
    p.setpoint.publish(Float64(data=2.0))
    assert p.spin_until(lambda: p.last_command() == pytest.approx(2.0 * (2.0 - 0.25)),
                        every=p.feed(0.25))


def test_non_finite_samples_are_ignored_and_counted(probe):
    """Non-finite measurements and setpoints (NaN, inf) do not reach the controller."""
    p = probe(type='pid', kp=1.0, sample_time=0.05, initial_setpoint=1.0)
    assert p.spin_until(lambda: p.last_command() == pytest.approx(0.5), every=p.feed(0.5))
    for bad in (math.nan, math.inf):
        p.measurement.publish(Float64(data=bad))
        p.setpoint.publish(Float64(data=-bad))
    assert p.spin_until(lambda: p.diagnostics and int(
        p.diagnostics[-1][2]['rejected_measurements']) == 2, timeout=5.0)
    assert int(p.diagnostics[-1][2]['rejected_setpoints']) == 2
    assert all(math.isfinite(c) for _, c in p.commands)
    assert p.last_command() == pytest.approx(0.5)


def test_setpoint_profile_is_published_and_topic_ignored(probe):
    """With a profile the node publishes its setpoint and ignores setpoint messages."""
    p = probe(type='pid', kp=1.0, sample_time=0.05, setpoint_profile='step:0.5,1.5,0.6')
    stray = p.setpoint
    assert p.spin_until(lambda: 1.5 in p.setpoints, every=lambda: (
        p.feed(0.0)(), stray.publish(Float64(data=99.0))))
    own = [s for s in p.setpoints if s != 99.0]
    assert own[0] == 0.5 and set(own) == {0.5, 1.5}
    assert own == sorted(own)  # the step happens once
    assert p.spin_until(lambda: p.last_command() == pytest.approx(1.5), every=p.feed(0.0))
    assert 99.0 not in {c for _, c in p.commands}
    assert p.spin_until(lambda: p.diagnostics, timeout=5.0)
    assert p.diagnostics[-1][2]['setpoint_source'] == 'profile'


def test_stale_measurement_gives_failsafe_and_diagnostics_say_so(probe):
    """After measurement_timeout without data: failsafe_command, ERROR status, stale=true."""
    p = probe(type='pid', kp=1.0, sample_time=0.05, initial_setpoint=1.0,
              measurement_timeout=0.3, stale_action='failsafe', failsafe_command=-3.0)
    assert p.spin_until(lambda: p.last_command() == pytest.approx(0.8), every=p.feed(0.2))
    assert p.spin_until(lambda: p.last_command() == -3.0, timeout=5.0)
    p.diagnostics.clear()
    assert p.spin_until(lambda: p.diagnostics, timeout=5.0)
    level, message, values = p.diagnostics[-1]
    assert level == DiagnosticStatus.ERROR
    assert 'stale' in message and 'failsafe' in message
    assert values['stale'] == 'true' and values['action'] == 'failsafe'
    assert float(values['measurement_age']) > 0.3
    # Measurements come back: control resumes.
    assert p.spin_until(lambda: p.last_command() == pytest.approx(0.6), every=p.feed(0.4))
    p.diagnostics.clear()
    assert p.spin_until(lambda: p.diagnostics, timeout=5.0, every=p.feed(0.4))
    level, _, values = p.diagnostics[-1]
    assert level == DiagnosticStatus.OK and values['stale'] == 'false'
    assert 10.0 < float(values['command_rate']) < 25.0


def test_stale_hold_keeps_the_last_command(probe):
    """With stale_action hold the last controlled command is repeated."""
    p = probe(type='lead_lag', gain=1.0, lag_time_constant=0.2, sample_time=0.05,
              initial_setpoint=1.0, measurement_timeout=0.3, stale_action='hold')
    assert p.spin_until(lambda: p.last_command() is not None and p.last_command() > 0.5,
                        every=p.feed(0.0))
    assert p.spin_until(lambda: p.controller.action == 'hold', timeout=5.0)
    n = len(p.commands)
    p.spin_for(0.5)
    # The tail repeats the controller's last output (not the failsafe 0).
    held = p.controller.controller.command
    assert held > 0.5
    assert len(p.commands) > n and {c for _, c in p.commands[n:]} == {held}


def _set(p, **params):
    """Set parameters through the parameter service; return the results."""
    client = AsyncParameterClient(p.node, 'controller')
    assert client.wait_for_services(timeout_sec=5.0)
    request = [Parameter(k, value=v) for k, v in params.items()]
    return call(lambda: client.set_parameters(request),
                lambda dt: p.executor.spin_once(timeout_sec=dt), 20.0, 'set_parameters').results


def test_run_time_parameters_retune_or_are_rejected_with_reason(probe):
    """A valid gain change retunes bumplessly; bad values are refused with a reason."""
    p = probe(type='pid', kp=1.0, ki=0.0, sample_time=0.05, initial_setpoint=1.0)
    assert p.spin_until(lambda: p.last_command() == pytest.approx(0.5), every=p.feed(0.5))
    (result,) = _set(p, kp='fast')
    assert not result.successful and "'kp'" in result.reason and 'finite number' in result.reason
    (result,) = _set(p, output_max=-2.0e9)  # below output_min = -1e9
    assert not result.successful
    assert 'output_max' in result.reason and 'output_min' in result.reason
    (result,) = _set(p, sample_time=0.2)
    assert not result.successful and 'read-only' in result.reason
    (result,) = _set(p, type='lead_lag')
    assert not result.successful and 'read-only' in result.reason
    (result,) = _set(p, setpoint_profile='square:1')
    assert not result.successful and 'setpoint_profile' in result.reason
    assert p.controller.controller.params['kp'] == 1.0
    (result,) = _set(p, kp=4.0)
    assert result.successful
    assert p.controller.controller.params['kp'] == 4.0
    # Bumpless: with constant r, y and ki = 0 the command stays at 0.5.
    p.spin_for(0.5, every=p.feed(0.5))
    assert p.last_command() == pytest.approx(0.5)
    p.measurement.publish(Float64(data=0.25))  # now the new gain acts on the change
    assert p.spin_until(lambda: p.last_command() == pytest.approx(0.5 + 4.0 * 0.25),
                        every=p.feed(0.25))


def test_startup_error_is_one_line_and_exit_2():
    """A bad parameter at start gives one error line naming it and exit status 2."""
    for args, name in ((['-p', 'type:=pi'], 'type'),
                       (['-p', 'kd:=-x'], 'kd'),
                       (['-p', 'type:=transfer_function', '-p', 'numerator:=[1.0, 2.0]'],
                        'numerator')):
        proc = subprocess.run([installed('controller'), '--ros-args'] + args,
                              capture_output=True, text=True, timeout=30)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith('controller: error: ')
        assert f"parameter '{name}'" in lines[0]


def test_sigterm_exits_cleanly(ros):
    """The executable publishes commands and exits 0 on SIGTERM."""
    node = rclpy.create_node('listener')
    got = []
    node.create_subscription(Float64, 'command', lambda m: got.append(m.data), 10)
    proc = subprocess.Popen([installed('controller'), '--ros-args', '-p',
                             'failsafe_command:=1.25', '-p', 'sample_time:=0.05'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 20.0
        while not got and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        assert got and got[0] == 1.25
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=10)
        assert proc.returncode == 0, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        node.destroy_node()


def test_status_is_named_by_the_fully_qualified_name_in_a_namespace(ros):
    """In /cell the status is '/cell/controller: controller', the loop monitor's name."""
    node = ControllerNode(namespace='/cell', parameter_overrides=[
        Parameter('type', value='pid'), Parameter('sample_time', value=0.05)])
    probe = rclpy.create_node('probe')
    names = []
    probe.create_subscription(DiagnosticArray, '/diagnostics',
                              lambda m: names.extend(s.name for s in m.status), 10)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    executor.add_node(probe)
    try:
        deadline = time.monotonic() + 10.0
        while not names and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert names and set(names) == {'/cell/controller: controller'}, names
    finally:
        executor.shutdown()
        node.destroy_node()
        probe.destroy_node()
