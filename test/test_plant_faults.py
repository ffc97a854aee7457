"""
Bad input, bad parameters, stale inputs, faults and clock trouble, under a test clock.

The plant runs in-process with ``use_sim_time`` (see ``plant_harness``).
The reference trajectories are closed forms: a linear tank (no rim)
integrated with ``zoh`` and held inputs is exact,
``H(n+1) = e^(-h/tau) H(n) + R (1 - e^(-h/tau)) F(n)``, ``tau = A R``.
"""

import math
import time

from dynsim_ros.nodes.service_calls import call
from plant_harness import Harness, T0
import pytest
from rcl_interfaces.msg import Log
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

pytestmark = [pytest.mark.ros, pytest.mark.usefixtures('ros_module')]

AREA, RESISTANCE, LEVEL0 = 0.01, 400.0, 0.1
TANK = {'area': AREA, 'resistance': RESISTANCE, 'initial_level': LEVEL0, 'integrator': 'zoh',
        'diagnostics_period': 0.1}
H = 0.05
H_NS = 50_000_000


@pytest.fixture
def tank():
    """Yield a linear lab tank with zoh under the test clock."""
    harness = Harness('tank', {**TANK, 'step_size': H})
    yield harness
    harness.close()


def exact_levels(level, inflows, area=AREA, resistance=RESISTANCE, h=H):
    """Return the exact levels ``H(0..N)`` for held inflows ``F(0..N-1)``."""
    levels = [level]
    for k, inflow in enumerate(inflows):
        a = area[k] if isinstance(area, list) else area
        decay = math.exp(-h / (a * resistance))
        levels.append(decay * levels[-1] + resistance * (1.0 - decay) * inflow)
    return levels


def run_frames(harness, first, last, between=None):
    """Publish frames ``first..last``; call ``between(k)`` after each (inputs for k + 1)."""
    for k in range(first, last + 1):
        harness.frame(T0 + k * H_NS)
        if between is not None:
            harness.set_clock(T0 + k * H_NS + H_NS // 2)
            between(k)


def latest_diagnostics(harness, count=2):
    """Wait for ``count`` new plant diagnostics; return the last as (level, message, dict)."""
    start = len(harness.diagnostics)
    harness.spin_until(lambda: len(harness.diagnostics) >= start + count, what='diagnostics')
    status = harness.diagnostics[-1]
    return status.level[0], status.message, {kv.key: kv.value for kv in status.values}


def levels(harness):
    """Return the level of every published state."""
    return [p[0] for p in harness.positions()]


def test_nan_inf_and_out_of_range_inputs_are_ignored(tank):
    """Bad samples are counted and warned about; the previous sample stays in force."""
    logs = []
    tank.driver.create_subscription(Log, '/rosout', logs.append, 100)
    tank.set_input('inflow', 1e-3)
    run_frames(tank, 0, 3)
    for bad in (math.nan, math.inf, -1e-3):
        tank.set_input('inflow', bad)
    run_frames(tank, 4, 8)
    assert tank.node.inputs.rejected['inflow'] == 3
    expected = exact_levels(LEVEL0, [1e-3] * 8)
    assert levels(tank) == pytest.approx(expected, abs=1e-12, rel=0)
    level, _, values = latest_diagnostics(tank)
    assert values['input_rejected.inflow'] == '3' and level == 0
    tank.spin_until(lambda: any("input 'inflow'" in m.msg and 'nan' in m.msg for m in logs),
                    what='the warning on /rosout')


def test_stale_input_takes_failsafe_and_recovers(tank):
    """Older than input_timeout: failsafe (WARN names the input); a fresh sample restores."""
    node = tank.node
    result = node.set_parameters([Parameter('input_timeout', value=5 * H),
                                  Parameter('failsafe_inputs', value=[5e-4])])
    assert all(r.successful for r in result)
    # Arrives half a frame after frame 0: fresh for frames 1-5 (age <= 5 h), stale from 6.
    inputs = {0: 2e-3, 15: 1e-3}
    run_frames(tank, 0, 10, lambda k: k in inputs and tank.set_input('inflow', inputs[k]))
    level, message, values = latest_diagnostics(tank)
    assert level == 1 and "'inflow'" in message and 'stale' in message, message
    assert values['input_stale.inflow'] == 'true'
    run_frames(tank, 11, 19, lambda k: k in inputs and tank.set_input('inflow', inputs[k]))
    level, message, values = latest_diagnostics(tank)
    assert level == 0 and values['input_stale.inflow'] == 'false', message
    failsafe = 5e-4
    held = [failsafe] + [2e-3] * 5 + [failsafe] * 10 + [1e-3] * 3
    assert levels(tank) == pytest.approx(exact_levels(LEVEL0, held), abs=1e-12, rel=0)


def test_never_received_input_is_stale_after_timeout():
    """No sample at all: failsafe from the start, WARN once input_timeout has passed."""
    harness = Harness('tank', {**TANK, 'step_size': H, 'input_timeout': 0.1,
                               'failsafe_inputs': [1e-3]})
    try:
        run_frames(harness, 0, 1)
        level, _, values = latest_diagnostics(harness)
        assert level == 0 and values['input_age.inflow'] == 'n/a'
        run_frames(harness, 2, 4)
        level, message, _ = latest_diagnostics(harness)
        assert level == 1 and 'no sample yet' in message
        assert levels(harness) == pytest.approx(exact_levels(LEVEL0, [1e-3] * 4), abs=1e-12)
    finally:
        harness.close()


def test_parameter_rejected_at_run_time_keeps_old_value(tank):
    """Invalid run-time changes come back with a reason; the old values stay in force."""
    client = AsyncParameterClient(tank.driver, tank.node.get_fully_qualified_name())
    tank.spin_until(lambda: client.services_are_ready(), what='parameter services')
    cases = [
        (Parameter('area', value=-1.0), ["'area'", '-1.0', '> 0']),
        (Parameter('integrator', value='rk9'), ["'rk9'", "'rk4'"]),
        (Parameter('step_size', value=0.02), ['read-only']),
        (Parameter('failsafe_inputs', value=[1.0, 2.0]), ['one value per input']),
        (Parameter('failsafe_inputs', value=[-1.0]), ['[0, 10]']),
        (Parameter('max_catch_up_frames', value=0), ['max_catch_up_frames']),
    ]
    run_frames(tank, 0, 0)
    for param, words in cases:
        result = call(lambda: client.set_parameters([param]),
                      lambda dt: tank.executor.spin_once(timeout_sec=dt), 20.0,
                      'set_parameters').results[0]
        assert not result.successful, param.name
        for word in words:
            assert word in result.reason, result.reason
        value = tank.node.get_parameter(param.name).value
        assert list(value) == [] if param.name == 'failsafe_inputs' else value == {
            'area': AREA, 'integrator': 'zoh', 'input_policy': 'hold', 'step_size': H,
            'resistance': RESISTANCE, 'max_catch_up_frames': 10}[param.name]
    # subframe needs a real-time-compatible method: refused with rk4, not with zoh.
    assert tank.node.set_parameters([Parameter('integrator', value='rk4')])[0].successful
    result = tank.node.set_parameters([Parameter('input_policy', value='subframe')])[0]
    assert not result.successful and 'subframe' in result.reason and 'rk4' in result.reason
    assert tank.node.get_parameter('input_policy').value == 'hold'
    # A stiff tank (tau = 1e-4 s) is unstable for rk4 at h = 0.05 s (zoh took it).
    result = tank.node.set_parameters([Parameter('resistance', value=0.01)])[0]
    assert not result.successful, result.reason
    assert 'unstable' in result.reason and 'allow_unstable' in result.reason
    assert tank.node.get_parameter('resistance').value == RESISTANCE
    result = tank.node.set_parameters([Parameter('allow_unstable', value=True)])
    assert all(r.successful for r in result)
    result = tank.node.set_parameters([Parameter('resistance', value=0.01)])
    assert result[0].successful, result[0].reason
    # Switching allow_unstable off again while unstable is refused.
    result = tank.node.set_parameters([Parameter('allow_unstable', value=False)])[0]
    assert not result.successful and 'unstable' in result.reason


def test_model_change_applies_at_next_step_without_time_jump(tank):
    """A new area takes effect from the next step computed; stamps continue evenly."""
    tank.set_input('inflow', 1e-3)

    def change(k):
        """Double the area after frame 4."""
        if k == 4:
            assert tank.node.set_parameters([Parameter('area', value=2 * AREA)])[0].successful
    run_frames(tank, 0, 10, change)
    # x5 was computed ahead at frame 4 with the old area; steps from 5 on use the new one.
    areas = [AREA] * 5 + [2 * AREA] * 5
    assert levels(tank) == pytest.approx(exact_levels(LEVEL0, [1e-3] * 10, areas),
                                         abs=1e-12, rel=0)
    assert tank.stamps() == [T0 + k * H_NS for k in range(11)]
    level, _, values = latest_diagnostics(tank)
    assert values['integrator'] == 'zoh' and level == 0


def test_divergence_faults_until_reset():
    """An overflowing lti stops publishing, reports ERROR, logs once; reset recovers."""
    harness = Harness('lti', {'a': [1000.0], 'b': [1.0], 'c': [1.0], 'initial_state': [1.0],
                              'step_size': 0.01, 'diagnostics_period': 0.1})
    logs = []
    harness.driver.create_subscription(Log, '/rosout', logs.append, 100)
    try:
        harness.frame(T0)
        harness.set_clock(T0 + 300 * 10_000_000)  # 300 frames due at once
        # Wait for the fault's status, then until the frames published before it (state
        # and y) have all arrived: nothing new for half a second.
        harness.spin_until(lambda: any(s.level[0] == 2 for s in harness.diagnostics),
                           what='the fault in diagnostics')
        last, quiet = -1, time.monotonic()
        while time.monotonic() - quiet < 0.5:
            now = (len(harness.states), len(harness.values['y']))
            if now != last:
                last, quiet = now, time.monotonic()
            harness.spin_for(0.01)
        level, message, values = latest_diagnostics(harness)
        published = len(harness.states)
        assert len(harness.values['y']) == published
        assert 50 < published < 300
        assert all(math.isfinite(p[0]) for p in harness.positions())
        assert level == 2 and 'not finite' in message and values['mode'] == 'fault'
        harness.set_clock(T0 + 400 * 10_000_000)
        harness.spin_for(0.2)
        assert len(harness.states) == published
        harness.spin_until(lambda: [m for m in logs if m.level == Log.ERROR], what='the log')
        errors = [m for m in logs if m.level == Log.ERROR and 'fault' in m.msg]
        assert len(errors) == 1
        response = harness.reset()
        assert response.success
        harness.spin_until(lambda: len(harness.states) > published, what='a state after reset')
        after = harness.states[published]
        assert list(after.position) == [1.0]
        assert after.header.stamp.sec * 10**9 + after.header.stamp.nanosec == T0 + 400 * 10**7
        level, message, values = latest_diagnostics(harness)
        assert level == 0 and values['mode'] == 'running', message
    finally:
        harness.close()


def test_clock_steps_run_exactly_their_frames(tank):
    """A /clock step of k frames publishes exactly k frames, evenly stamped; none when still."""
    run_frames(tank, 0, 2)
    tank.set_clock(T0 + 39 * H_NS)
    tank.spin_until(lambda: len(tank.states) == 40, what='37 frames')
    tank.spin_for(0.3)
    assert tank.stamps() == [T0 + k * H_NS for k in range(40)]
    _, _, values = latest_diagnostics(tank)
    assert values['slips'] == '0' and values['catch_up_frames'] == '36'
    assert levels(tank) == pytest.approx(exact_levels(LEVEL0, [0.0] * 39), abs=1e-12)


def test_pause_and_resume_under_sim_time(tank):
    """Paused: nothing while the clock runs on; resumed: the next frame at once, no burst."""
    run_frames(tank, 0, 5)
    assert tank.pause(True).success
    tank.set_clock(T0 + 60 * H_NS)
    tank.spin_for(0.2)
    assert len(tank.states) == 6
    level, message, values = latest_diagnostics(tank)
    assert values['mode'] == 'paused' and level == 0
    assert tank.pause(False).success
    tank.spin_until(lambda: len(tank.states) == 7, what='the frame at resume')
    tank.frame(T0 + 61 * H_NS)
    tank.spin_for(0.2)
    assert tank.stamps()[5:] == [T0 + 5 * H_NS, T0 + 60 * H_NS, T0 + 61 * H_NS]
    assert levels(tank) == pytest.approx(exact_levels(LEVEL0, [0.0] * 7), abs=1e-12)
    _, _, values = latest_diagnostics(tank)
    assert values['catch_up_frames'] == '0' and values['late_callbacks'] == '0'


def test_backward_clock_reanchors_and_warns(tank):
    """The clock going back re-anchors at once (counted, WARN); the model continues."""
    run_frames(tank, 0, 5)
    back = T0 // 2
    tank.frame(back)
    tank.frame(back + H_NS)
    assert tank.stamps()[5:] == [T0 + 5 * H_NS, back, back + H_NS]
    assert levels(tank) == pytest.approx(exact_levels(LEVEL0, [0.0] * 7), abs=1e-12)

    def after_jump():
        """Return the diagnostics that count the jump."""
        return [d for d in tank.diagnostics
                if {kv.key: kv.value for kv in d.values}['clock_jumps_back'] == '1']
    tank.spin_until(after_jump, what='the jump in diagnostics')
    first = after_jump()[0]
    assert first.level[0] == 1 and 'backwards' in first.message, first.message


def test_publish_every_third_frame(tank):
    """publish_every = 3 publishes frames 0, 3, 6, ... with their own stamps."""
    assert tank.node.set_parameters([Parameter('publish_every', value=3)])[0].successful
    run_frames(tank, 0, 0)
    tank.set_clock(T0 + 9 * H_NS)
    tank.spin_until(lambda: len(tank.states) == 4, what='frames 0, 3, 6, 9')
    assert tank.stamps() == [T0 + k * H_NS for k in (0, 3, 6, 9)]
    expected = exact_levels(LEVEL0, [0.0] * 9)
    assert levels(tank) == pytest.approx(expected[::3], abs=1e-12)
