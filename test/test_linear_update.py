"""The precomputed linear update of the Runge-Kutta methods against their stages."""

from dynsim_ros.models import make_model
from dynsim_ros.numerics.integrators import make_integrator
from dynsim_ros.numerics.integrators.runge_kutta import input_sums
import numpy as np
import pytest

RK = ('euler', 'rk2_midpoint', 'rk2_heun', 'rk3_rt', 'rk3', 'rk4')
LINEAR = (('table', {'initial_position': 0.01, 'initial_velocity': -0.2}),
          ('aircraft_pitch', {'elevator_limit': 0.0, 'initial_alpha': 0.01}),
          ('lti', {}))


def _stages(method, model, t, x, h, u_at):
    """Take one step by evaluating each stage with the model's own ``f``."""
    a, b, c = method.A, method.B, method.C
    k = []
    for i in range(len(b)):
        xi = x + h * sum((a[i, j] * k[j] for j in range(i)), np.zeros_like(x))
        k.append(np.asarray(model.f(t + c[i] * h, xi, u_at(c[i])), dtype=float))
    return x + h * sum(b[i] * k[i] for i in range(len(b)))


@pytest.mark.parametrize('plant, values', LINEAR)
@pytest.mark.parametrize('name', RK)
def test_linear_update_equals_the_stages(name, plant, values):
    """Twenty steps with a different input at each stage time agree to rounding."""
    model = make_model(plant, values)
    method = make_integrator(name)
    m = len(model.input_names)
    x = np.asarray(model.initial_state(), dtype=float)
    expected = x.copy()
    h = 0.01
    for n in range(20):
        def u_at(c, n=n):
            return np.array([0.1 * np.sin(n + c + j) for j in range(m)])
        x = method.step(model, n * h, x, h, u_at)
        expected = _stages(method, model, n * h, expected, h, u_at)
    scale = max(1.0, float(np.max(np.abs(expected))))
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-13 * scale)


def test_input_sums_groups_equal_columns():
    """Equal columns of B are one group; the order of first appearance is kept."""
    b = np.array([[1.0, 2.0, 1.0, 0.0], [3.0, 4.0, 3.0, 0.0]])
    sums, first = input_sums(b)
    assert first == [0, 1, 3]
    np.testing.assert_array_equal(sums, [[1, 0, 0], [0, 1, 0], [1, 0, 0], [0, 0, 1]])


def test_two_inputs_on_one_column_give_the_numbers_of_their_sum():
    """The table's force and disturbance: 30 N + 23.5 N steps as 53.5 N, bit for bit."""
    model = make_model('table')
    method = make_integrator('rk4')
    x_sum = x_one = np.asarray(model.initial_state(), dtype=float)
    for n in range(200):
        x_sum = method.step(model, n * 0.01, x_sum, 0.01, lambda c: np.array([30.0, 23.5]))
        x_one = method.step(model, n * 0.01, x_one, 0.01, lambda c: np.array([53.5, 0.0]))
        assert np.array_equal(x_sum, x_one)


def test_model_change_recomputes_the_update():
    """A model with other parameters (same step) gets its own matrices."""
    method = make_integrator('rk4')
    soft, stiff = make_model('table'), make_model('table', {'stiffness': 2000.0})
    x = np.array([0.01, 0.0])
    a = method.step(soft, 0.0, x, 0.01, lambda c: np.zeros(2))
    b = method.step(stiff, 0.0, x, 0.01, lambda c: np.zeros(2))
    assert not np.allclose(a, b)
    np.testing.assert_allclose(b, _stages(method, stiff, 0.0, x, 0.01, lambda c: np.zeros(2)),
                               rtol=0, atol=1e-15)
