"""
Promises of the plant node that only a running node can show.

Parameter descriptors as ``ros2 param describe`` shows them (asked through
the node's ``describe_parameters`` service), ``diagnostics_period`` read-only,
the diagnostics values under simulated time, the throttling of bad-sample
warnings on ``/rosout``, and the start-up stability check of a nonlinear
plant linearised about its initial state.

Expected values are written out here: for the square-root tank
``A H' = F - c sqrt(H)`` the linearisation about ``H0`` has the eigenvalue
``-c / (2 A sqrt(H0))``, and Euler is stable for ``h |lambda| <= 2``.
"""

import math
import subprocess
import time

from conftest import installed
from diagnostic_msgs.msg import DiagnosticArray
from dynsim_ros.nodes.service_calls import call
from plant_harness import Harness, T0
import pytest
from rcl_interfaces.msg import Log, ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

pytestmark = pytest.mark.ros

#: A small square-root tank: A = 1e-3 m^2, c = 1e-3 m^2.5/s, so lambda(H0) = -1/(2 sqrt(H0)).
SQRT_TANK = {'outflow_model': 'sqrt', 'area': 1e-3, 'discharge_coefficient': 1e-3}


def euler_limit(h0):
    """Return the largest stable Euler step [s] of SQRT_TANK linearised about ``h0``."""
    lam = SQRT_TANK['discharge_coefficient'] / (2.0 * SQRT_TANK['area'] * math.sqrt(h0))
    return 2.0 / lam


@pytest.fixture(scope='module', autouse=True)
def ros():
    """Initialise rclpy for this module."""
    rclpy.init()
    yield
    rclpy.shutdown()


class Prober:
    """A test node with its own executor, to call a node's services."""

    def __init__(self, name):
        self.node = Node(name)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def call(self, srv_type, service, request, timeout=15.0):
        """Call ``service`` once it is up; return the response."""
        client = self.node.create_client(srv_type, service)
        try:
            assert client.wait_for_service(timeout_sec=timeout), f'{service} not up'
            return call(lambda: client.call_async(request),
                        lambda dt: self.executor.spin_once(timeout_sec=dt), timeout, service)
        finally:
            self.node.destroy_client(client)

    def close(self):
        """Destroy the node."""
        self.executor.shutdown(timeout_sec=0.0)
        self.node.destroy_node()


@pytest.fixture(scope='module')
def tank_process():
    """Run tank_plant as /promise/tank; yield a Prober for it."""
    proc = subprocess.Popen([installed('tank_plant'), '--ros-args', '-r', '__ns:=/promise'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    prober = Prober('promise_prober')
    try:
        yield prober
    finally:
        prober.close()
        proc.terminate()
        try:
            proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()


def test_parameter_descriptors_as_ros2_param_describe_shows(tank_process):
    """Description with unit, allowed values, range and read-only, per parameter."""
    names = ['area', 'integrator', 'step_size', 'diagnostics_period', 'max_catch_up_frames']
    got = tank_process.call(DescribeParameters, '/promise/tank/describe_parameters',
                            DescribeParameters.Request(names=names)).descriptors
    desc = {d.name: d for d in got}
    assert sorted(desc) == sorted(names)
    area = desc['area']
    assert area.type == ParameterType.PARAMETER_DOUBLE
    assert area.description == 'cross-sectional area of the tank [m^2]'
    assert area.additional_constraints == 'a finite number > 0 [m^2]'
    assert not area.read_only
    integrator = desc['integrator']
    assert integrator.type == ParameterType.PARAMETER_STRING
    assert integrator.additional_constraints.startswith('one of ')
    for name in ("'euler'", "'rk4'", "'rk2_midpoint'"):
        assert name in integrator.additional_constraints
    step = desc['step_size']
    assert step.read_only
    assert step.additional_constraints == 'a finite number >= 0.0001 and <= 3600 [s]'
    assert [(r.from_value, r.to_value) for r in step.floating_point_range] == [(1e-4, 3600.0)]
    period = desc['diagnostics_period']
    assert period.read_only
    assert period.description == 'wall-clock period of the diagnostics [s]'
    assert [(r.from_value, r.to_value) for r in period.floating_point_range] == [(0.05, 60.0)]
    catch_up = desc['max_catch_up_frames']
    assert catch_up.type == ParameterType.PARAMETER_INTEGER
    assert [(r.from_value, r.to_value) for r in catch_up.integer_range] == [(1, 100_000)]


def test_diagnostics_period_is_read_only(tank_process):
    """Setting diagnostics_period at run time is refused, naming it; the value stays."""
    request = SetParameters.Request(
        parameters=[Parameter('diagnostics_period', value=0.2).to_parameter_msg()])
    result = tank_process.call(SetParameters, '/promise/tank/set_parameters',
                               request).results[0]
    assert not result.successful
    assert 'diagnostics_period' in result.reason and 'read-only' in result.reason
    values = tank_process.call(GetParameters, '/promise/tank/get_parameters',
                               GetParameters.Request(names=['diagnostics_period'])).values
    assert values[0].double_value == 1.0


def _values(status):
    """Return a status's values as a dict."""
    return {kv.key: kv.value for kv in status.values}


def _status_after(harness, frames_run):
    """Return the first plant status (and its values) that counts ``frames_run`` frames."""
    harness.diagnostics.clear()

    def matching():
        return [s for s in harness.diagnostics
                if _values(s).get('frames_run') == str(frames_run)]

    harness.spin_until(matching, what=f'a status with frames_run {frames_run}')
    status = matching()[0]
    return status, _values(status)


def test_diagnostics_values_under_simulated_time():
    """Simulated time, stability, model health, lateness and compute time, by value."""
    h, h_ns, n = 0.05, 50_000_000, 10
    harness = Harness('tank', {**SQRT_TANK, 'initial_level': 1.0, 'integrator': 'euler',
                               'step_size': h, 'diagnostics_period': 0.05})
    try:
        for k in range(n + 1):
            harness.frame(T0 + k * h_ns)
        status, values = _status_after(harness, n + 1)
        assert values['simulated_time'] == '0.5'  # frames 0 .. 10 of 0.05 s
        # Linearised about H0 = 1: lambda = -0.5 1/s, Euler stable up to 4 s.
        assert float(values['max_stable_step']) == pytest.approx(euler_limit(1.0), rel=1e-5)
        assert float(values['stability_margin']) == pytest.approx(euler_limit(1.0) / h,
                                                                  rel=1e-5)
        assert values['model_health'] == 'ok' and values['fault'] == ''
        # Each frame ran when the clock reached its stamp: no lateness at all.
        for key in ('lateness_p50', 'lateness_p99', 'lateness_max'):
            assert float(values[key]) == 0.0, (key, values[key])
        mean, worst = float(values['compute_mean']), float(values['compute_max'])
        assert 0.0 < mean <= worst < 0.5
        assert values['slips'] == '0' and values['late_callbacks'] == '0'
    finally:
        harness.close()
    empty = Harness('tank', {'initial_level': 0.0, 'diagnostics_period': 0.05})
    try:
        empty.frame(T0)
        _, values = _status_after(empty, 1)
        assert values['model_health'] == 'tank empty'
        assert values['simulated_time'] == '0'
    finally:
        empty.close()


def test_bad_sample_warnings_are_throttled():
    """Twenty NaN inflow samples within a second: all counted, one warning on /rosout."""
    harness = Harness('tank', {'diagnostics_period': 0.05}, sim_time=False,
                      namespace='/throttle')
    logs = []
    harness.driver.create_subscription(Log, '/rosout', logs.append, 100)
    try:
        for _ in range(20):
            harness.set_input('inflow', math.nan)
        assert harness.node.inputs.rejected['inflow'] == 20
        harness.spin_until(lambda: any('sample' in m.msg and 'ignored' in m.msg
                                       for m in logs), what='the warning on /rosout')
        harness.spin_for(0.5)  # any further warnings would be on their way by now
        warnings = [m for m in logs if m.name == 'throttle.tank' and 'ignored' in m.msg]
        assert len(warnings) == 1, [m.msg for m in warnings]
        assert warnings[0].level == Log.WARN and 'nan' in warnings[0].msg
    finally:
        harness.close()


@pytest.mark.parametrize('h0, starts', [(1.0, True), (0.25, False)])
def test_start_up_stability_check_linearises_about_the_initial_state(h0, starts):
    """Euler at 3 s: stable about H0 = 1 m (limit 4 s), refused about 0.25 m (limit 2 s)."""
    assert (3.0 <= euler_limit(h0)) == starts
    args = [installed('tank_plant'), '--ros-args', '-r', f'__ns:=/stab{int(h0 * 100)}',
            '-p', 'integrator:=euler', '-p', 'step_size:=3.0', '-p', f'initial_level:={h0}']
    for name, value in SQRT_TANK.items():
        args += ['-p', f'{name}:={value}']
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    prober = Prober(f'stability_prober_{int(h0 * 100)}')
    statuses = []
    prober.node.create_subscription(DiagnosticArray, '/diagnostics', statuses.append, 10)
    try:
        if not starts:
            _, err = proc.communicate(timeout=30)
            assert proc.returncode == 2, err
            assert 'unstable' in err and 'euler' in err and 'allow_unstable' in err, err
            assert 'Traceback' not in err
            return
        name = f'/stab{int(h0 * 100)}/tank: plant'
        deadline = time.monotonic() + 30.0
        while proc.poll() is None and not any(
                s.name == name for m in statuses for s in m.status):
            assert time.monotonic() < deadline, 'no diagnostics from the plant'
            prober.executor.spin_once(timeout_sec=0.05)
        assert proc.poll() is None, proc.communicate()[1]
        status = next(s for m in statuses for s in m.status if s.name == name)
        values = {kv.key: kv.value for kv in status.values}
        assert float(values['max_stable_step']) == pytest.approx(euler_limit(h0), rel=1e-5)
    finally:
        prober.close()
        if proc.poll() is None:
            proc.terminate()
            proc.communicate(timeout=10)
