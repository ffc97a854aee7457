"""The step advice in-process: the 1-2-5 step, a method's cost and share, its numbers."""

import cmath
import math
import types

from dynsim_ros.models.base import Model
from dynsim_ros.numerics import advice as advice_module
from dynsim_ros.numerics.advice import (
    Advice, advise, MethodAdvice, nice_step, realtime_compatible, time_call)
from dynsim_ros.numerics.integrators import make_integrator
import numpy as np
import pytest
from scipy.optimize import brentq

#: The first-order plant's eigenvalue [1/s]: ``x' = -x + u``, tau = 1 s.
LAM = -1.0
TARGET = 1e-3
STEP = 0.01


class Lag(Model):
    """``x' = -x + u``: one real eigenvalue at -1 1/s."""

    name = 'lag'
    linear = True
    state_names = ('x',)
    input_names = ('u',)
    output_names = ('x',)

    def f(self, t, x, u):
        """Return ``-x + u``."""
        return -np.asarray(x, dtype=float) + np.asarray(u, dtype=float)

    def g(self, t, x, u):
        """Return the state."""
        return np.array(x, dtype=float)

    def initial_state(self):
        """Return 1."""
        return np.ones(1)

    def matrices(self):
        """Return ``A = -1, B = 1, C = 1, D = 0``."""
        return -np.eye(1), np.eye(1), np.eye(1), np.zeros((1, 1))


@pytest.mark.parametrize('step, expected', [
    (0.037, 0.02), (0.05, 0.05), (0.0999, 0.05), (7.3, 5.0), (1.0, 1.0), (0.3, 0.2),
    (1234.0, 1000.0), (0.000123, 0.0001),
    # 0.6 / 3 is 0.19999999999999998: a rounding below 0.2 still gives 0.2.
    (0.6 / 3, 0.2),
    # Not positive and finite: returned as given.
    (math.inf, math.inf), (0.0, 0.0), (-1.0, -1.0)])
def test_nice_step_is_the_largest_1_2_5_value_not_above(step, expected):
    assert nice_step(step) == pytest.approx(expected, rel=1e-15, abs=0.0)


def _method(evaluations, recommended):
    """Return a MethodAdvice with only the numbers :meth:`cost` reads."""
    return MethodAdvice('m', evaluations, '', True, recommended_step=recommended)


def test_run_step_is_the_recommended_one_or_the_judged_step_when_unlimited():
    assert _method(4, None).run_step(STEP) is None
    assert _method(4, 0.02).run_step(STEP) == 0.02
    assert _method(0, math.inf).run_step(STEP) == STEP


def test_cost_is_evaluations_per_simulated_second_at_the_run_step():
    # 4 evaluations every 0.02 s: 200 per second.
    assert _method(4, 0.02).cost(STEP) == pytest.approx(200.0)
    # zoh (no evaluation) counts its update as one: 1 / 0.5 s.
    assert _method(0, 0.5).cost(STEP) == pytest.approx(2.0)
    # Unlimited: 3 evaluations at the judged 0.01 s.
    assert _method(3, math.inf).cost(STEP) == pytest.approx(300.0)
    # No recommendation: never the cheapest.
    assert _method(1, None).cost(STEP) == math.inf


def test_budget_share_is_the_frame_fraction_of_the_computation():
    zoh = MethodAdvice('zoh', 0, '', True, recommended_step=0.01)
    rk4 = MethodAdvice('rk4', 4, '', True, recommended_step=0.02)
    advice = Advice(STEP, TARGET, None, 'hold', (), (), (zoh, rk4), rk4, None, None,
                    derivative_time=2e-6, update_time=1e-6)
    # zoh: one 1e-6 s update per 0.01 s frame; rk4: 4 x 2e-6 s per 0.02 s frame.
    assert advice.budget_share(zoh) == pytest.approx(1e-4)
    assert advice.budget_share(rk4) == pytest.approx(4e-4)


@pytest.mark.parametrize('name, policy, expected', [
    ('rk4', 'hold', True), ('rk4', 'subframe', False), ('rk3_rt', 'subframe', True),
    ('euler', 'delay', True), ('euler', 'exact', False)])
def test_realtime_compatible_with_the_policy(name, policy, expected):
    assert realtime_compatible(make_integrator(name), policy) is expected


class FakeClock:
    """A ``perf_counter`` that advances only when the timed function is called."""

    def __init__(self, duration):
        self.now = 100.0
        self.calls = 0
        self.duration = duration   # duration(k) [s] of call k (0: the warm-up call)

    def perf_counter(self):
        return self.now

    def function(self):
        self.now += self.duration(self.calls)
        self.calls += 1


def _time_call(monkeypatch, duration, budget=0.02):
    clock = FakeClock(duration)
    monkeypatch.setattr(advice_module, 'time', types.SimpleNamespace(
        perf_counter=clock.perf_counter))
    return time_call(clock.function, budget)


def test_time_call_batches_calls_too_fast_to_time(monkeypatch):
    # 1 us a call: batches of 1, 4, 16, 64 are under 0.1 ms, 256 is timed; each
    # sample is the batch's time over its size, 1 us.
    assert _time_call(monkeypatch, lambda k: 1e-6) == pytest.approx(1e-6, rel=1e-6)
    # 30 us: a batch of 4 (120 us) is timed; 30 us a sample.
    assert _time_call(monkeypatch, lambda k: 3e-5) == pytest.approx(3e-5, rel=1e-6)


def test_time_call_samples_for_the_whole_budget(monkeypatch):
    # The warm-up and five calls of 1 ms, then 0.2 ms: the five take 5 ms of the
    # 20 ms budget, then about 75 of 0.2 ms follow, so the median is 0.2 ms.
    assert _time_call(monkeypatch, lambda k: 1e-3 if k <= 5 else 2e-4) == pytest.approx(
        2e-4, rel=1e-6)


def test_time_call_takes_at_least_five_samples(monkeypatch):
    # Call k takes k x 10 ms: the budget is spent after two, but five are taken:
    # the median of 10, 20, 30, 40, 50 ms.
    assert _time_call(monkeypatch, lambda k: 0.01 * max(k, 1)) == pytest.approx(
        0.03, rel=1e-6)


def _euler_error(h):
    """Return Euler's root error on ``x' = -x``: ``zeta = 1 - h``, ``e = ln(1 - h)/(-h) - 1``."""
    return math.log1p(-h) / -h - 1.0


def _rk4_error(h):
    """Return RK-4's: ``zeta = 1 - h + h^2/2 - h^3/6 + h^4/24``."""
    zeta = 1.0 - h + h ** 2 / 2 - h ** 3 / 6 + h ** 4 / 24
    return math.log(zeta) / -h - 1.0


@pytest.fixture(scope='module')
def lag_advice():
    """Return the advice on the lag at 0.01 s, hold, target 1e-3, no bandwidth."""
    return advise(Lag(), [LAM], STEP, TARGET, 'hold')


def _by_name(advice):
    return {m.integrator: m for m in advice.methods}


def test_each_method_is_judged_by_the_textbook_formulas(lag_advice):
    methods = _by_name(lag_advice)
    euler, rk4, zoh = methods['euler'], methods['rk4'], methods['zoh']
    assert euler.evaluations == 1 and rk4.evaluations == 4
    assert euler.error_at_step == pytest.approx(abs(_euler_error(STEP)), rel=1e-9)
    assert rk4.error_at_step == pytest.approx(abs(_rk4_error(STEP)), rel=1e-6)
    assert euler.worst_eigenvalue == LAM
    # Euler's region: |1 - h| <= 1, h <= 2 s; RK-4's real-axis limit: R(-h) = 1 again.
    assert euler.max_stable_step == pytest.approx(2.0, rel=1e-9)
    rk4_limit = brentq(lambda h: -h + h ** 2 / 2 - h ** 3 / 6 + h ** 4 / 24, 2, 3)
    assert rk4.max_stable_step == pytest.approx(rk4_limit, rel=1e-9)
    # The target steps: |e| = 1e-3 (Euler near 0.002 s, RK-4 near (120e-3)^(1/4) s).
    h_euler = brentq(lambda h: _euler_error(h) - TARGET, 1e-4, 0.1)
    h_rk4 = brentq(lambda h: abs(_rk4_error(h)) - TARGET, 0.1, 1.0)
    assert euler.target_step == pytest.approx(h_euler, rel=1e-6)
    assert rk4.target_step == pytest.approx(h_rk4, rel=1e-6)
    assert euler.evaluations_per_second == pytest.approx(1.0 / h_euler, rel=1e-6)
    assert rk4.evaluations_per_second == pytest.approx(4.0 / h_rk4, rel=1e-6)
    # The 1-2-5 steps below them: 0.001 s and 0.5 s.
    assert euler.recommended_step == pytest.approx(0.001)
    assert rk4.recommended_step == pytest.approx(0.5)
    # zoh: exact, unlimited, no evaluation count; no bandwidth, no input numbers.
    assert zoh.error_at_step == 0.0 and zoh.target_step == math.inf
    assert zoh.max_stable_step == math.inf and zoh.recommended_step == math.inf
    assert zoh.evaluations_per_second is None
    assert all(m.input_error is None and m.input_step is None for m in methods.values())
    assert all(m.applicable == '' and m.realtime_compatible for m in methods.values())


def test_the_recommendation_is_the_cheapest_qualifying_method(lag_advice):
    """
    AB-4 at 0.2 s: 5 evaluations a second.

    By the leading root errors ``|e| ~ C h^p`` on ``x' = -x``: AB-4 (C = 251/720,
    p = 4) is within 1e-3 at 0.2 s (5.6e-4) but not at 0.5 s; every other method
    would need a longer step than its error allows to cost 5 or less (AB-3, 3/8 h^3,
    is at 3e-3 at 0.2 s; AB-2 and RTAM-2 need 0.5 s, where 5/12 h^2 and h^2/24 are
    above 1e-3; RK-4 is at 0.5 s with 4 evaluations: 8).  zoh: 100 at 0.01 s.
    """
    costs = {m.integrator: m.cost(STEP) for m in lag_advice.methods}
    assert costs['zoh'] == pytest.approx(100.0)
    assert costs['rk4'] == pytest.approx(8.0)
    assert lag_advice.best.integrator == 'ab4'
    assert lag_advice.best.recommended_step == pytest.approx(0.2)
    assert lag_advice.best.cost(STEP) == pytest.approx(5.0)
    # Its worst mode at the run step: AB-4's root error at h = 0.2 s, about 5.6e-4.
    assert lag_advice.best_mode.eigenvalue == LAM
    assert 3e-4 < lag_advice.best_mode.magnitude < TARGET
    assert lag_advice.best_input is None
    assert lag_advice.step_size == STEP and lag_advice.target == TARGET
    assert lag_advice.policy == 'hold' and lag_advice.bandwidth is None
    assert lag_advice.eigenvalues == (LAM,) and lag_advice.zero == ()
    assert lag_advice.derivative_time > 0.0 and lag_advice.update_time > 0.0


def test_the_step_range_caps_and_drops_recommendations():
    advice = advise(Lag(), [LAM], STEP, TARGET, 'hold', step_range=(0.01, 0.1))
    methods = _by_name(advice)
    assert methods['rk4'].recommended_step == pytest.approx(0.1)   # 0.5 s capped at 0.1
    assert methods['euler'].recommended_step is None                # 0.001 s < 0.01 s
    assert methods['zoh'].recommended_step == math.inf              # unlimited stays


def test_a_nonlinear_plant_leaves_zoh_out_with_its_reason():
    class Quadratic(Lag):
        """``x' = -x^2 + u`` about ``x = 1``: eigenvalue -2."""

        name = 'quadratic'
        linear = False

        def f(self, t, x, u):
            return -np.asarray(x, dtype=float) ** 2 + np.asarray(u, dtype=float)

        def matrices(self):
            raise TypeError('nonlinear')

    advice = advise(Quadratic(), [-2.0], STEP, TARGET, 'hold')
    zoh = _by_name(advice)['zoh']
    assert 'nonlinear' in zoh.applicable and zoh.recommended_step is None
    assert zoh.max_stable_step is None and zoh.error_at_step is None
    assert advice.update_time is None and advice.best.integrator != 'zoh'


def _zoh_hold_gain(theta):
    """Return ``zoh``'s input gain for a held input: ``j theta / (e^(j theta) - 1)``."""
    return 1j * theta / (cmath.exp(1j * theta) - 1.0)


def test_the_worst_mode_and_the_input_error_at_the_bandwidth():
    advice = advise(Lag(), [-1.0, -10.0], STEP, TARGET, 'hold', bandwidth=1.0)
    methods = _by_name(advice)
    euler, zoh = methods['euler'], methods['zoh']
    # The faster mode is the worse one: z = -0.1, e = ln(0.9) / -0.1 - 1.
    assert euler.worst_eigenvalue == -10.0
    assert euler.error_at_step == pytest.approx(abs(_euler_error(0.1)), rel=1e-9)
    assert len(euler.modes) == 2
    # e depends on lambda h only: the -10 mode allows a tenth of the -1 mode's step.
    h_euler = brentq(lambda h: _euler_error(h) - TARGET, 1e-4, 0.1)
    assert euler.target_step == pytest.approx(h_euler / 10.0, rel=1e-6)
    # zoh with a held input at theta = 2 pi 1 Hz 0.01 s; its input-limited step is
    # where |G - 1| = 1e-3 (theta near 2e-3: 0.32 ms, 1-2-5: 0.2 ms).
    theta = 2.0 * math.pi * STEP
    assert zoh.input_error == pytest.approx(_zoh_hold_gain(theta), rel=1e-9)
    theta_limit = brentq(lambda th: abs(_zoh_hold_gain(th) - 1.0) - TARGET, 1e-4, 0.1)
    assert zoh.input_step == pytest.approx(theta_limit / (2.0 * math.pi), rel=1e-6)
    assert zoh.recommended_step == pytest.approx(2e-4)
    assert advice.bandwidth == 1.0
    assert abs(advice.best_input - 1.0) <= TARGET


def test_a_plant_with_only_a_pure_integrator_limits_nothing():
    advice = advise(Lag(), [0.0], STEP, TARGET, 'hold')
    euler = _by_name(advice)['euler']
    assert advice.eigenvalues == () and advice.zero == (0.0,)
    assert euler.modes == () and euler.error_at_step is None
    assert euler.worst_eigenvalue is None and euler.target_step is None
    assert euler.max_stable_step == math.inf and euler.recommended_step == math.inf
    # Unlimited everywhere: each runs at the judged step; Euler and AB-k cost 100.
    assert advice.best.cost(STEP) == pytest.approx(100.0)
    assert advice.best_mode is None


def test_no_recommendation_when_no_method_runs_in_real_time():
    # 'exact' (offline only) serves no plant node: nothing qualifies.
    advice = advise(Lag(), [LAM], STEP, TARGET, 'exact')
    assert not any(m.realtime_compatible for m in advice.methods)
    assert all(m.recommended_step is None for m in advice.methods)
    assert advice.best is None and advice.best_mode is None and advice.best_input is None
