"""
Reproduce the textbook's reference tables through the core API (no ROS).

Expected values are the book's printed numbers (spec sections 1-5) or
analytic solutions written out here; never values from the code under test.
"""

import math

from dynsim_ros.models.base import Model
from dynsim_ros.models.lti import LTI
from dynsim_ros.models.table import Table
from dynsim_ros.models.tank import Tank
from dynsim_ros.numerics.integrators import make_integrator
from dynsim_ros.numerics.policies import make_policy
from dynsim_ros.numerics.simulation import Simulation
from dynsim_ros.params.spec import Param
import numpy as np
import pytest

# Unit conversions of spec section 10, exact by definition.
FT = 0.3048
FT3 = 0.028316846592
MINUTE = 60.0
LBF = 4.4482216152605
LBM = 0.45359237

#: "to 4 decimals": within half a unit of the fourth decimal (plus rounding slack).
DEC4 = 5e-5 + 1e-12


def run(model, method, step, inputs, steps):
    """
    Simulate and return the states after each frame, row ``n`` at ``t = n * step``.

    ``inputs(t)`` is the input vector, applied with the offline ``exact`` policy.
    """
    sim = Simulation(model, make_integrator(method), make_policy('exact', inputs), step)
    states = [sim.x.copy()]
    for _ in range(steps):
        sim.advance(None)
        states.append(sim.x.copy())
    return np.array(states)


# Table 1.3: example 1.2 tank, Euler with T = 0.25 min, F1 = 5 ft^3/min, H(0) = 4 ft.
TABLE_1_3_EULER = {1: 4.0750, 2: 4.1491, 3: 4.2222, 4: 4.2944, 8: 4.5744}
TABLE_1_3_EXACT = {1: 4.0745, 2: 4.1481, 3: 4.2208, 4: 4.2926, 8: 4.5710}


def test_table_1_3_in_book_units():
    """Euler on the example 1.2 tank in ft and minutes gives table 1.3's Euler column."""
    tank = Tank(area=10.0, resistance=2.0, initial_level=4.0)
    levels = run(tank, 'euler', 0.25, lambda t: [5.0], 8)[:, 0]
    for n, expected in TABLE_1_3_EULER.items():
        assert abs(levels[n] - expected) <= DEC4, (n, levels[n], expected)


def test_table_1_3_in_si():
    """The same tank in SI (T = 15 s) gives the same levels once converted back to ft."""
    tank = Tank(area=10.0 * FT ** 2, resistance=2.0 * FT / (FT3 / MINUTE),
                initial_level=4.0 * FT)
    inflow = 5.0 * FT3 / MINUTE
    levels = run(tank, 'euler', 0.25 * MINUTE, lambda t: [inflow], 8)[:, 0] / FT
    for n, expected in TABLE_1_3_EULER.items():
        assert abs(levels[n] - expected) <= DEC4, (n, levels[n], expected)


def test_table_1_3_exact_column_with_rk4():
    """RK-4 at the same step reproduces the table's exact column (eq. 1.60)."""
    tank = Tank(area=10.0 * FT ** 2, resistance=2.0 * FT / (FT3 / MINUTE),
                initial_level=4.0 * FT)
    inflow = 5.0 * FT3 / MINUTE
    levels = run(tank, 'rk4', 15.0, lambda t: [inflow], 8)[:, 0] / FT
    for n, expected in TABLE_1_3_EXACT.items():
        assert abs(levels[n] - expected) <= DEC4, (n, levels[n], expected)


# Example 1.1: dy/dt = -2 y + u, u = 3 t, y(0) = 1 (spec section 3).
TIMES = (0.2, 0.5, 1.0, 1.5, 2.0)
EQ_1_23_EULER = (0.7183, 0.6373, 0.9821, 1.5845, 2.2808)
TABLE_1_1 = (0.7233, 0.6468, 0.9951, 1.5988, 2.2955)
TABLE_1_2 = (0.7240, 0.6743, 1.0718, 1.7063, 2.4184)
EXACT_Y = (0.7231, 0.6438, 0.9868, 1.5871, 2.2821)


def example_1_1():
    """Return example 1.1 as an ``lti`` model."""
    return LTI(a=[-2.0], b=[1.0], c=[1.0], d=[0.0], state_names=['y'], input_names=['u'],
               output_names=['out'], initial_state=[1.0])


def check_at_times(method, step, inputs, expected):
    """Simulate example 1.1 to t = 2 and compare y at ``TIMES`` to 4 decimals."""
    steps = {t: round(t / step) for t in TIMES}
    y = run(example_1_1(), method, step, inputs, max(steps.values()))[:, 0]
    for t, value in zip(TIMES, expected):
        assert abs(y[steps[t]] - value) <= DEC4, (t, y[steps[t]], value)


def test_example_1_1_euler_eq_1_23():
    """Euler with u(n) = 3 n T, T = 0.01, gives the eq. 1.23 values."""
    check_at_times('euler', 0.01, lambda t: [3.0 * t], EQ_1_23_EULER)


@pytest.mark.parametrize('step, table', [(0.01, TABLE_1_1), (0.1, TABLE_1_2)])
def test_example_1_1_tables_1_1_and_1_2(step, table):
    """Tables 1.1 / 1.2 come out with the input shifted one step, u(t) = 3t + 3T."""
    check_at_times('euler', step, lambda t: [3.0 * t + 3.0 * step], table)


def test_example_1_1_exact_row():
    """RK-4 with a small step follows eq. 1.42 (the tables' exact row)."""
    check_at_times('rk4', 0.01, lambda t: [3.0 * t], EXACT_Y)
    y = run(example_1_1(), 'rk4', 0.01, lambda t: [3.0 * t], 200)[:, 0]
    t = 0.01 * np.arange(201)
    assert np.max(np.abs(y - (1.75 * np.exp(-2 * t) + 1.5 * t - 0.75))) < 1e-8


def test_example_1_1_output_equation():
    """The ``lti`` output is ``c x + d u``: here y itself."""
    sim = Simulation(example_1_1(), make_integrator('euler'),
                     make_policy('exact', lambda t: [3.0 * t]), 0.01)
    assert sim.outputs([0.5]) == pytest.approx([1.0], abs=1e-15)


class Logistic(Model):
    """Logistic growth ``dP/dt = c P (Pm - P)`` (section 1.5), no inputs."""

    name = 'logistic'
    parameters = (
        Param('rate', 1.25e-9, 'growth coefficient c', unit='1/year'),
        Param('limit', 25e6, 'limiting population Pm'),
        Param('initial', 3e6, 'population at start'),
    )
    state_names = ('population',)

    def f(self, t, x, u):
        """Return ``c P (Pm - P)``."""
        p = self.params
        return np.array([p['rate'] * x[0] * (p['limit'] - x[0])])

    def g(self, t, x, u):
        """Return no outputs."""
        return np.array([])

    def initial_state(self):
        """Return the initial population."""
        return np.array([self.params['initial']])


def test_table_1_5_logistic_euler():
    """Euler with T = 1 year gives table 1.5's Euler column (millions)."""
    population = run(Logistic(), 'euler', 1.0, lambda t: [], 130)[:, 0] / 1e6
    for n, expected in {10: 3.9161, 50: 9.7778, 100: 18.8671, 130: 22.2012}.items():
        assert abs(population[n] - expected) <= DEC4, (n, population[n], expected)


def test_logistic_exact_with_rk4():
    """RK-4 follows the closed-form logistic solution."""
    c, pm, p0 = 1.25e-9, 25e6, 3e6
    population = run(Logistic(), 'rk4', 0.5, lambda t: [], 260)[:, 0]
    t = 0.5 * np.arange(261)
    exact = pm * p0 / (p0 + (pm - p0) * np.exp(-c * pm * t))
    assert np.max(np.abs(population - exact)) < 1.0


# Example 2.2: table suspension, spec section 10 SI values with the book's rounding.
BOOK_SI = {'mass': 18.12907, 'stiffness': 656.7256, 'damping': 58.37561}
STEP_FORCE = 53.37866


def modal(table):
    """Return ``(wn, zeta, wd)`` from the eigenvalues of the model's A matrix."""
    a = table.matrices()[0]
    lam = np.linalg.eigvals(a)
    lam = lam[np.argmax(lam.imag)]
    return abs(lam), -lam.real / abs(lam), lam.imag


def test_example_2_2_modal_values():
    """Book-rounded SI values give wn = 6.0187, zeta = 0.2675, wd = 5.7994."""
    wn, zeta, wd = modal(Table(**BOOK_SI))
    assert abs(wn - 6.0187) <= DEC4
    assert abs(zeta - 0.2675) <= DEC4
    assert abs(wd - 5.7994) <= DEC4


def test_example_2_2_exact_conversion():
    """The exact lbm and lbf/ft conversion gives wn = 6.0163 rad/s."""
    wn, _, _ = modal(Table(mass=40 * LBM, stiffness=45 * LBF / FT, damping=4 * LBF / FT))
    assert abs(wn - 6.0163) <= DEC4


def test_example_2_2_step_response():
    """RK-4 with a small step follows the analytic step response to 1e-6 m."""
    m, k, c = BOOK_SI['mass'], BOOK_SI['stiffness'], BOOK_SI['damping']
    step = 1e-3
    states = run(Table(**BOOK_SI), 'rk4', step, lambda t: [STEP_FORCE, 0.0], 5000)
    t = step * np.arange(len(states))
    sigma = c / (2 * m)
    wd = math.sqrt(k / m - sigma ** 2)
    final = STEP_FORCE / k
    decay = np.exp(-sigma * t)
    x = final * (1 - decay * (np.cos(wd * t) + sigma / wd * np.sin(wd * t)))
    v = final * (k / m) / wd * decay * np.sin(wd * t)
    assert np.max(np.abs(states[:, 0] - x)) < 1e-6
    assert np.max(np.abs(states[:, 1] - v)) < 1e-6
    # The book's rounded formula, in ft: x = 0.2667 [1 - e^-1.61t (cos 5.7994t + ...)].
    book = 0.2667 * (1 - np.exp(-1.61 * t) * (np.cos(5.7994 * t)
                                              + 0.2776 * np.sin(5.7994 * t)))
    assert np.max(np.abs(states[:, 0] / FT - book)) < 2e-4


def test_example_2_2_force_and_disturbance_add():
    """The disturbance input acts like the force; the final position is 0.2667 ft."""
    half = STEP_FORCE / 2
    states = run(Table(**BOOK_SI), 'rk4', 0.01, lambda t: [half, half], 2000)
    assert abs(states[-1, 0] / FT - 0.2667) <= DEC4
    assert abs(states[-1, 1]) < 1e-9
