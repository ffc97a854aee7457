"""Tests of the fixed-step integrators: orders, stage times, starters, restarts, zoh."""

import math

from dynsim_ros.models.base import Model
from dynsim_ros.numerics.integrators import IntegratorError, INTEGRATORS, make_integrator
from dynsim_ros.numerics.policies import make_policy
from dynsim_ros.numerics.simulation import Simulation
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal import cont2discrete

NAMES = ('euler', 'rk2_midpoint', 'rk2_heun', 'rk3_rt', 'rk3', 'rk4',
         'ab2', 'ab3', 'ab4', 'rtam2', 'zoh')
FINITE_ORDER = tuple(n for n in NAMES if n != 'zoh')
STARTER_TIMES = (0.0, 1 / 3, 2 / 3)


class ForcedLag(Model):
    """``x' = -2 x + u``, ``x(0) = 1``: linear, driven by the input."""

    name = 'forced_lag'
    linear = True
    state_names = ('x',)
    input_names = ('u',)
    output_names = ('x',)

    def f(self, t, x, u):
        """Return the derivative."""
        return np.array([-2.0 * x[0] + u[0]])

    def g(self, t, x, u):
        """Return the state."""
        return np.array([x[0]])

    def initial_state(self):
        """Return ``[1]``."""
        return np.array([1.0])

    def matrices(self):
        """Return ``A, B, C, D``."""
        return np.array([[-2.0]]), np.array([[1.0]]), np.array([[1.0]]), np.zeros((1, 1))


class Quadratic(Model):
    """``x' = -x^2``, ``x(0) = 1``: nonlinear and autonomous, ``x = 1 / (1 + t)``."""

    name = 'quadratic'
    state_names = ('x',)
    input_names = ('u',)
    output_names = ('x',)

    def f(self, t, x, u):
        """Return the derivative (the input is ignored)."""
        return -x * x

    def g(self, t, x, u):
        """Return the state."""
        return np.array(x)

    def initial_state(self):
        """Return ``[1]``."""
        return np.array([1.0])


class MassSpringDamper(Model):
    """``m x'' + c x' + k x = f``; linear, two states; parameters fixed per instance."""

    name = 'msd'
    linear = True
    state_names = ('x', 'v')
    input_names = ('force',)
    output_names = ('x',)

    def __init__(self, m=1.5, c=0.8, k=40.0):
        super().__init__()
        self.a = np.array([[0.0, 1.0], [-k / m, -c / m]])
        self.b = np.array([[0.0], [1.0 / m]])

    def f(self, t, x, u):
        """Return the derivative."""
        return self.a @ x + self.b @ u

    def g(self, t, x, u):
        """Return the position."""
        return np.array([x[0]])

    def initial_state(self):
        """Return a displaced state at rest."""
        return np.array([0.1, 0.0])

    def matrices(self):
        """Return ``A, B, C, D``."""
        return self.a, self.b, np.array([[1.0, 0.0]]), np.zeros((1, 1))


def forced_input(t):
    """Return the input of the forced problem, ``sin(3 t)``."""
    return np.array([math.sin(3.0 * t)])


def forced_exact(t):
    """Return the exact solution of ``x' = -2 x + sin(3 t)``, ``x(0) = 1``."""
    return 16 / 13 * math.exp(-2.0 * t) + (2 * math.sin(3 * t) - 3 * math.cos(3 * t)) / 13


def quadratic_exact(t):
    """Return the exact solution of ``x' = -x^2``, ``x(0) = 1``."""
    return 1.0 / (1.0 + t)


def integrate(integrator, model, x0, h, steps, u=lambda t: np.zeros(1), t0=0.0):
    """
    Step ``integrator`` ``steps`` times with the exact input; return all states.

    Each step may only ask for inputs at the stage times it announced just
    before it (the contract the ``subframe`` policy relies on).
    """
    integrator.check(model)
    x = np.array(x0, dtype=float)
    states = [x]
    for n in range(steps):
        t = t0 + n * h
        announced = tuple(integrator.stage_times)

        def u_at(c, t=t, announced=announced):
            """Return the exact input at ``t + c h``; refuse an unannounced stage."""
            assert any(abs(c - a) < 1e-15 for a in announced), (c, announced)
            return u(t + c * h)

        x = integrator.step(model, t, x, h, u_at)
        states.append(x)
    return np.array(states)


def fitted_order(name, model, exact, u):
    """Return the slope of log(error at t = 2) against log(h)."""
    steps = np.array([40, 80, 160, 320])
    errors = []
    for n in steps:
        h = 2.0 / n
        x = integrate(make_integrator(name), model, model.initial_state(), h, n, u)
        errors.append(abs(x[-1][0] - exact(2.0)))
    return np.polyfit(np.log(2.0 / steps), np.log(errors), 1)[0]


@pytest.mark.parametrize('name', FINITE_ORDER)
def test_order_with_time_varying_input(name):
    """The measured order with an exact input sin(3t) matches the declared order."""
    slope = fitted_order(name, ForcedLag(), forced_exact, forced_input)
    assert abs(slope - make_integrator(name).order) < 0.3, slope


@pytest.mark.parametrize('name', FINITE_ORDER)
def test_order_on_autonomous_nonlinear_problem(name):
    """The measured order on ``x' = -x^2`` matches the declared order."""
    slope = fitted_order(name, Quadratic(), quadratic_exact, lambda t: np.zeros(1))
    assert abs(slope - make_integrator(name).order) < 0.3, slope


def test_zoh_order_is_exact():
    """Zoh declares itself exact (infinite order) for held inputs."""
    assert make_integrator('zoh').order == math.inf


def test_names_and_registry_error():
    """The registry holds exactly the product's names; a wrong name lists them."""
    assert tuple(INTEGRATORS) == NAMES + ('fmu_cosimulation',)
    with pytest.raises(ValueError) as err:
        make_integrator('rk5')
    assert "'rk5'" in str(err.value)
    for name in NAMES:
        assert name in str(err.value)


def test_realtime_compatible_flags():
    """Only rk2_heun, rk3 and rk4 need the input at the end of the frame."""
    compatible = {n for n in NAMES if make_integrator(n).realtime_compatible}
    assert compatible == {'euler', 'rk2_midpoint', 'rk3_rt', 'ab2', 'ab3', 'ab4', 'rtam2', 'zoh'}
    for name in ('rk2_heun', 'rk3', 'rk4'):
        assert 1.0 in make_integrator(name).stage_times


@pytest.mark.parametrize('name,k', [('ab2', 2), ('ab3', 3), ('ab4', 4)])
def test_ab_stage_times_while_starting(name, k):
    """AB-k announces the rk3_rt starter's stage times for k - 1 frames, then (0,)."""
    ab = make_integrator(name)
    model = ForcedLag()
    for _ in range(2):  # once fresh, once after reset
        x = model.initial_state()
        seen = []
        for n in range(k + 2):
            seen.append(tuple(ab.stage_times))
            x = ab.step(model, n * 0.1, x, 0.1, lambda c: forced_input(c))
        assert seen == [STARTER_TIMES] * (k - 1) + [(0.0,)] * 3
        assert ab.realtime_compatible
        ab.reset()


@pytest.mark.parametrize('name', ['ab2', 'ab3', 'ab4'])
def test_ab_starter_is_rk3_rt(name):
    """The first frame of AB-k is exactly a real-time RK-3 step."""
    model = ForcedLag()
    a = integrate(make_integrator(name), model, [1.0], 0.1, 1, forced_input)
    b = integrate(make_integrator('rk3_rt'), model, [1.0], 0.1, 1, forced_input)
    assert np.array_equal(a, b)


def test_rtam2_starter_is_midpoint_then_predictor():
    """Rtam2's first frame is the RK-2 midpoint step; later frames use 5/4, -1/4."""
    model, h = ForcedLag(), 0.1
    x = integrate(make_integrator('rtam2'), model, [1.0], h, 2, forced_input)
    midpoint = integrate(make_integrator('rk2_midpoint'), model, [1.0], h, 1, forced_input)
    assert np.array_equal(x[1], midpoint[1])
    # Second frame by hand from the formulas in the issue.
    f0 = -2.0 * 1.0 + math.sin(0.0)
    f1 = -2.0 * x[1][0] + math.sin(3 * h)
    half = x[1][0] + h / 2 * (5 / 4 * f1 - 1 / 4 * f0)
    expected = x[1][0] + h * (-2.0 * half + math.sin(3 * 1.5 * h))
    assert x[2][0] == pytest.approx(expected, rel=1e-14)


@pytest.mark.parametrize('name', ['ab2', 'ab3', 'ab4', 'rtam2'])
def test_multistep_restart_after_reset(name):
    """After reset the trajectory is the same as a fresh instance's."""
    model = MassSpringDamper()
    method = make_integrator(name)
    first = integrate(method, model, model.initial_state(), 0.01, 12, forced_input)
    method.reset()
    again = integrate(method, model, model.initial_state(), 0.01, 12, forced_input)
    fresh = integrate(make_integrator(name), model, model.initial_state(), 0.01, 12,
                      forced_input)
    assert np.array_equal(first, again)
    assert np.array_equal(again, fresh)


@pytest.mark.parametrize('name', ['ab2', 'ab3', 'ab4', 'rtam2'])
def test_multistep_restart_after_step_size_change(name):
    """A new step size restarts the method: same as a fresh instance from that state."""
    model = MassSpringDamper()
    method = make_integrator(name)
    before = integrate(method, model, model.initial_state(), 0.01, 7, forced_input)
    t1 = 7 * 0.01
    after = [before[-1]]
    x = before[-1]
    for n in range(9):
        t = t1 + n * 0.004
        x = method.step(model, t, x, 0.004, lambda c, t=t: forced_input(t + c * 0.004))
        after.append(x)
    fresh = integrate(make_integrator(name), model, before[-1], 0.004, 9, forced_input, t0=t1)
    assert np.array_equal(np.array(after), fresh)


@pytest.mark.parametrize('name', [n for n in NAMES if make_integrator(n).realtime_compatible])
def test_subframe_policy_serves_every_compatible_method(name):
    """Through Simulation, subframe samples give the same run as the exact input."""
    model = ForcedLag()
    h = 0.05
    exact = Simulation(model, make_integrator(name), make_policy('exact', forced_input), h)
    sub = Simulation(model, make_integrator(name), make_policy('subframe'), h)
    for _ in range(20):
        exact.advance(lambda c: None)
        t = sub.t
        sub.advance(lambda c, t=t: forced_input(t + c * h))
        assert np.array_equal(exact.x, sub.x)


def held_input(n):
    """Return the held input of frame ``n`` (varies from frame to frame)."""
    return np.array([3.0 * math.sin(0.7 * n) + 1.0])


@pytest.mark.parametrize('h', [0.01, 0.1, 0.37])
def test_zoh_matches_cont2discrete(h):
    """Zoh equals scipy's zoh discretisation under a frame-wise held input."""
    model = MassSpringDamper()
    a, b, c, d = model.matrices()
    phi, gamma, *_ = cont2discrete((a, b, c, d), h, method='zoh')
    zoh = make_integrator('zoh')
    x = expected = model.initial_state()
    for n in range(60):
        x = zoh.step(model, n * h, x, h, lambda c, n=n: held_input(n))
        expected = phi @ expected + gamma @ held_input(n)
        assert np.allclose(x, expected, rtol=0.0, atol=1e-10)


def test_zoh_matches_solve_ivp_with_piecewise_constant_input():
    """Zoh equals a tight solve_ivp integration frame by frame with the input held."""
    model = MassSpringDamper()
    h = 0.25
    zoh = make_integrator('zoh')
    x = reference = model.initial_state()
    for n in range(12):
        u = held_input(n)
        sol = solve_ivp(lambda t, y, u=u: model.f(t, y, u), (n * h, (n + 1) * h), reference,
                        method='DOP853', rtol=1e-12, atol=1e-14)
        reference = sol.y[:, -1]
        x = zoh.step(model, n * h, x, h, lambda c, u=u: u)
        assert np.allclose(x, reference, rtol=0.0, atol=1e-10)


def test_zoh_recomputes_when_model_or_step_changes():
    """Phi and Gamma follow a new model object and a new step size."""
    zoh = make_integrator('zoh')
    soft, stiff = MassSpringDamper(k=10.0), MassSpringDamper(k=90.0, c=3.0)
    x0 = np.array([0.2, -0.1])
    u = np.array([2.0])
    for model, h in [(soft, 0.1), (stiff, 0.1), (stiff, 0.03), (soft, 0.03), (soft, 0.1)]:
        a, b, c, d = model.matrices()
        phi, gamma, *_ = cont2discrete((a, b, c, d), h, method='zoh')
        got = zoh.step(model, 0.0, x0, h, lambda c: u)
        assert np.allclose(got, phi @ x0 + gamma @ u, rtol=0.0, atol=1e-12)


def test_zoh_refuses_nonlinear_model():
    """Zoh on a nonlinear model fails with a message naming it and suggesting others."""
    with pytest.raises(IntegratorError) as err:
        make_integrator('zoh').check(Quadratic())
    message = str(err.value)
    assert "'quadratic'" in message and 'nonlinear' in message and 'rk4' in message
    with pytest.raises(IntegratorError):
        Simulation(Quadratic(), make_integrator('zoh'), make_policy('hold'), 0.1)
    assert isinstance(err.value, ValueError)
