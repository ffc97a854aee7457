"""Tests of the characteristic-root error against runs of the methods themselves."""

import cmath
import math

from dynsim_ros.models import make_model
from dynsim_ros.models.base import Model
from dynsim_ros.numerics.integrators import HOST_INTEGRATORS, make_integrator
from dynsim_ros.numerics.integrators.root_error import (
    input_error, input_limited_step, mode_errors, plant_root_error, principal_root,
    root_error, split_zero, target_step)
from dynsim_ros.numerics.integrators.stability import max_stable_step
from dynsim_ros.numerics.policies import make_policy
from dynsim_ros.numerics.simulation import Simulation
from dynsim_ros.settings.plant_setup import setup_plant
import numpy as np
import pytest

#: Leading-order root errors for small z = lambda h (Howe).
LEADING = {
    'euler': lambda z: -z / 2, 'rk2_midpoint': lambda z: -z ** 2 / 6,
    'rk2_heun': lambda z: -z ** 2 / 6, 'rk4': lambda z: -z ** 4 / 120,
    'ab2': lambda z: -5 / 12 * z ** 2, 'rtam2': lambda z: -z ** 2 / 24,
}
#: Test eigenvalues [1/s]: real and complex.
EIGENVALUES = (-2.0, complex(-1.0, 4.0))
FRAMES = 60


class Mode(Model):
    """``x' = lambda x`` as a real system: one state, or (Re, Im) for complex ``lambda``."""

    name = 'mode'
    linear = True
    input_names = ('u',)

    def __init__(self, lam):
        super().__init__()
        self.lam = complex(lam)
        if self.lam.imag == 0.0:
            self.a = np.array([[self.lam.real]])
        else:
            s, w = self.lam.real, self.lam.imag
            self.a = np.array([[s, -w], [w, s]])
        self.state_names = tuple(f'x{i}' for i in range(len(self.a)))
        self.output_names = self.state_names

    def f(self, t, x, u):
        """Return ``A x``."""
        return self.a @ x

    def g(self, t, x, u):
        """Return the state."""
        return np.array(x)

    def initial_state(self):
        """Return ``1`` (as a complex number, ``1 + 0j``)."""
        return np.eye(len(self.a))[0]

    def matrices(self):
        """Return ``A, B, C, D``."""
        n = len(self.a)
        return self.a, np.zeros((n, 1)), np.eye(n), np.zeros((n, 1))


def measured_root(name, lam, h, frames=FRAMES):
    """Run ``name`` on ``x' = lambda x`` and return the last frame's factor ``x(n+1)/x(n)``."""
    sim = Simulation(Mode(lam), make_integrator(name), make_policy('hold'), h)
    values = []
    for _ in range(frames):
        sim.advance(lambda c: np.zeros(1))
        values.append(complex(*sim.x) if len(sim.x) == 2 else complex(sim.x[0]))
    return values[-1] / values[-2]


def measured_error(name, lam, h):
    """Return ``e`` from a run: ``ln(zeta) / (lambda h) - 1``."""
    return cmath.log(measured_root(name, lam, h)) / (lam * h) - 1.0


def test_split_zero_reports_zero_eigenvalues():
    nonzero, zero = split_zero([0.0, -1.0, 1e-12, complex(0.0, 2.0)])
    assert nonzero == (-1.0, 2j)
    assert zero == (0.0, 1e-12)


@pytest.mark.parametrize('lam', EIGENVALUES)
@pytest.mark.parametrize('name', HOST_INTEGRATORS)
def test_principal_root_matches_a_run(name, lam):
    h = min(0.1, 0.5 * max_stable_step(make_integrator(name), [lam, np.conj(lam)]))
    zeta = measured_root(name, lam, h)
    log = principal_root(make_integrator(name), [lam * h])[1][0]
    predicted = cmath.exp(log)
    # Decay and rotation per step agree to 1e-9 relative.
    assert abs(zeta) == pytest.approx(abs(predicted), rel=1e-9, abs=0)
    if complex(lam).imag:
        assert cmath.phase(zeta) == pytest.approx(cmath.phase(predicted), rel=1e-9, abs=0)
    if name != 'zoh':
        # The check can tell the method from the exact exp(lambda h).
        assert abs(zeta - cmath.exp(lam * h)) > 1e-9 * abs(zeta)
    e = root_error(make_integrator(name), [lam * h])[0]
    assert e == pytest.approx(measured_error(name, lam, h), rel=1e-5, abs=1e-13)


@pytest.mark.parametrize('name', sorted(LEADING))
@pytest.mark.parametrize('z', [-0.01, 0.01j, 0.01 * cmath.exp(2.3j), 0.01, -1e-5,
                               1e-5 * cmath.exp(1.9j)])
def test_leading_order_forms(name, z):
    e = root_error(make_integrator(name), [z])[0]
    assert abs(e / LEADING[name](z) - 1.0) < 3 * abs(z)


def test_zoh_has_no_root_error():
    zoh = make_integrator('zoh')
    e = root_error(zoh, np.array([-0.5, -3.0 + 40.0j, 2.0]))
    assert np.max(np.abs(e)) < 1e-13
    assert target_step(zoh, [-1.0, -1 + 5j, -1 - 5j], 1e-6) == math.inf


def test_rotation_beyond_half_a_turn_is_counted_whole():
    # zoh on lambda = 8j with h = 1: 8 rad per frame, more than pi.
    log = principal_root(make_integrator('zoh'), [8j])[1][0]
    assert log == pytest.approx(8j, abs=1e-12)


def test_oscillatory_mode_frequency_and_damping_errors():
    lam = complex(-1.0, 4.0)
    h = 0.05
    zeta = measured_root('rk2_midpoint', lam, h)
    simulated = cmath.log(zeta) / h
    (mode,) = mode_errors(make_integrator('rk2_midpoint'), [lam, lam.conjugate()], h)
    assert mode.eigenvalue == lam
    assert mode.frequency_error == pytest.approx(abs(simulated) / abs(lam) - 1.0, rel=1e-6)
    assert mode.damping_error == pytest.approx(
        -simulated.real / abs(simulated) + lam.real / abs(lam), rel=1e-6)
    (real,) = mode_errors(make_integrator('rk2_midpoint'), [-2.0], h)
    assert real.frequency_error is None and real.damping_error is None


#: The book's plants with their default parameters.
BOOK_PLANTS = ('tank', 'two_tank', 'table', 'aircraft_pitch')


@pytest.mark.parametrize('plant', BOOK_PLANTS)
@pytest.mark.parametrize('name', ['euler', 'rk2_midpoint', 'rk3_rt', 'rk4', 'ab2', 'ab3',
                                  'rtam2'])
def test_target_step_gives_the_target_error(plant, name):
    target = 1e-3
    model = make_model(plant)
    eigenvalues = np.linalg.eigvals(np.asarray(model.linearize()[0], dtype=float))
    modes = [e for e in eigenvalues if abs(e) > 1e-9 * np.max(np.abs(eigenvalues))]
    h = target_step(make_integrator(name), eigenvalues, target)
    assert 0.0 < h < math.inf
    worst = max(abs(measured_error(name, e, h)) for e in modes)
    assert worst == pytest.approx(target, rel=0.01)
    beyond = max(abs(measured_error(name, e, 1.02 * h)) for e in modes)
    assert beyond > target


def test_plant_root_error_skips_the_pitch_integrator():
    model = make_model('aircraft_pitch')
    report = plant_root_error(model, make_integrator('rk4'), 0.01)
    assert len(report.zero) == 1 and abs(report.zero[0]) < 1e-9
    assert report.root_error == max(m.magnitude for m in report.modes)
    assert report.root_error > 0.0


@pytest.mark.parametrize('plant,integrator,step', [
    ('table', 'rk4', 0.01), ('aircraft_pitch', 'rk3_rt', 0.02), ('two_tank', 'ab3', 20.0)])
def test_plant_setup_reports_the_measured_root_error(plant, integrator, step):
    setup = setup_plant(plant, {'integrator': integrator, 'step_size': step})
    eigenvalues = np.linalg.eigvals(np.asarray(setup.model.linearize()[0], dtype=float))
    modes = [e for e in eigenvalues if abs(e) > 1e-9 * np.max(np.abs(eigenvalues))]
    measured = max(abs(measured_error(integrator, e, step)) for e in modes)
    assert setup.root_error == pytest.approx(measured, rel=1e-6)


def test_hold_input_error_of_zoh_is_a_half_frame_lag():
    theta = 0.2
    g = input_error(make_integrator('zoh'), 'hold', theta)
    assert g == pytest.approx(1j * theta / (cmath.exp(1j * theta) - 1.0), rel=1e-12)
    assert cmath.phase(g) == pytest.approx(-theta / 2, rel=1e-12)


def test_delay_adds_a_one_frame_phase_lag():
    theta = 0.05
    for name in ('rk4', 'rk3_rt', 'euler', 'ab3'):
        policy = 'subframe' if make_integrator(name).realtime_compatible else 'exact'
        lag = cmath.phase(input_error(make_integrator(name), 'delay', theta)
                          / input_error(make_integrator(name), policy, theta))
        assert lag == pytest.approx(-theta, rel=1e-3)


def test_exact_stage_inputs_have_small_input_error():
    theta = 0.1
    g = input_error(make_integrator('rk4'), 'exact', theta)
    assert abs(g - 1.0) < theta ** 4 / 1000
    assert input_error(make_integrator('rk4'), 'subframe', theta) is None


def test_input_limited_step():
    # zoh with held inputs: |G - 1| ~ theta / 2, so theta = 2e-3 at 1e-3.
    h = input_limited_step(make_integrator('zoh'), 'hold', 2.0, 1e-3)
    theta = 2 * math.pi * 2.0 * h
    assert abs(input_error(make_integrator('zoh'), 'hold', theta) - 1.0) == pytest.approx(
        1e-3, rel=1e-6)
    assert theta == pytest.approx(2e-3, rel=1e-3)
    assert input_limited_step(make_integrator('rk4'), 'subframe', 2.0, 1e-3) is None
