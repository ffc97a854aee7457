"""
Documented promises of the nodes that no test held before issue 21, over real DDS.

Each test names the one-line bug it was planted against (the bug was written,
the test failed, the bug was removed); doc/testing.md keeps the list.  The
ROS-free ones are in test_promises_planted.py.
"""

import signal
import subprocess
import time

from conftest import installed
from dynsim_ros.nodes.controller_node import ControllerNode
from dynsim_ros.nodes.sensor_node import SensorNode
from plant_harness import Harness, spin_for, spin_until, T0
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64
# The linear tank of the plant fault tests and its exact zoh levels.
from test_plant_faults import exact_levels, H, H_NS, LEVEL0, TANK

pytestmark = pytest.mark.ros

MS = 1_000_000

#: Wall time a node is left without input [s]: many of its short sample times.
SILENT = 1.0
#: The sample time of the event-triggered nodes [s]: 20 periods in SILENT.
SHORT = 0.05


@pytest.fixture
def ros():
    """Initialise rclpy for one test and shut it down afterwards."""
    rclpy.init()
    yield
    rclpy.try_shutdown()


def _rig(node, listen, talk):
    """
    Return ``(executor, driver, got, pub)`` around ``node``, discovered.

    The driver node records the Float64 values on ``listen`` into ``got`` and
    publishes on ``talk`` with ``pub``.
    """
    driver = rclpy.create_node('planted_driver')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    executor.add_node(driver)
    got = []
    driver.create_subscription(Float64, listen, lambda m: got.append(m.data), 100)
    pub = driver.create_publisher(Float64, talk, 10)
    spin_until(executor, lambda: pub.get_subscription_count() > 0, 10.0, 'discovery')
    return executor, driver, got, pub


# ------------------------------------------------------- nodes/sensor_node.py

def test_an_event_sensor_measures_nothing_between_inputs(ros):
    """
    ``trigger: event``: one measurement per input sample, none from a timer.

    Planted: the sample timer created for an event-triggered sensor too.
    """
    sensor = SensorNode(parameter_overrides=[
        Parameter('trigger', value='event'), Parameter('sample_time', value=SHORT)])
    executor, driver, got, pub = _rig(sensor, 'measurement', 'input')
    try:
        spin_for(executor, SILENT)
        assert got == []                              # no input, no measurement
        pub.publish(Float64(data=1.5))
        spin_until(executor, lambda: got, 10.0, 'the measurement of the input')
        spin_for(executor, SILENT)                    # 20 sample times without input
        assert got == [1.5]
    finally:
        executor.shutdown(timeout_sec=0.0)
        sensor.destroy_node()
        driver.destroy_node()


# --------------------------------------------------- nodes/controller_node.py

def test_an_event_controller_is_silent_between_measurements(ros):
    """
    ``trigger: event``: after a measurement, no command until the next one.

    Planted: the controller computing on its timer as well.
    """
    controller = ControllerNode(parameter_overrides=[
        Parameter('trigger', value='event'), Parameter('sample_time', value=SHORT),
        Parameter('measurement_timeout', value=60.0),
        Parameter('kp', value=2.0), Parameter('ki', value=0.0), Parameter('kd', value=0.0),
        Parameter('failsafe_command', value=-7.0), Parameter('initial_setpoint', value=1.0)])
    executor, driver, got, pub = _rig(controller, 'command', 'measurement')
    try:
        pub.publish(Float64(data=0.25))
        spin_until(executor, lambda: 1.5 in got, 10.0, 'the command of the measurement')
        start = got.index(1.5)
        spin_for(executor, SILENT)                    # 20 sample times, still fresh
        assert got[start:] == [1.5]
        pub.publish(Float64(data=0.5))
        spin_until(executor, lambda: len(got) > start + 1, 10.0, 'the next command')
        spin_for(executor, SILENT)
        assert got[start:] == [1.5, 1.0]
    finally:
        executor.shutdown(timeout_sec=0.0)
        controller.destroy_node()
        driver.destroy_node()


# --------------------------------------------------------- nodes/clock_node.py

def _clock_ticks(lead, answered_below_ms):
    """
    Run a lockstep clock with one participant that answers ticks below a time.

    Returns the distinct tick times [ns] seen once the clock waits.
    """
    context = rclpy.Context()
    rclpy.init(context=context)
    node = Node('planted_clock_observer', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    ticks, answered = set(), set()
    pub = node.create_publisher(Float64, '/lead/x', 100)

    def on_tick(msg):
        t = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        ticks.add(t)
        if t < answered_below_ms * MS and t not in answered:
            answered.add(t)
            pub.publish(Float64(data=0.0))
    node.create_subscription(Clock, '/clock', on_tick, 1000)
    clock = subprocess.Popen(
        [installed('clock'), '--ros-args', '-p', 'mode:=lockstep',
         '-p', "participants:=['/lead/x:0.01']", '-p', f'lockstep_lead:={lead}',
         '-p', 'lockstep_timeout:=30.0'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        spin_until(executor, lambda: len(answered) == answered_below_ms // 10, 30.0,
                   'the answered ticks')
        # Then quiet: the clock waits for the first unanswered tick's message.
        last, since = len(ticks), time.monotonic()
        while time.monotonic() - since < 1.0:
            executor.spin_once(timeout_sec=0.01)
            if len(ticks) != last:
                last, since = len(ticks), time.monotonic()
    finally:
        clock.send_signal(signal.SIGINT)
        out, _ = clock.communicate(timeout=20)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert clock.returncode == 0, out
    return sorted(ticks)


@pytest.mark.parametrize('lead', [0, 3])
def test_the_lockstep_clock_runs_ahead_by_its_lead(lead):
    """
    Participant messages for ticks 0..190 ms: the clock goes out to tick 200 + 10 L ms.

    Tick n + 1 goes out once everything due by tick n - L is in (doc/clock.md), so
    with L = 0 it waits at tick 20 (200 ms) and with L = 3 at tick 23 (230 ms).
    Planted: the lead ignored (``owed(next_tick - 1)``).
    """
    ticks = _clock_ticks(lead, 200)
    assert ticks == [k * 10 * MS for k in range(21 + lead)], [t / MS for t in ticks]


# ---------------------------------------------------------- nodes/plant_node.py

@pytest.fixture
def tank(ros):
    """Yield a linear tank with zoh under the test clock."""
    harness = Harness('tank', {**TANK, 'step_size': H})
    yield harness
    harness.close()


def _set(harness, **values):
    """Set plant parameters at run time; return whether all were accepted."""
    results = harness.node.set_parameters([Parameter(k, value=v) for k, v in values.items()])
    return all(r.successful for r in results)


def _frames(harness, first, last):
    """Publish frames ``first..last``."""
    for k in range(first, last + 1):
        harness.frame(T0 + k * H_NS)


def test_a_lowered_input_range_applies_at_run_time(tank):
    """
    ``max_inflow`` lowered from 10 to 2e-3: a sample of 5e-3 is refused from then on.

    Planted: the new ``max_<input>`` not given to the input stream.
    """
    tank.set_input('inflow', 5e-3)                    # within the old range
    _frames(tank, 0, 2)
    assert tank.node.inputs.rejected['inflow'] == 0
    assert _set(tank, max_inflow=2e-3)
    tank.set_input('inflow', 1e-3)                    # within the new one
    _frames(tank, 3, 4)
    tank.set_input('inflow', 5e-3)                    # between the new and the old maximum
    _frames(tank, 5, 7)
    assert tank.node.inputs.rejected['inflow'] == 1
    expected = exact_levels(LEVEL0, [5e-3] * 3 + [1e-3] * 4)
    assert [p[0] for p in tank.positions()] == pytest.approx(expected, abs=1e-12, rel=0)


def test_reset_restarts_a_stuck_actuator_from_the_next_sample(tank):
    """
    ``reset``: the actuator fault stays in force, its history goes (doc/plant.md).

    ``stuck`` set while the inflow is 1e-3 holds 1e-3 through a sample of 3e-3; after
    ``reset`` the plant starts over, and a stuck actuator with no history holds the first
    sample it gets, as at start: the latest, 3e-3.
    Planted: the plant's reset not resetting the actuator faults.
    """
    tank.set_input('inflow', 1e-3)
    _frames(tank, 0, 2)
    assert _set(tank, **{'inflow.fault': 'stuck'})
    tank.set_input('inflow', 3e-3)
    _frames(tank, 3, 5)
    before = exact_levels(LEVEL0, [1e-3] * 5)
    assert [p[0] for p in tank.positions()] == pytest.approx(before, abs=1e-12, rel=0)
    published = len(tank.states)
    assert tank.reset().success
    tank.spin_until(lambda: len(tank.states) > published, what='the state after reset')
    _frames(tank, 6, 8)
    after = [p[0] for p in tank.positions()[published:]]
    assert after == pytest.approx(exact_levels(LEVEL0, [3e-3] * 3), abs=1e-12, rel=0)
    assert tank.node.get_parameter('inflow.fault').value == 'stuck'


# ---------------------------------------------------------- nodes/recorder.py

def test_a_recorded_message_logs_its_reception_time(ros, tmp_path):
    """
    ``record`` writes the reception time as ``log_time`` and the send time as ``publish_time``.

    Five messages 0.3 s apart, read back with the mcap reader: each send time lies
    within the wall-clock interval around its ``publish()``, the reception at or after
    it and before the next message was sent.  Planted: ``log_time`` = the send time.
    """
    from mcap.reader import make_reader
    node = rclpy.create_node('rec_time_pub', namespace='/rec_time')
    pub = node.create_publisher(Float64, 'x', 10)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    bag = tmp_path / 'bag'
    proc = subprocess.Popen([installed('record'), '-o', str(bag), '--namespace', '/rec_time'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    windows = []
    try:
        spin_until(executor, lambda: pub.get_subscription_count() > 0, 30.0, 'the recorder')
        for i in range(5):
            before = time.time_ns()
            pub.publish(Float64(data=float(i)))
            windows.append((before, time.time_ns()))
            spin_for(executor, 0.3)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
        executor.shutdown(timeout_sec=0.0)
        node.destroy_node()
    assert proc.returncode == 0, err
    with open(bag / 'bag_0.mcap', 'rb') as stream:
        times = [(m.log_time, m.publish_time) for _, c, m in make_reader(stream).iter_messages()
                 if c.topic == '/rec_time/x']
    assert len(times) == 5
    for k, ((log_time, publish_time), (before, after)) in enumerate(zip(times, windows)):
        assert before <= publish_time <= after, k
        assert publish_time < log_time, k
        if k + 1 < len(windows):
            assert log_time < windows[k + 1][0], k
