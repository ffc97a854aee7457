"""Tests of the ``signal`` node over real DDS."""

import subprocess
import time

from builtin_interfaces.msg import Time
from conftest import installed
from diagnostic_msgs.msg import DiagnosticArray
from dynsim_ros.nodes.signal_node import SignalNode
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

pytestmark = pytest.mark.ros


@pytest.fixture
def ros():
    """Initialise rclpy for one test and shut it down afterwards."""
    rclpy.init()
    yield
    rclpy.try_shutdown()


def start(topic, cli_args=None, **params):
    """Return (executor, signal node, probe node, received values) for one test."""
    node = SignalNode(cli_args=cli_args, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()])
    probe = rclpy.create_node('probe')
    got = []
    probe.create_subscription(Float64, topic, lambda m: got.append(m.data), 100)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    executor.add_node(probe)
    return executor, node, probe, got


def spin_until(executor, predicate, timeout=10.0, every=None):
    """Spin until ``predicate()`` holds or ``timeout`` s pass; return whether it held."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if every is not None:
            every()
        executor.spin_once(timeout_sec=0.01)
        if predicate():
            return True
    return False


def test_publishes_the_step_profile_on_the_remapped_topic(ros):
    """A step profile: V0 first, V1 after T_STEP; published every sample_time."""
    executor, node, probe, got = start(
        'disturbance', cli_args=['--ros-args', '-r', 'signal:=disturbance'],
        profile='step:1.0,2.0,0.8', sample_time=0.05)
    try:
        t0 = time.monotonic()
        assert spin_until(executor, lambda: 2.0 in got and got.count(2.0) >= 5)
        elapsed = time.monotonic() - t0
        assert got[0] == 1.0 and set(got) == {1.0, 2.0}
        first_high = got.index(2.0)
        assert all(v == 2.0 for v in got[first_high:])
        # About 0.8 s / 0.05 s = 16 samples of V0 (loose bounds: a shared machine).
        assert 6 <= first_high <= 17
        assert elapsed > 0.8
    finally:
        executor.shutdown()
        node.destroy_node()
        probe.destroy_node()


def test_status_on_diagnostics(ros):
    """One status '<fqn>: signal' with the profile, sample time, last value and count."""
    executor, node, probe, got = start('signal', profile='const:2.5', sample_time=0.05)
    statuses = []
    probe.create_subscription(DiagnosticArray, '/diagnostics', lambda m: statuses.extend(
        s for s in m.status if s.name == '/signal: signal'), 10)
    try:
        assert spin_until(executor, lambda: statuses and statuses[-1].message == 'publishing')
        values = {kv.key: kv.value for kv in statuses[-1].values}
        assert values['profile'] == 'const:2.5' and values['sample_time'] == '0.05'
        assert values['value'] == '2.5' and int(values['published']) >= 1
        assert statuses[-1].level == bytes([0])
    finally:
        executor.shutdown()
        node.destroy_node()
        probe.destroy_node()


def test_follows_simulated_time(ros):
    """With use_sim_time the profile runs on /clock: one sample per simulated period."""
    executor, node, probe, got = start('signal', use_sim_time=True,
                                       profile='step:-1.0,3.0,0.5', sample_time=0.1)
    clock = probe.create_publisher(Clock, '/clock', 10)
    half_period = 50_000_000

    def clock_to(ns):
        """Publish /clock = ns and wait until the node's clock reads it."""
        clock.publish(Clock(clock=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)))
        assert spin_until(executor, lambda: node.get_clock().now().nanoseconds == ns), ns

    try:
        assert spin_until(executor, lambda: clock.get_subscription_count() > 0)
        # The profile starts at simulated time 0; sample k is due at k * 0.1 s.
        for k in range(1, 21):
            clock_to(k * half_period)
            if k % 2 == 0:
                assert spin_until(executor, lambda k=k: len(got) >= k // 2), k
        spin_until(executor, lambda: len(got) > 10, timeout=1.0)  # the clock stands still
        # 0.1 .. 0.4 s before the step, 0.5 .. 1.0 s from it on.
        assert got == [-1.0] * 4 + [3.0] * 6
    finally:
        executor.shutdown()
        node.destroy_node()
        probe.destroy_node()


def test_bad_profile_is_one_line_and_exit_2():
    """A malformed profile at start is one error line naming it, exit status 2."""
    proc = subprocess.run([installed('signal'), '--ros-args', '-p', 'profile:=step:1,2'],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("signal: error: parameter 'profile'")
