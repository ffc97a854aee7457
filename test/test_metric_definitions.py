"""
The metric definitions of doc/scenario.md and :mod:`dynsim_ros.metrics`, pinned by hand.

Every trace here is a handful of samples; every expected value is worked out
in the comment beside it from the documented definition (linear interpolation
between samples, percentages of the step), never by the code under test.
The second half sends such traces through :func:`evaluate` as a scenario
judges them: the step from the setpoint, the band from ``settling_threshold``.
"""

import dataclasses
import math

from dynsim_ros.loop.judging.evaluation import evaluate, EvaluationError, verdicts
from dynsim_ros.loop.judging.traces import Series, Trace
from dynsim_ros.loop.scenario import load_scenario
from dynsim_ros.metrics import crossing_time, peak_abs, step_info
import pytest

# A ramp 0 -> 1 over 10 s sampled each second, then flat at 1 until 20 s.
RAMP_T = list(range(21))
RAMP_Y = [min(k / 10, 1.0) for k in RAMP_T]

# An overshooting response to a unit step, sampled each second.
SHOT_T = [0, 1, 2, 3, 4, 5, 6, 7, 8]
SHOT_Y = [0.0, 0.5, 1.0, 1.3, 1.15, 0.95, 1.01, 1.0, 1.0]


def approx(value):
    """Return a tolerance for numbers worked by hand in decimal."""
    return pytest.approx(value, rel=1e-9, abs=1e-12)


def test_rise_time_is_between_the_10_and_90_percent_crossings():
    info = step_info(RAMP_T, RAMP_Y, y0=0.0, yfinal=1.0)
    # y = t / 10: 0.1 at t = 1, 0.9 at t = 9.
    assert info['rise_time'] == approx(8.0)
    # SHOT: 0.1 is 0.2 of the way from 0 to 0.5 (t = 0.2); 0.9 is 0.8 of the way from
    # 0.5 to 1.0 (t = 1.8).
    assert step_info(SHOT_T, SHOT_Y, y0=0.0, yfinal=1.0)['rise_time'] == approx(1.6)
    # Other limits: 0 % is reached at t = 0, 50 % at t = 1.
    assert step_info(SHOT_T, SHOT_Y, y0=0.0, yfinal=1.0,
                     rise_limits=(0.0, 0.5))['rise_time'] == approx(1.0)
    assert crossing_time(SHOT_T, SHOT_Y, 0.0, 1.0, 0.9) == approx(1.8)


@pytest.mark.parametrize('threshold, settling', [
    # Ramp: back inside 1 - threshold for good where y = 1 - threshold, t = 10 (1 - thr).
    (0.02, 9.8), (0.05, 9.5), (0.25, 7.5)])
def test_settling_time_of_a_ramp_for_several_bands(threshold, settling):
    info = step_info(RAMP_T, RAMP_Y, y0=0.0, yfinal=1.0, settling_threshold=threshold)
    assert info['settling_time'] == approx(settling)


@pytest.mark.parametrize('threshold, settling', [
    # 2 %: last outside at t = 5 (0.95); to the edge 0.98 on the way to 1.01 at t = 6:
    #      (0.98 - 0.95) / (1.01 - 0.95) = 0.5 -> 5.5.
    (0.02, 5.5),
    # 10 %: last outside at t = 4 (1.15); to the edge 1.1 on the way to 0.95:
    #       (1.15 - 1.1) / (1.15 - 0.95) = 0.25 -> 4.25.
    (0.10, 4.25),
    # 20 %: last outside at t = 3 (1.3); to the edge 1.2 on the way to 1.15:
    #       (1.3 - 1.2) / (1.3 - 1.15) = 2/3 -> 3.667.
    (0.20, 3.0 + 2.0 / 3.0),
    # 40 %: last outside at t = 1 (0.5); to the edge 0.6 on the way to 1.0:
    #       (0.6 - 0.5) / (1.0 - 0.5) = 0.2 -> 1.2.
    (0.40, 1.2),
])
def test_settling_time_of_an_overshoot_for_several_bands(threshold, settling):
    info = step_info(SHOT_T, SHOT_Y, y0=0.0, yfinal=1.0, settling_threshold=threshold)
    assert info['settling_time'] == approx(settling)


def test_overshoot_peak_and_steady_state_error_of_an_upward_step():
    info = step_info(SHOT_T, SHOT_Y, y0=0.0, yfinal=1.0)
    assert info['overshoot'] == approx(30.0)        # 1.3 against 1.0, step 1
    assert info['peak'] == 1.3 and info['peak_time'] == 3.0
    assert info['undershoot'] == 0.0
    assert info['steady_state_error'] == approx(0.0)
    assert info['final_value'] == 1.0


def test_a_downward_step_overshoots_downwards():
    # Setpoint 2 -> 1; the response goes down to 0.8, 0.2 beyond the setpoint.
    t = [0, 1, 2, 3, 4, 5, 6]
    y = [2.0, 1.5, 1.0, 0.8, 1.05, 1.0, 1.0]
    info = step_info(t, y, y0=2.0, yfinal=1.0)
    assert info['overshoot'] == approx(20.0)
    assert info['peak'] == 0.8 and info['peak_time'] == 3.0
    # 10 % of the way down (1.9) at t = 0.2, 90 % (1.1) at t = 1.8.
    assert info['rise_time'] == approx(1.6)
    # 2 % band [0.98, 1.02]: last outside t = 4 (1.05); to 1.02 on the way to 1.0 at
    # t = 5: 0.03 / 0.05 = 0.6 -> 4.6.
    assert info['settling_time'] == approx(4.6)
    assert info['undershoot'] == 0.0


def test_undershoot_is_against_the_step_direction():
    # Non-minimum phase: first 0.2 the wrong way on a unit step.
    info = step_info([0, 1, 2, 3], [0.0, -0.2, 0.6, 1.0], y0=0.0, yfinal=1.0)
    assert info['undershoot'] == approx(20.0) and info['overshoot'] == 0.0
    # Downward step 1 -> 0 first rising to 1.5: 50 % undershoot.
    info = step_info([0, 1, 2, 3], [1.0, 1.5, 0.2, 0.0], y0=1.0, yfinal=0.0)
    assert info['undershoot'] == approx(50.0)


def test_a_response_that_never_settles():
    # An oscillation 1 +- 0.5 about the setpoint (1.5 at odd k, 0.5 at even k > 0).
    t = list(range(10))
    y = [0.0] + [1.5 if k % 2 else 0.5 for k in t[1:]]
    info = step_info(t, y, y0=0.0, yfinal=1.0, settling_threshold=0.2)
    assert math.isnan(info['settling_time'])
    assert info['overshoot'] == approx(50.0)
    assert info['peak_time'] == 1.0
    assert info['steady_state_error'] == approx(50.0)  # y[9] = 1.5


def test_a_response_that_never_rises():
    info = step_info([0, 1, 2], [0.0, 0.05, 0.08], y0=0.0, yfinal=1.0)
    assert math.isnan(info['rise_time']) and math.isnan(info['settling_time'])
    assert info['steady_state_error'] == approx(92.0)


def test_a_response_that_settles_away_from_the_setpoint():
    # Rises to 0.9 and stays: 10 % short of the setpoint 1.
    t = [0, 1, 2, 3, 4, 5]
    y = [0.0, 0.3, 0.6, 0.9, 0.9, 0.9]
    info = step_info(t, y, y0=0.0, yfinal=1.0)
    assert info['steady_state_error'] == approx(10.0)
    assert math.isnan(info['settling_time'])         # outside 2 % of the setpoint at the end
    assert info['overshoot'] == 0.0
    # 0.1 at t = 1/3, 0.9 at t = 3.
    assert info['rise_time'] == approx(3.0 - 1.0 / 3.0)
    # ... and 10 % above it: 10 % overshoot and 10 % steady-state error.
    info = step_info(t, [0.0, 0.5, 1.0, 1.1, 1.1, 1.1], y0=0.0, yfinal=1.0)
    assert info['overshoot'] == approx(10.0)
    assert info['steady_state_error'] == approx(10.0)
    # Inside a 15 % band from t = 1 on: (0.85 - 0.5) / (1.0 - 0.5) = 0.7.
    assert step_info(t, [0.0, 0.5, 1.0, 1.1, 1.1, 1.1], y0=0.0, yfinal=1.0,
                     settling_threshold=0.15)['settling_time'] == approx(1.7)


def test_times_are_measured_from_the_first_sample():
    shifted = [t + 100.0 for t in SHOT_T]
    info = step_info(shifted, SHOT_Y, y0=0.0, yfinal=1.0)
    assert info['peak_time'] == approx(3.0) and info['settling_time'] == approx(5.5)
    assert info['rise_time'] == approx(1.6)


def test_peak_abs_is_the_largest_magnitude():
    assert peak_abs([0, 1, 2, 3], [0.0, 0.4, -0.7, 0.2]) == (0.7, 2.0)
    assert peak_abs([5, 6], [0.0, -0.1]) == (0.1, 1.0)


# ------------------------------------------------------------- through evaluate()

#: Setpoint step of the tank scenario: 0 -> 0.2 m at t = 5 s.
SETPOINT_STEP_AT = 5.0


def _setpoint_run(scenario, y, spacing=1.0):
    """Return a trace: the setpoint steps at 5 s; ``y[k]`` is the output at 5 + k spacing."""
    step = scenario.step
    output = Series.of([(SETPOINT_STEP_AT + k * spacing, v) for k, v in enumerate(y)])
    setpoint = Series.of([(0.0, step.initial), (SETPOINT_STEP_AT, step.final)])
    command = Series.of([(SETPOINT_STEP_AT, 0.0005)])
    return Trace('offline', output, setpoint, setpoint, command)


def _tank(**changes):
    """Return the tank scenario judged over 8 s, with ``changes``."""
    return dataclasses.replace(load_scenario('tank'), duration=8.0, **changes)


def test_evaluate_measures_against_the_setpoint_not_the_final_value():
    spec = {'overshoot_max': 5.0, 'steady_state_error_max': 2.0}
    scenario = _tank(spec=spec)
    assert (scenario.step.initial, scenario.step.final) == (0.0, 0.2)
    # Settles at 0.18 m: 10 % short of the setpoint 0.2 m.
    short = evaluate(scenario, _setpoint_run(scenario, [0.0, 0.1, 0.18] + [0.18] * 6))
    assert short.metrics['steady_state_error'] == approx(10.0)
    assert short.metrics['overshoot'] == 0.0
    assert math.isnan(short.metrics['settling_time'])
    assert {v.key: v.passed for v in short.verdicts} == {
        'overshoot_max': True, 'steady_state_error_max': False}
    # Settles at 0.22 m: 10 % above it, an overshoot of 10 %.
    high = evaluate(scenario, _setpoint_run(scenario, [0.0, 0.1, 0.22] + [0.22] * 6))
    assert high.metrics['overshoot'] == approx(10.0)
    assert high.metrics['steady_state_error'] == approx(10.0)
    assert not high.passed


@pytest.mark.parametrize('threshold, settling', [
    # Output 0, 0.1, 0.24, 0.19, 0.2, ... on the 0.2 m step, i.e. z = 0, 0.5, 1.2, 0.95, 1.
    # 2 %: last outside t = 3 (0.95); to 0.98 on the way to 1.0: 0.03 / 0.05 = 0.6 -> 3.6.
    (0.02, 3.6),
    # 10 %: last outside t = 2 (1.2); to 1.1 on the way to 0.95: 0.1 / 0.25 = 0.4 -> 2.4.
    (0.10, 2.4)])
def test_evaluate_uses_the_scenarios_settling_threshold(threshold, settling):
    scenario = _tank(settling_threshold=threshold, spec={'settling_time_max': 3.0})
    run = evaluate(scenario, _setpoint_run(scenario, [0.0, 0.1, 0.24, 0.19] + [0.2] * 5))
    assert run.metrics['settling_time'] == approx(settling)
    assert run.metrics['overshoot'] == approx(20.0)
    assert run.passed == (settling < 3.0)


def test_evaluate_judges_the_window_from_the_step():
    scenario = _tank(spec={'rise_time_max': 1.0})
    # Before the step the output is already moving (ignored); 10 % -> 90 %: 0.02 m at
    # t = 0.1 after the step, 0.18 m at t = 0.9: rise 0.8 s.
    trace = _setpoint_run(scenario, [0.0, 0.2, 0.2] + [0.2] * 6)
    trace.output = Series.of([(1.0, 0.5), (2.0, -0.3)]
                             + list(zip(trace.output.t, trace.output.v)))
    run = evaluate(scenario, trace)
    assert run.step_time == SETPOINT_STEP_AT
    assert run.metrics['rise_time'] == approx(0.8)
    assert run.metrics['undershoot'] == 0.0 and run.passed


def test_evaluate_peak_reduction_is_passive_over_controlled_peak():
    scenario = dataclasses.replace(load_scenario('table'), duration=3.0)
    step = scenario.step
    disturbance = Series.of([(0.0, step.initial), (SETPOINT_STEP_AT, step.final)])
    # Controlled displacement: largest |y| 0.004 m (negative) at 1 s after the step.
    output = Series.of([(SETPOINT_STEP_AT + k, v) for k, v in
                        enumerate([0.0, -0.004, 0.003, 0.001])])
    trace = Trace('offline', output, Series.of([]), Series.of([]),
                  Series.of([(SETPOINT_STEP_AT, 1.0)]), disturbance=disturbance)
    run = evaluate(scenario, trace, passive_peak=0.014)
    assert run.metrics['peak'] == 0.004 and run.metrics['peak_time'] == 1.0
    assert run.metrics['peak_reduction'] == approx(3.5)   # 0.014 / 0.004
    assert run.passed                                      # spec: at least 3x
    assert not evaluate(scenario, trace, passive_peak=0.01).passed  # 2.5x


# ------------------------------------------------ edges (found by mutation testing)

def test_a_sample_on_the_band_edge_is_inside():
    # The band is |z - 1| <= 0.25: the last sample, 0.75, is on its edge, so the response
    # has settled (at t = 2, where it reached the edge), not "still outside".
    info = step_info([0, 1, 2], [0.0, 0.5, 0.75], y0=0.0, yfinal=1.0, settling_threshold=0.25)
    assert info['settling_time'] == 2.0


def test_the_defaults_are_the_first_and_last_samples():
    # y0 = y[0] = 1, yfinal = y[-1] = 3: 50 % is 2, reached at t = 1; the response ends
    # where it should, so no steady-state error; final_value is y[-1].
    t, y = [0, 1, 2, 3], [1.0, 2.0, 3.5, 3.0]
    info = step_info(t, y)
    assert info['final_value'] == 3.0 and info['steady_state_error'] == 0.0
    assert info['overshoot'] == approx(25.0)              # 3.5 is 0.5 beyond, step 2
    assert step_info(t, y, yfinal=4.0)['final_value'] == 3.0


def test_crossing_time_is_from_the_first_sample_on_the_step_from_y0():
    # 50 % of the way from 1 to 3 is 2, reached at t = 11, 1 s after t[0] = 10.
    assert crossing_time([10, 11, 12], [1.0, 2.0, 3.0], 1.0, 3.0, 0.5) == 1.0
    with pytest.raises(ValueError, match='^no step: y0 = 2 and yfinal = 2$'):
        crossing_time([0, 1], [0.0, 1.0], 2.0, 2.0, 0.5)


def test_rise_limits_and_threshold_are_checked():
    t, y = [0, 1, 2], [0.0, 0.5, 1.0]
    assert step_info(t, y, rise_limits=(0.0, 1.0))['rise_time'] == 2.0   # 0 % to 100 %
    for limits in [(0.5, 0.5), (0.1, 1.5), (-0.1, 0.9)]:
        with pytest.raises(ValueError, match=r'^rise_limits .* must satisfy 0 <= low < high'):
            step_info(t, y, rise_limits=limits)
    with pytest.raises(ValueError, match='^settling_threshold 0.0 must be > 0$'):
        step_info(t, y, settling_threshold=0.0)


def test_samples_are_checked():
    # Equal times are allowed (not decreasing); a decrease or a NaN is refused.
    assert step_info([0, 1, 1, 2], [0.0, 0.5, 0.6, 1.0])['final_value'] == 1.0
    with pytest.raises(ValueError, match='^t must not decrease$'):
        step_info([0, 2, 1], [0.0, 0.5, 1.0])
    with pytest.raises(ValueError, match='^t and y must be finite numbers$'):
        step_info([0, 1, 2], [0.0, math.nan, 1.0])


# ------------------------------------------ verdicts and the window (found by mutation)

def test_each_requirement_is_a_strict_bound_in_its_own_words():
    spec = {'overshoot_max': 5.0, 'rise_time_max': 2.0, 'settling_time_max': 10.0,
            'steady_state_error_max': 2.0, 'peak_reduction_min': 3.0}
    at_limit = {'overshoot': 5.0, 'rise_time': 2.0, 'settling_time': 10.0,
                'steady_state_error': 2.0, 'peak_reduction': 3.0}
    got = {v.key: (v.text, v.value, v.passed, v.unit) for v in verdicts(spec, at_limit)}
    assert got == {
        'overshoot_max': ('overshoot < 5 %', 5.0, False, '%'),
        'rise_time_max': ('rise time < 2 s', 2.0, False, 's'),
        'settling_time_max': ('settling time < 10 s', 10.0, False, 's'),
        'steady_state_error_max': ('steady-state error < 2 %', 2.0, False, '%'),
        'peak_reduction_min': ('peak reduction >= 3x', 3.0, True, 'x')}
    below = {k: v * 0.99 for k, v in at_limit.items()}
    assert {v.key: v.passed for v in verdicts(spec, below)} == {
        'overshoot_max': True, 'rise_time_max': True, 'settling_time_max': True,
        'steady_state_error_max': True, 'peak_reduction_min': False}
    # Not measured (NaN, missing) or infinite: failed, the value kept as NaN.
    odd = verdicts(spec, {'overshoot': math.nan, 'peak_reduction': math.inf})
    assert [v.passed for v in odd] == [False] * 5
    assert math.isnan(odd[1].value) and odd[4].value == math.inf


def test_the_command_range_is_inclusive_within_rounding():
    def ok(spec, lo, hi):
        [verdict] = verdicts(spec, {'command_min': lo, 'command_max': hi})
        assert verdict.key == 'command_range' and verdict.value == (lo, hi)
        return verdict.passed, verdict.text
    assert ok({'command_max': 1e-3}, -5.0, 1e-3) == (True, 'command within [-inf, 0.001]')
    assert ok({'command_min': 0.0}, 0.0, 7.0) == (True, 'command within [0, inf]')
    # 1e-12 of the limit (at least 1e-12) is rounding: 1000 + 5e-10 passes, + 2e-9 not.
    assert ok({'command_max': 1e3}, 0.0, 1e3 + 5e-10)[0]
    assert not ok({'command_max': 1e3}, 0.0, 1e3 + 2e-9)[0]
    assert ok({'command_max': 1e-3}, 0.0, 1e-3 + 5e-13)[0]
    assert not ok({'command_max': 1e-3}, 0.0, 1e-3 + 2e-12)[0]
    assert ok({'command_min': -1e3}, -1e3 - 5e-10, 0.0)[0]
    assert not ok({'command_min': -1e3}, -1e3 - 2e-9, 0.0)[0]
    assert not ok({'command_min': 0.0, 'command_max': 1.0}, math.nan, 0.5)[0]
    assert not ok({'command_min': 0.0, 'command_max': 1.0}, 0.5, math.nan)[0]
    [unmeasured] = verdicts({'command_max': 1.0}, {})        # no command at all
    assert not unmeasured.passed and all(math.isnan(v) for v in unmeasured.value)


def test_evaluate_window_bounds():
    scenario = _tank(spec={'overshoot_max': 5.0})
    y = [0.0, 0.1, 0.2] + [0.2] * 6
    trace = _setpoint_run(scenario, y)
    # A wild sample 0.5 s after the window and a command there are not judged; a command
    # exactly at the window's end is.
    trace.output = Series.of(list(zip(trace.output.t, trace.output.v)) + [(13.5, 9.0)])
    trace.command = Series.of([(5.0, 1e-4), (13.0, -3e-4), (13.5, 7.0)])
    run = evaluate(scenario, trace)
    assert run.metrics['overshoot'] == 0.0 and run.passed
    assert run.metrics['peak_command'] == 3e-4
    assert (run.metrics['command_min'], run.metrics['command_max']) == (-3e-4, 7.0)
    # y0 is the setpoint before the step, not the first output sample (0.02 here): 10 %
    # (0.02 m) is reached at the step, 90 % (0.18 m) at 0.8 of the way to 0.2 at t = 2.
    late = evaluate(scenario, _setpoint_run(scenario, [0.02, 0.1, 0.2] + [0.2] * 6))
    assert late.metrics['rise_time'] == approx(1.8)


def test_evaluate_needs_two_samples_reaching_the_end_of_the_window():
    scenario = _tank(spec={})
    period = scenario.publish_period
    # Two samples, the last 2.5 publish periods before the end: judged.
    last = 8.0 - 2.5 * period
    two = _setpoint_run(scenario, [])
    two.output = Series.of([(5.0, 0.0), (5.0 + last, 0.2)])
    assert evaluate(scenario, two).metrics['final_value'] == 0.2
    short = _setpoint_run(scenario, [])
    short.output = Series.of([(5.0, 0.0), (6.0, 0.1), (5.0 + 8.0 - 3.0 * period, 0.2)])
    with pytest.raises(EvaluationError, match=r"^too few samples of 'level' after the step: "
                       r'the last is at 7\.970 s after it, 8 s were to be judged$'):
        evaluate(scenario, short)
    none = _setpoint_run(scenario, [])
    with pytest.raises(EvaluationError, match='the last is at none after it'):
        evaluate(scenario, none)
    no_step = _setpoint_run(scenario, [0.0] * 9)
    no_step.setpoint = Series.of([(0.0, 0.0)])
    with pytest.raises(EvaluationError,
                       match=r"^no setpoint step to 0\.2 was recorded on 'setpoint'$"):
        evaluate(scenario, no_step)


def test_evaluate_without_commands_and_a_zero_peak():
    scenario = dataclasses.replace(load_scenario('table'), duration=3.0)
    step = scenario.step
    trace = Trace('offline', Series.of([(5.0 + k, 0.0) for k in range(4)]), Series.of([]),
                  Series.of([]), Series.of([]),
                  disturbance=Series.of([(0.0, step.initial), (5.0, step.final)]))
    run = evaluate(scenario, trace, passive_peak=0.01)
    assert run.metrics['peak_reduction'] == math.inf and not run.passed  # not finite
    assert all(math.isnan(run.metrics[k]) for k in ('peak_command', 'command_min',
                                                    'command_max'))
