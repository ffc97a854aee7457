"""
Value topics nobody reads cost nothing per frame; a reader that appears gets the next frame.

The plant runs in-process under the test's ``/clock`` (``plant_harness``),
with real DDS: its ``Float64`` value publishers are counted where they are
called (the rclpy publisher's ``publish``), not timed.  ``state`` and
``/diagnostics`` keep their rules (every frame, every period).  The sensor
is checked the same way, and ``ros2 topic echo`` of a value of a running
plant process prints a value.
"""

import subprocess
import time

from conftest import installed
from dynsim_ros.nodes.sensor_node import SensorNode
from plant_harness import Harness, stamp_ns, T0
import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

pytestmark = pytest.mark.ros

H = 10_000_000   # the plant's default 0.01 s frame [ns]


@pytest.fixture(scope='module', autouse=True)
def ros():
    """Initialise rclpy for this module."""
    rclpy.init()
    yield
    rclpy.shutdown()


def _count_publish(pub):
    """Count the calls of ``pub.publish`` (the real rclpy publisher still publishes)."""
    calls = []
    real = pub.publish

    def counting(msg):
        calls.append(msg)
        real(msg)
    pub.publish = counting
    return calls


@pytest.fixture
def unread():
    """Return a tank plant under the test clock whose value topics nobody subscribes."""
    harness = Harness('tank', {'diagnostics_period': 0.2})
    values = harness._subs[2:]
    for sub in values:
        harness.driver.destroy_subscription(sub)
    del harness._subs[2:]
    pubs = harness.node._value_pubs
    harness.spin_until(lambda: all(p.get_subscription_count() == 0 for p in pubs.values()),
                       what='the value subscriptions to unmatch')
    yield harness
    harness.close()


def test_unread_values_are_not_published_state_and_diagnostics_are(unread):
    """No subscriber: zero value publications per frame; state each frame, diagnostics on time."""
    calls = {name: _count_publish(pub) for name, pub in unread.node._value_pubs.items()}
    assert calls, 'the tank has value topics'
    for k in range(20):
        unread.frame(T0 + k * H)
    assert {name: len(c) for name, c in calls.items()} == dict.fromkeys(calls, 0)
    assert unread.stamps()[-20:] == [T0 + k * H for k in range(20)]
    before = len(unread.diagnostics)
    unread.spin_until(lambda: len(unread.diagnostics) >= before + 2, timeout=5.0,
                      what='the plant diagnostics, published whatever is read')


def test_a_reader_that_appears_gets_the_next_frame(unread):
    """A subscription made mid-run: its first message is the first frame after it matched."""
    for k in range(5):
        unread.frame(T0 + k * H)
    name = unread.node.state_names[0]
    got = []
    unread.driver.create_subscription(Float64, f'{unread.ns}/{name}',
                                      lambda m: got.append(m.data), 100)
    pub = unread.node._value_pubs[name]
    unread.spin_until(lambda: pub.get_subscription_count() > 0, what='the match')
    calls = _count_publish(pub)
    for k in range(5, 10):
        unread.frame(T0 + k * H)
    unread.spin_until(lambda: len(got) >= 5, what='five values')
    index = list(unread.states[-1].name).index(name)
    frames = {stamp_ns(m.header.stamp): m.position[index] for m in unread.states}
    assert got == [frames[T0 + k * H] for k in range(5, 10)]
    assert len(calls) == 5


def test_sensor_publishes_only_when_read():
    """The sensor's measurement: no call without a subscriber, every sample with one."""
    probe = Node('on_demand_probe')
    sensor = SensorNode(parameter_overrides=[Parameter('sample_time', value=0.02)],
                        namespace='/on_demand')
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(probe)
    executor.add_node(sensor)
    try:
        calls = _count_publish(sensor._publisher)
        source = probe.create_publisher(Float64, '/on_demand/input', 10)

        def spin(seconds):
            deadline = time.monotonic() + seconds
            while time.monotonic() < deadline:
                source.publish(Float64(data=1.0))
                executor.spin_once(timeout_sec=0.005)
        spin(0.5)
        assert sensor.received > 0 and sensor.published > 0
        assert calls == []
        got = []
        probe.create_subscription(Float64, '/on_demand/measurement',
                                  lambda m: got.append(m.data), 100)
        spin(0.5)
        assert sensor._publisher.get_subscription_count() == 1
        assert calls and got
    finally:
        executor.shutdown(timeout_sec=0.0)
        sensor.destroy_node()
        probe.destroy_node()


@pytest.mark.ros_tools('ros2')
def test_ros2_topic_echo_of_a_value_works_at_any_time():
    """``ros2 topic echo --once`` of a value of a running plant prints a value."""
    plant = subprocess.Popen([installed('tank_plant'), '--ros-args', '-r', '__ns:=/echoed'],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        out = subprocess.run(['ros2', 'topic', 'echo', '--once', '/echoed/level',
                              'std_msgs/msg/Float64'],
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 0, out.stderr
        assert out.stdout.startswith('data: '), out.stdout
        assert float(out.stdout.split()[1]) >= 0.0
    finally:
        plant.terminate()
        plant.wait(10)


def test_a_transient_local_value_is_sent_before_any_reader(ros):
    """Lockstep outputs are durable: one sent before its reader matched still reaches it."""
    from dynsim_ros.nodes.on_demand import publish_value
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile
    durable = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    writer = Node('durable_writer')
    pub = writer.create_publisher(Float64, 'durable_value', durable)
    assert publish_value(pub, 1.5)          # no reader yet: sent all the same
    got = []
    reader = Node('durable_reader')
    reader.create_subscription(Float64, 'durable_value', lambda m: got.append(m.data), durable)
    executor = SingleThreadedExecutor()
    executor.add_node(reader)
    deadline = time.monotonic() + 20.0
    while not got and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    executor.shutdown()
    reader.destroy_node()
    writer.destroy_node()
    assert got == [1.5]
