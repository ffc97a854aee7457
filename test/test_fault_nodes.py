"""
Faults switched on and off at run time through the parameter services, over real DDS.

The plant runs under a test clock (``plant_harness``), a linear tank with
``zoh`` whose frames are exact: ``H(n+1) = e^(-h/tau) H(n) + R (1 - e^(-h/tau)) F(n)``
with ``F(n)`` what the model gets after the actuator fault.  The sensor runs
in-process on its own timer; each measurement is checked against the
fault's equation for the value it measured.
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from dynsim_ros.nodes.sensor_node import SensorNode
from dynsim_ros.nodes.service_calls import call
from plant_harness import Harness, T0
import pytest
from rcl_interfaces.msg import Log
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import Float64

pytestmark = [pytest.mark.ros, pytest.mark.usefixtures('ros_module')]

AREA, RESISTANCE, LEVEL0 = 0.01, 400.0, 0.1
H, H_NS = 0.05, 50_000_000


def set_remote(harness, client, **values):
    """Set parameters through the node's parameter service; return the results."""
    params = [Parameter(k, value=v) for k, v in values.items()]
    return call(lambda: client.set_parameters(params),
                lambda dt: harness.executor.spin_once(timeout_sec=dt), 20.0,
                'set_parameters').results


def exact(level, inflows):
    """Return the levels after each held inflow."""
    decay = math.exp(-H / (AREA * RESISTANCE))
    levels = [level]
    for f in inflows:
        levels.append(decay * levels[-1] + RESISTANCE * (1.0 - decay) * f)
    return levels


def test_actuator_faults_switch_at_run_time_and_show_on_diagnostics():
    """stuck, loss, saturation, then none, set with ``ros2 param set``-like requests."""
    tank = Harness('tank', {'area': AREA, 'resistance': RESISTANCE, 'initial_level': LEVEL0,
                            'integrator': 'zoh', 'step_size': H, 'diagnostics_period': 0.1})
    logs = []
    tank.driver.create_subscription(Log, '/rosout', logs.append, 100)
    client = AsyncParameterClient(tank.driver, tank.node.get_fully_qualified_name())
    tank.spin_until(client.services_are_ready, what='parameter services')
    frame = iter(range(1000))
    try:
        tank.set_input('inflow', 1e-3)
        for _ in range(3):
            tank.frame(T0 + next(frame) * H_NS)
        assert all(r.successful for r in set_remote(tank, client, **{'inflow.fault': 'stuck'}))
        tank.set_input('inflow', 2e-3)
        for _ in range(3):
            tank.frame(T0 + next(frame) * H_NS)
        start = len(tank.diagnostics)
        tank.spin_until(lambda: len(tank.diagnostics) >= start + 2, what='diagnostics')
        status = tank.diagnostics[-1]
        values = {kv.key: kv.value for kv in status.values}
        assert status.level == b'\x01' and "actuator fault on input 'inflow': stuck since" \
            in status.message, status.message
        assert values['actuator_fault.inflow'].startswith('stuck since t = ')
        assert all(r.successful for r in set_remote(
            tank, client, **{'inflow.fault': 'loss', 'inflow.fault_effectiveness': 0.25}))
        for _ in range(3):
            tank.frame(T0 + next(frame) * H_NS)
        bad = set_remote(tank, client, **{'inflow.fault_low': 5e-4, 'inflow.fault_high': 1e-4})
        assert bad[0].successful and not bad[1].successful
        assert 'inflow.fault_high' in bad[1].reason
        assert all(r.successful for r in set_remote(
            tank, client, **{'inflow.fault': 'saturation', 'inflow.fault_high': 1.5e-3}))
        for _ in range(3):
            tank.frame(T0 + next(frame) * H_NS)
        assert all(r.successful for r in set_remote(tank, client, **{'inflow.fault': 'none'}))
        for _ in range(3):
            tank.frame(T0 + next(frame) * H_NS)
        # Frame k publishes H(k); the inflow in force at frame k makes H(k + 1).
        inflows = [1e-3] * 3 + [1e-3] * 3 + [5e-4] * 3 + [1.5e-3] * 3 + [2e-3] * 2
        levels = [p[0] for p in tank.positions()]
        assert levels == pytest.approx(exact(LEVEL0, inflows), abs=1e-12, rel=0)
        warned = [m.msg for m in logs if "actuator fault on input 'inflow'" in m.msg]
        tank.spin_until(lambda: any('cleared' in m.msg for m in logs), what='the cleared log')
        warned = [m.msg for m in logs if "actuator fault on input 'inflow'" in m.msg]
        assert [w.split(':')[1].split()[0] for w in warned] == ['stuck', 'loss', 'saturation']
        start = len(tank.diagnostics)
        tank.spin_until(lambda: len(tank.diagnostics) >= start + 2, what='diagnostics')
        assert tank.diagnostics[-1].level == b'\x00'
    finally:
        tank.close()


class SensorRig:
    """A sensor node and a probe in this process, spun by the test."""

    def __init__(self, params):
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        self.node = SensorNode('fault_sensor', parameter_overrides=overrides)
        self.probe = rclpy.create_node('fault_sensor_probe')
        self.input = self.probe.create_publisher(Float64, 'input', 10)
        self.measurements = []
        self.statuses = []
        self.probe.create_subscription(Float64, 'measurement',
                                       lambda m: self.measurements.append(m.data), 100)
        self.probe.create_subscription(
            DiagnosticArray, '/diagnostics', lambda m: self.statuses.extend(
                s for s in m.status if s.name == '/fault_sensor: sensor'), 10)
        self.client = AsyncParameterClient(self.probe, '/fault_sensor')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.executor.add_node(self.probe)
        assert self.spin(10.0, lambda: self.input.get_subscription_count() > 0
                         and self.node._publisher.get_subscription_count() > 0
                         and self.client.services_are_ready())

    def spin(self, seconds, until):
        """Spin until ``until()`` or ``seconds`` pass; return ``until()``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            self.executor.spin_once(timeout_sec=0.01)
        return until()

    def set_params(self, **values):
        """Set parameters through the parameter service; return the results."""
        request = [Parameter(k, value=v) for k, v in values.items()]
        return call(lambda: self.client.set_parameters(request),
                    lambda dt: self.executor.spin_once(timeout_sec=dt), 20.0,
                    'set_parameters').results

    def measure(self, count):
        """Return the next ``count`` measurements."""
        start = len(self.measurements)
        assert self.spin(10.0, lambda: len(self.measurements) >= start + count)
        return self.measurements[start:start + count]

    def close(self):
        """Destroy both nodes."""
        self.executor.shutdown(timeout_sec=0.0)
        self.node.destroy_node()
        self.probe.destroy_node()


def test_sensor_faults_switch_at_run_time_and_show_on_diagnostics():
    """offset, gain, dropout, stuck and none on a running sensor, through parameter services."""
    rig = SensorRig({'sample_time': 0.02, 'seed': 3})
    try:
        rig.input.publish(Float64(data=2.0))
        assert rig.measure(2) == [2.0, 2.0]
        assert all(r.successful for r in rig.set_params(fault='offset', fault_offset=0.5))
        rig.measure(1)                   # the sample may straddle the change
        assert rig.measure(3) == [2.5] * 3
        count = len(rig.statuses)
        assert rig.spin(5.0, lambda: len(rig.statuses) > count)
        status = rig.statuses[-1]
        assert status.level == b'\x01' and 'sensor fault: offset 0.5 since t = ' in status.message
        assert all(r.successful for r in rig.set_params(fault='gain', fault_gain=3.0))
        rig.measure(1)
        assert rig.measure(3) == [6.0] * 3
        assert all(r.successful for r in rig.set_params(fault='stuck'))
        rig.measure(1)
        rig.input.publish(Float64(data=7.0))
        assert rig.measure(5) == [6.0] * 5
        bad = rig.set_params(fault='frozen')
        assert not bad[0].successful and "'stuck'" in bad[0].reason
        assert rig.node.sensor.params['fault'] == 'stuck'
        assert all(r.successful for r in rig.set_params(fault='dropout'))
        rig.spin(0.1, lambda: False)
        before = len(rig.measurements)
        rig.spin(0.3, lambda: False)
        assert len(rig.measurements) == before and rig.node.sensor.fault.suppressed >= 10
        assert all(r.successful for r in rig.set_params(fault='none'))
        assert rig.measure(3) == [7.0] * 3
    finally:
        rig.close()
