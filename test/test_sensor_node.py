"""
The ``sensor`` node over real DDS.

Most tests run the node in-process, in a context of their own, next to a
probe node that publishes the input (and ``/clock``) and records what comes
back; the executor is spun by the test.  Exit statuses are checked on the
installed executable.  Expected values are analytic: with the input held,
sample ``j`` after a unit step through the lag is ``1 - exp(-j T / taus)``,
however the samples fall in wall time.  Timing bounds are loose.
"""

import math
import signal
import subprocess
import time

from builtin_interfaces.msg import Time
from conftest import installed
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from dynsim_ros.nodes.sensor_node import SensorNode
from dynsim_ros.nodes.service_calls import call
import pytest
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

pytestmark = pytest.mark.ros


class Harness:
    """A sensor node and a probe node in one private context, spun by the test."""

    def __init__(self, name, params):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        self.node = SensorNode(name, context=self.context, parameter_overrides=overrides)
        self.probe = rclpy.create_node(f'{name}_probe', context=self.context)
        self.input = self.probe.create_publisher(Float64, 'input', 10)
        self.clock = self.probe.create_publisher(Clock, '/clock', 10)
        self.measurements = []
        self.diagnostics = []
        self.probe.create_subscription(
            Float64, 'measurement', lambda m: self.measurements.append(m.data), 10)
        self.probe.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        self.status_name = f'/{name}: sensor'
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.probe)
        status = self.node._status_pub.publisher
        assert self.spin(10.0, lambda: (self.input.get_subscription_count() > 0
                                        and self.node._publisher.get_subscription_count() > 0
                                        and status.get_subscription_count() > 0))

    def _on_diag(self, msg):
        """Keep our node's diagnostic statuses."""
        self.diagnostics += [s for s in msg.status if s.name == self.status_name]

    def spin(self, seconds, until=None):
        """Spin up to ``seconds`` or until ``until()`` holds; return whether it does."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
            if until is not None and until():
                return True
        return until() if until is not None else True

    def send(self, value):
        """Publish one input sample."""
        self.input.publish(Float64(data=value))

    def set_clock(self, seconds):
        """Publish simulated time."""
        sec = int(math.floor(seconds))
        self.clock.publish(Clock(clock=Time(sec=sec, nanosec=int(round((seconds - sec) * 1e9)))))

    def next_status(self, timeout=5.0):
        """Return the next diagnostic status of our node and its values as a dict."""
        count = len(self.diagnostics)
        assert self.spin(timeout, lambda: len(self.diagnostics) > count), 'no diagnostics'
        status = self.diagnostics[-1]
        return status, {kv.key: kv.value for kv in status.values}

    def set_parameters(self, **values):
        """Set parameters through the node's SetParameters service; return the results."""
        client = self.probe.create_client(SetParameters, f'/{self.node.get_name()}/'
                                          'set_parameters')
        assert self.spin(10.0, client.service_is_ready)
        request = SetParameters.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        answer = call(lambda: client.call_async(request),
                      lambda dt: self.executor.spin_once(timeout_sec=dt), 20.0, 'set_parameters')
        self.probe.destroy_client(client)
        return answer.results

    def close(self):
        """Tear everything down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.probe.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def harness():
    """Build harnesses on demand and close them all afterwards."""
    made = []

    def make(name='sensor', **params):
        made.append(Harness(name, params))
        return made[-1]

    yield make
    for h in made:
        h.close()


def test_publishes_at_sample_time_with_gain_and_bias(harness):
    """Measurements come every sample_time and equal Ks x + bias."""
    period = 0.05
    h = harness(sample_time=period, gain=3.0, bias=0.5)
    h.send(2.0)
    assert h.spin(5.0, lambda: h.measurements)
    start, first = time.monotonic(), len(h.measurements)
    h.spin(2.0)
    rate = (len(h.measurements) - first) / (time.monotonic() - start)
    assert 0.5 / period < rate < 1.5 / period
    assert set(h.measurements) == {6.5}


def test_nothing_before_the_first_input(harness):
    """No measurement is published until an input has arrived."""
    h = harness('sensor_quiet', sample_time=0.02)
    h.spin(0.5)
    assert h.measurements == []
    assert h.node.sensor.samples == 0
    status, values = h.next_status()
    assert status.level == DiagnosticStatus.WARN
    assert 'no input' in status.message
    assert values['stale'] == 'true'
    assert values['input_age'] == 'n/a'


def test_lag_step_response_sample_by_sample(harness):
    """After a step the measurements are 1 - exp(-j T / taus), j = 1, 2, ... exactly."""
    period, tau = 0.05, 0.2
    h = harness(sample_time=period, time_constant=tau)
    h.send(0.0)
    assert h.spin(5.0, lambda: len(h.measurements) >= 3)
    assert set(h.measurements) == {0.0}
    h.send(1.0)
    assert h.spin(10.0, lambda: sum(v > 0.0 for v in h.measurements) >= 12)
    after = [v for v in h.measurements if v > 0.0][:12]
    j = range(1, len(after) + 1)
    expected = [1.0 - math.exp(-k * period / tau) for k in j]
    assert after == pytest.approx(expected, abs=1e-12)


def test_delay_holds_back_the_first_samples(harness):
    """With a delay of 3 samples the first 3 samples publish nothing."""
    h = harness(sample_time=0.02, delay=0.06)
    h.send(4.0)
    assert h.spin(5.0, lambda: len(h.measurements) >= 5)
    assert h.node.sensor.samples - h.node.published == 3
    assert set(h.measurements) == {4.0}


def test_nan_rejected_and_counted(harness):
    """Non-finite inputs are ignored (the last good one stays) and counted."""
    h = harness(sample_time=0.02)
    h.send(1.0)
    assert h.spin(5.0, lambda: h.measurements)
    h.send(float('nan'))
    h.send(float('inf'))
    assert h.spin(5.0, lambda: h.node.rejected == 2)
    count = len(h.measurements)
    assert h.spin(5.0, lambda: len(h.measurements) >= count + 5)
    assert set(h.measurements) == {1.0}

    def rejected():
        """Return the statuses that report rejections."""
        return [s for s in h.diagnostics
                if any(kv.key.startswith('rejected') and kv.value != '0' for kv in s.values)]

    assert h.spin(5.0, rejected)
    status = rejected()[0]
    assert status.level == DiagnosticStatus.WARN
    assert 'non-finite' in status.message
    assert h.spin(5.0, lambda: any(kv.value == '2' for s in rejected() for kv in s.values
                                   if kv.key == 'rejected'))


def test_diagnostics_rate_age_and_stale(harness):
    """Diagnostics report the publish rate and input age, and go stale without input."""
    period = 0.05
    h = harness(sample_time=period, stale_timeout=0.3)
    ticking = [True]

    def feed():
        """Keep sending while asked to; never done."""
        if ticking[0]:
            h.send(2.0)
        return False

    h.spin(1.5, feed)
    count = len(h.diagnostics)
    h.spin(2.5, lambda: feed() or len(h.diagnostics) >= count + 2)
    status, values = h.diagnostics[-1], {kv.key: kv.value for kv in h.diagnostics[-1].values}
    assert status.level == DiagnosticStatus.OK
    assert 0.5 / period < float(values['publish_rate']) < 1.5 / period
    assert float(values['expected_rate']) == pytest.approx(1.0 / period)
    assert float(values['input_age']) < 0.3
    assert values['stale'] == 'false'
    for key in ('inputs_received', 'samples', 'published', 'dropped',
                'rejected'):
        assert int(values[key]) >= 0
    assert values['dropped'] == '0'
    ticking[0] = False
    h.spin(1.0)
    status, values = h.next_status()
    assert values['stale'] == 'true'
    assert float(values['input_age']) > 0.3
    assert status.level == DiagnosticStatus.WARN
    assert 'stale' in status.message


def test_dropout_counted(harness):
    """Dropped samples are not published and are counted."""
    h = harness(sample_time=0.01, dropout_probability=0.5, seed=3)
    h.send(1.0)
    assert h.spin(10.0, lambda: h.node.sensor.samples >= 60)
    assert 0 < h.node.sensor.dropped < h.node.sensor.samples
    assert h.node.published + h.node.sensor.dropped == h.node.sensor.samples
    _, values = h.next_status()
    assert int(values['dropped']) >= 1


def test_runtime_parameter_changes(harness):
    """A valid change applies at the next sample; read-only and bad values are refused."""
    h = harness(sample_time=0.02)
    h.send(1.0)
    assert h.spin(5.0, lambda: h.measurements)
    [result] = h.set_parameters(bias=1.5)
    assert result.successful
    count = len(h.measurements)
    assert h.spin(5.0, lambda: len(h.measurements) > count)
    assert h.measurements[count:] and set(h.measurements[count:]) == {2.5}
    [result] = h.set_parameters(sample_time=0.5)
    assert not result.successful
    assert 'sample_time' in result.reason and 'read-only' in result.reason
    [result] = h.set_parameters(noise_stddev=-1.0)
    assert not result.successful
    assert "'noise_stddev'" in result.reason and '>= 0' in result.reason
    [result] = h.set_parameters(max_value=-2e300)
    assert not result.successful
    assert 'max_value' in result.reason
    count = len(h.measurements)
    assert h.spin(5.0, lambda: len(h.measurements) > count + 2)
    assert set(h.measurements[count:]) == {2.5}
    assert h.node.get_parameter('sample_time').value == 0.02


def test_follows_simulated_time(harness):
    """With use_sim_time the node samples on /clock: exactly one per simulated period."""
    period_ns = 100_000_000
    h = harness(sample_time=period_ns * 1e-9, use_sim_time=True)
    assert h.spin(10.0, lambda: h.clock.get_subscription_count() > 0)
    t = 100 * 1_000_000_000

    def clock_to(ns):
        """Publish /clock = ns and wait until the node's clock reads it."""
        h.set_clock(ns * 1e-9)
        assert h.spin(5.0, lambda: h.node.get_clock().now().nanoseconds == ns), ns

    h.send(1.0)  # while simulated time is still 0: nothing is due
    assert h.spin(5.0, lambda: h.node.received == 1)
    clock_to(t)  # the jump makes the timer's overdue first sample fire once
    assert h.spin(5.0, lambda: len(h.measurements) == 1)
    start = 1
    h.spin(1.0, lambda: len(h.measurements) > start)
    assert len(h.measurements) == start, 'published while simulated time stood still'
    # 20 half periods: 10 sample times fall due, one at every second step.
    for k in range(1, 21):
        clock_to(t + k * period_ns // 2)
        if k % 2 == 0:
            assert h.spin(5.0, lambda k=k: len(h.measurements) >= start + k // 2), k
    h.spin(1.0, lambda: len(h.measurements) > start + 10)
    assert len(h.measurements) - start == 10
    assert set(h.measurements[start:]) == {1.0}


def _run(*args, timeout=30):
    """Run the installed sensor executable to completion."""
    return subprocess.run([installed('sensor'), *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize('args, words', [
    (['-p', 'noise_stddev:=-1.0'], ["'noise_stddev'", '-1.0', '>= 0']),
    (['-p', 'sample_time:=0.1', '-p', 'delay:=0.25'], ["'delay'", '0.25', 'whole multiple']),
    (['-p', 'integrator:=magic'], ["'integrator'", "'magic'", "'zoh'"]),
])
def test_startup_error_is_one_line_exit_2(args, words):
    """A bad parameter at start: exit status 2 and one error line naming it."""
    result = _run('--ros-args', *args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith('sensor: error: ')
    for word in words:
        assert word in lines[0]
    assert 'Traceback' not in result.stderr + result.stdout


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_cleanly(sig):
    """Ctrl-C or SIGTERM of a running sensor: exit status 0, no traceback."""
    name = f'sensor_sig{int(sig)}'
    context = rclpy.Context()
    rclpy.init(context=context)
    probe = rclpy.create_node(f'{name}_probe', context=context)
    seen = []
    probe.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: seen.extend(s for s in m.status if s.name == f'/{name}: sensor'), 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    process = subprocess.Popen(
        [installed('sensor'), '--ros-args', '-r', f'__node:={name}'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        end = time.monotonic() + 20.0
        while not seen and time.monotonic() < end and process.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        assert seen, 'the sensor never published diagnostics'
        process.send_signal(sig)
        out, err = process.communicate(timeout=15)
        assert process.returncode == 0, err
        assert 'Traceback' not in out + err
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        executor.shutdown()
        probe.destroy_node()
        rclpy.shutdown(context=context)
