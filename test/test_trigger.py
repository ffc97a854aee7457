"""
Event-triggered sensor and controller: the nodes over real DDS, and the offline loop.

With ``trigger: event`` the sensor measures each input sample as it arrives
and the controller computes on each measurement; offline, ``loop`` models
the same (no sample of delay before an event-triggered node).
"""

import time

from dynsim_ros.loop import offline
from dynsim_ros.loop.scenario import load_scenario
from dynsim_ros.nodes.controller_node import ControllerNode
from dynsim_ros.nodes.sensor_node import SensorNode
from dynsim_ros.params.spec import ParameterError
from dynsim_ros.settings.sensor import all_parameters
import numpy as np
from plant_harness import spin_for, spin_until
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

EVENT = ('/table/sensor:\n  ros__parameters:\n    trigger: event\n'
         '/table/controller:\n  ros__parameters:\n    trigger: event\n')


def test_trigger_spec_refuses_other_values():
    """The sensor's trigger is 'timer' or 'event'; the message names both."""
    spec = {p.name: p for p in all_parameters()}['trigger']
    assert spec.default == 'timer' and spec.read_only
    with pytest.raises(ParameterError, match="trigger.*'sometimes'.*timer.*event"):
        spec.validate('sometimes')


def test_offline_event_loop_measures_each_frame_and_computes_at_once(tmp_path):
    """Measurements at every published frame, a command at each, no sample of delay."""
    path = tmp_path / 'event.yaml'
    path.write_text(EVENT)
    timer = offline.run(load_scenario('table', duration=2.0))
    event = offline.run(load_scenario('table', params_files=[str(path)], duration=2.0))
    np.testing.assert_array_equal(event.measurement.t, event.output.t)
    np.testing.assert_array_equal(event.command.t, event.measurement.t)
    # The measurement of frame n is the controlled output of frame n (no noise-free lag:
    # the table's sensor adds 10 um noise only).
    assert np.abs(event.measurement.v - event.output.v).max() < 1e-4
    # One sample less delay on two hops: a smaller peak than the timer loop's.
    assert np.abs(event.output.v).max() < np.abs(timer.output.v).max()
    assert 'sensor triggered by each plant frame' in event.note


@pytest.fixture
def ros():
    """Initialise rclpy for one test and shut it down afterwards."""
    rclpy.init()
    yield
    rclpy.try_shutdown()


def _nodes(*nodes):
    """Return an executor spinning ``nodes`` and a driver node."""
    driver = rclpy.create_node('trigger_driver')
    executor = SingleThreadedExecutor()
    for node in nodes + (driver,):
        executor.add_node(node)
    return executor, driver


@pytest.mark.ros
def test_event_sensor_measures_each_input_sample(ros):
    """Five inputs give five measurements, each soon after its input, none between."""
    sensor = SensorNode(parameter_overrides=[
        Parameter('trigger', value='event'), Parameter('sample_time', value=0.05)])
    executor, driver = _nodes(sensor)
    got = []
    driver.create_subscription(Float64, 'measurement',
                               lambda m: got.append((time.monotonic(), m.data)), 10)
    pub = driver.create_publisher(Float64, 'input', 10)
    try:
        spin_until(executor, lambda: pub.get_subscription_count() > 0, 10.0, 'discovery')
        sent = []
        for i in range(5):
            sent.append(time.monotonic())
            pub.publish(Float64(data=float(i)))
            spin_until(executor, lambda: len(got) > i, 10.0, f'measurement {i}')
            # Ten sample times without input: a leftover 0.05 s timer would measure again.
            spin_for(executor, 0.5)
        assert [v for _, v in got] == [0.0, 1.0, 2.0, 3.0, 4.0]
        assert max(t - s for (t, _), s in zip(got, sent)) < 2.0  # each from its input
    finally:
        executor.shutdown(timeout_sec=0.0)
        sensor.destroy_node()
        driver.destroy_node()


@pytest.mark.ros
def test_event_controller_computes_on_each_measurement(ros):
    """A command per measurement, the failsafe before the first, a P law on each."""
    controller = ControllerNode(parameter_overrides=[
        Parameter('trigger', value='event'), Parameter('sample_time', value=0.05),
        Parameter('kp', value=2.0), Parameter('ki', value=0.0), Parameter('kd', value=0.0),
        Parameter('failsafe_command', value=-7.0), Parameter('initial_setpoint', value=1.0)])
    executor, driver = _nodes(controller)
    got = []
    driver.create_subscription(Float64, 'command', lambda m: got.append(m.data), 10)
    pub = driver.create_publisher(Float64, 'measurement', 10)
    try:
        spin_until(executor, lambda: pub.get_subscription_count() > 0 and got, 10.0,
                   'the failsafe command before any measurement')
        assert got[-1] == -7.0
        start = len(got)

        def computed():
            # A failsafe tick may still come before the first measurement arrives.
            return [c for c in got[start:] if c != -7.0]
        for i, y in enumerate((0.0, 0.5, 0.25)):
            pub.publish(Float64(data=y))
            spin_until(executor, lambda: len(computed()) > i, 5.0, f'command {i}')
            # Ten sample times without a measurement: a 0.05 s timer would compute again.
            spin_for(executor, 0.5)
        # kp (r - y) for each measurement, in order, none from the timer.
        assert computed() == [2.0, 1.0, 1.5]
    finally:
        executor.shutdown(timeout_sec=0.0)
        controller.destroy_node()
        driver.destroy_node()
