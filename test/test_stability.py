"""Tests of the step-size stability check against known limits and actual runs."""

import math

from dynsim_ros.models.base import Model
from dynsim_ros.numerics.integrators import make_integrator
from dynsim_ros.numerics.integrators.stability import (
    check_step, max_stable_step, StabilityError, StabilityReport)
import numpy as np
import pytest

TAU = 0.8

#: Largest stable step for x' = -x/tau, in units of tau (textbook values;
#: rtam2 from its characteristic polynomial, see dynsim_ros/integrators/rtam.py).
REAL_AXIS_LIMITS = {
    'euler': 2.0, 'rk2_midpoint': 2.0, 'rk2_heun': 2.0, 'rk3_rt': 2.5127, 'rk3': 2.5127,
    'rk4': 2.7853, 'ab2': 1.0, 'ab3': 6 / 11, 'ab4': 3 / 10, 'rtam2': 2.0, 'zoh': math.inf,
}


class LinearPlant(Model):
    """``x' = A x + B u`` for a given ``A`` (one input)."""

    name = 'plant'
    linear = True
    input_names = ('u',)

    def __init__(self, a, name='plant'):
        super().__init__()
        self.a = np.array(a, dtype=float)
        self.name = name
        self.state_names = tuple(f'x{i}' for i in range(len(self.a)))
        self.output_names = self.state_names

    def f(self, t, x, u):
        """Return the derivative."""
        return self.a @ x + u[0]

    def g(self, t, x, u):
        """Return the state."""
        return np.array(x)

    def initial_state(self):
        """Return ones."""
        return np.ones(len(self.a))

    def matrices(self):
        """Return ``A, B, C, D``."""
        n = len(self.a)
        return self.a, np.ones((n, 1)), np.eye(n), np.zeros((n, 1))


class Cubic(Model):
    """``x' = -x^3 / 2`` from ``x(0) = 2``: nonlinear; linearised there ``lambda = -6``."""

    name = 'cubic'
    state_names = ('x',)
    input_names = ('u',)
    output_names = ('x',)

    def f(self, t, x, u):
        """Return the derivative."""
        return -0.5 * x ** 3

    def g(self, t, x, u):
        """Return the state."""
        return np.array(x)

    def initial_state(self):
        """Return ``[2]``."""
        return np.array([2.0])


def oscillator(sigma=1.61, omega=5.8):
    """Return a 2-state plant with eigenvalues ``-sigma +/- i omega``."""
    return LinearPlant([[0.0, 1.0], [-(sigma ** 2 + omega ** 2), -2.0 * sigma]], 'oscillator')


def growth(name, model, h, steps=3000):
    """Run the free response with the method itself; return final / initial norm."""
    method = make_integrator(name)
    x0 = model.initial_state()
    x = x0
    for n in range(steps):
        x = method.step(model, n * h, x, h, lambda c: np.zeros(1))
    return np.linalg.norm(x) / np.linalg.norm(x0)


@pytest.mark.parametrize('name', sorted(REAL_AXIS_LIMITS))
def test_first_order_plant_matches_real_axis_limit(name):
    """For x' = -x/tau the largest stable step is the method's known limit times tau."""
    plant = LinearPlant([[-1.0 / TAU]], 'lag')
    expected = REAL_AXIS_LIMITS[name] * TAU
    report = check_step(plant, name, 0.01)
    assert report.stable
    got = max_stable_step(make_integrator(name), [-1.0 / TAU])
    if math.isinf(expected):
        assert math.isinf(got) and math.isinf(report.max_step)
    else:
        assert got == pytest.approx(expected, rel=1e-3)
        assert report.max_step == pytest.approx(expected, rel=1e-3)
        assert report.margin == pytest.approx(expected / 0.01, rel=1e-3)


@pytest.mark.parametrize('name', sorted(n for n in REAL_AXIS_LIMITS if n != 'zoh'))
@pytest.mark.parametrize('plant', ['lag', 'oscillator'])
def test_limit_separates_decaying_from_growing_runs(name, plant):
    """Just below the limit the method's own run decays; just above it grows."""
    model = LinearPlant([[-1.0 / TAU]]) if plant == 'lag' else oscillator()
    h = check_step(model, name, 1e-3).max_step
    assert growth(name, model, 0.98 * h) < 1.0
    assert growth(name, model, 1.02 * h) > 1e3


def test_complex_poles_euler_analytic():
    """Euler on lambda = -s +/- i w: |1 + h lambda| = 1 at h = 2 s / (s^2 + w^2)."""
    sigma, omega = 1.61, 5.8
    report = check_step(oscillator(sigma, omega), 'euler', 0.01)
    assert report.max_step == pytest.approx(2 * sigma / (sigma ** 2 + omega ** 2), rel=1e-6)
    assert report.limiting_eigenvalue.real == pytest.approx(-sigma)
    assert abs(report.limiting_eigenvalue.imag) == pytest.approx(omega)


def test_complex_poles_are_stricter_than_real_axis():
    """Lightly damped poles allow a much smaller step than their real part suggests."""
    for name in ('rk4', 'ab3', 'rtam2'):
        complex_limit = max_stable_step(make_integrator(name), [-1.61 + 5.8j, -1.61 - 5.8j])
        real_limit = max_stable_step(make_integrator(name), [-1.61])
        assert complex_limit < 0.5 * real_limit


def test_unstable_step_raises_with_largest_step():
    """An unstable step raises StabilityError naming the method, plant and largest step."""
    plant = LinearPlant([[-12.3]], 'tank')
    with pytest.raises(StabilityError) as err:
        check_step(plant, make_integrator('euler'), 0.5)
    message = str(err.value)
    assert isinstance(err.value, ValueError)
    assert "'euler'" in message and "'tank'" in message and '0.5 s' in message
    assert f'{2 / 12.3:.4g} s' in message
    assert '-12.3' in message


def test_allow_unstable_returns_report():
    """With allow_unstable the report says unstable and carries the message."""
    plant = LinearPlant([[-12.3]], 'tank')
    report = check_step(plant, 'ab2', 0.5, allow_unstable=True)
    assert isinstance(report, StabilityReport)
    assert not report.stable
    assert report.max_step == pytest.approx(1 / 12.3, rel=1e-3)
    assert report.margin == pytest.approx(1 / 12.3 / 0.5, rel=1e-3)
    assert report.eigenvalues == (-12.3,)
    assert 'largest stable step' in report.message
    assert check_step(plant, 'ab2', 0.05).message == ''


def test_eigenvalues_with_nonnegative_real_part_are_skipped():
    """A pure integrator (eigenvalue 0) and an unstable mode do not limit the step."""
    # theta' = q, q' = -q / tau: eigenvalues 0 and -1/tau.
    pitch = LinearPlant([[0.0, 1.0], [0.0, -1.0 / TAU]], 'pitch')
    report = check_step(pitch, 'euler', 0.1)
    assert report.max_step == pytest.approx(2 * TAU, rel=1e-6)
    assert len(report.skipped) == 1 and abs(report.skipped[0]) < 1e-12
    unstable = LinearPlant([[0.5]], 'unstable')
    report = check_step(unstable, 'rk4', 10.0)
    assert report.stable and math.isinf(report.max_step) and report.skipped == (0.5,)
    assert report.limiting_eigenvalue is None


def test_zoh_is_unlimited():
    """Zoh is stable at any step for a stable plant."""
    report = check_step(oscillator(), 'zoh', 100.0)
    assert report.stable and math.isinf(report.max_step) and math.isinf(report.margin)


def test_nonlinear_plant_uses_linearisation():
    """A nonlinear plant is judged by its Jacobian at the initial state."""
    # f = -0.5 x^3 at x = 2: lambda = -1.5 * 4 = -6.
    assert check_step(Cubic(), 'euler', 0.1).max_step == pytest.approx(2 / 6, rel=1e-6)
    assert check_step(Cubic(), 'euler', 0.1, x=[1.0]).max_step == pytest.approx(
        2 / 1.5, rel=1e-6)


@pytest.mark.parametrize('bad', [0.0, -0.1, math.nan, math.inf, 'fast'])
def test_bad_step_size(bad):
    """A step size that is not a positive finite number is refused clearly."""
    with pytest.raises(StabilityError, match='positive finite'):
        check_step(oscillator(), 'rk4', bad)


def test_unknown_integrator_name():
    """A wrong integrator name lists the valid ones."""
    with pytest.raises(ValueError, match='valid integrators'):
        check_step(oscillator(), 'rk7', 0.01)
