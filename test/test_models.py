"""
Plant models through the core API: physics, limits, validation, config files.

Expected values are derived by hand here (steady states, transfer
functions, closed-form responses) or computed independently with scipy.
"""

import math
import pathlib

from dynsim_ros.models import make_model, MODELS
from dynsim_ros.models.aircraft_pitch import AircraftPitch
from dynsim_ros.models.lti import LTI
from dynsim_ros.models.table import Table
from dynsim_ros.models.tank import Tank
from dynsim_ros.models.two_tank import TwoTank
from dynsim_ros.numerics.integrators import IntegratorError, make_integrator
from dynsim_ros.numerics.policies import make_policy
from dynsim_ros.numerics.simulation import Simulation
from dynsim_ros.params.spec import ParameterError
import numpy as np
import pytest
from scipy import linalg, signal
import yaml

CONFIG = pathlib.Path(__file__).resolve().parent.parent / 'config'


def simulate(model, method, step, inputs, steps):
    """Return the Simulation after ``steps`` frames and the states of every frame."""
    sim = Simulation(model, make_integrator(method), make_policy('exact', inputs), step)
    states = [sim.x.copy()]
    for _ in range(steps):
        sim.advance(None)
        states.append(sim.x.copy())
    return sim, np.array(states)


# --- tank -------------------------------------------------------------------------------

def test_tank_sqrt_drains_to_empty_never_negative():
    """A coarse Euler step overshoots below zero; the level stays >= 0, outflow 0."""
    tank = Tank(area=1.0, outflow_model='sqrt', discharge_coefficient=1.0, initial_level=0.5)
    # Unclipped, the first step would give 0.5 - sqrt(0.5) < 0.
    sim, states = simulate(tank, 'euler', 1.0, lambda t: [0.0], 5)
    assert np.all(states >= 0.0)
    assert states[-1, 0] == 0.0
    level, outflow, spill = sim.outputs([0.0])
    assert (level, outflow, spill) == (0.0, 0.0, 0.0)
    assert sim.derivative([0.0]) == pytest.approx([0.0], abs=0.0)
    assert 'tank empty' in tank.health(sim.x)


def test_tank_empty_has_no_outflow_at_negative_stage_states():
    """An integrator stage below zero sees an empty tank: no outflow."""
    for model in ('linear', 'sqrt'):
        tank = Tank(area=2.0, resistance=1.0, outflow_model=model)
        assert tank.f(0.0, np.array([-0.3]), np.array([0.4])) == pytest.approx([0.2])
        assert tank.g(0.0, np.array([-0.3]), np.array([0.4]))[1] == 0.0


def test_tank_rim_spills_excess():
    """At the rim the level stays put and the excess inflow leaves as spill."""
    area, resistance, rim, inflow = 0.5, 2.0, 0.6, 1.0
    tank = Tank(area=area, resistance=resistance, max_level=rim, initial_level=0.0)
    assert not tank.linear
    for method, step in (('euler', 0.2), ('rk4', 0.05)):
        sim, states = simulate(tank, method, step, lambda t: [inflow], 400)
        assert np.all(states[:, 0] <= rim)
        assert sim.x[0] == rim
        level, outflow, spill = sim.outputs([inflow])
        assert level == rim
        assert outflow == pytest.approx(rim / resistance)
        assert spill == pytest.approx(inflow - rim / resistance)
        assert 'tank at rim (spilling)' in tank.health(sim.x)


def test_tank_rim_drains_when_inflow_stops():
    """A full tank drains below the rim once the inflow is less than the outflow."""
    tank = Tank(area=1.0, resistance=1.0, max_level=1.0, initial_level=1.0)
    sim, _ = simulate(tank, 'rk4', 0.1, lambda t: [0.0], 10)
    assert sim.x[0] == pytest.approx(math.exp(-1.0), rel=1e-5)
    assert sim.outputs([0.0])[2] == 0.0


def test_tank_sqrt_steady_state():
    """Square-root outflow settles at H = (F/c)^2."""
    inflow, coeff = 0.3, 0.5
    tank = Tank(area=1.0, outflow_model='sqrt', discharge_coefficient=coeff, initial_level=0.0)
    sim, _ = simulate(tank, 'rk4', 0.1, lambda t: [inflow], 1000)
    assert sim.x[0] == pytest.approx((inflow / coeff) ** 2, rel=1e-9)
    assert sim.outputs([inflow])[1] == pytest.approx(inflow, rel=1e-9)


def test_tank_linear_matrices():
    """The linear tank without a rim is ``H' = -H/(A R) + F/A``, outflow ``H/R``."""
    tank = Tank(area=4.0, resistance=0.5)
    assert tank.linear
    a, b, c, d = tank.matrices()
    assert a == pytest.approx(np.array([[-0.5]]))
    assert b == pytest.approx(np.array([[0.25]]))
    assert c == pytest.approx(np.array([[1.0], [2.0], [0.0]]))
    assert not d.any()
    assert not Tank(outflow_model='sqrt').linear
    with pytest.raises(TypeError):
        Tank(outflow_model='sqrt').matrices()


def test_tank_linearisation():
    """Analytic slopes: -1/(A R) even at an empty tank or a rim; -c/(2 A sqrt(H)) for sqrt."""
    rimmed = Tank(area=2.0, resistance=0.5, max_level=1.0, initial_level=0.0)
    a, b = rimmed.linearize()
    assert (a[0, 0], b[0, 0]) == pytest.approx((-1.0, 0.5))
    assert rimmed.linearize(x=[1.0], u=[5.0])[0][0, 0] == pytest.approx(-1.0)
    sqrt_tank = Tank(area=2.0, outflow_model='sqrt', discharge_coefficient=0.3,
                     initial_level=0.0)
    assert sqrt_tank.linearize(x=[0.25])[0][0, 0] == pytest.approx(-0.3 / (2 * 2.0 * 0.5))
    # Empty with inflow F: about the settling level (F/c)^2, slope -c^2/(2 A F).
    assert sqrt_tank.linearize(x=[0.0], u=[0.6])[0][0, 0] == pytest.approx(
        -0.3 ** 2 / (2 * 2.0 * 0.6))
    assert sqrt_tank.linearize()[0][0, 0] == 0.0


def test_tank_initial_level_above_rim_rejected():
    """An initial level above the rim is refused, naming the parameter."""
    with pytest.raises(ParameterError, match="'initial_level' = 2.0.*max_level"):
        Tank(max_level=1.0, initial_level=2.0)


# --- two tanks --------------------------------------------------------------------------

TWO = {'area1': 2.0, 'area2': 1.0, 'resistance12': 1.5, 'resistance2': 2.0}
F1, F2 = 0.4, 0.1


def test_two_tank_non_interacting_steady_state():
    """Non-interacting: H1 = R12 F1, F12 = F1, H2 = R2 (F1 + F2)."""
    model = TwoTank(coupling='non_interacting', **TWO)
    sim, _ = simulate(model, 'rk4', 0.05, lambda t: [F1, F2], 4000)
    h1, h2 = 1.5 * F1, 2.0 * (F1 + F2)
    assert sim.x == pytest.approx([h1, h2], rel=1e-9)
    assert sim.outputs([F1, F2]) == pytest.approx([F1, F1 + F2, 2.0 * h1 + 1.0 * h2],
                                                  rel=1e-9)


def test_two_tank_interacting_steady_state():
    """Interacting: outflow F1 + F2, H2 = R2 (F1 + F2), H1 = H2 + R12 F1."""
    model = TwoTank(coupling='interacting', **TWO)
    sim, _ = simulate(model, 'rk4', 0.05, lambda t: [F1, F2], 4000)
    h2 = 2.0 * (F1 + F2)
    h1 = h2 + 1.5 * F1
    assert sim.x == pytest.approx([h1, h2], rel=1e-9)
    assert sim.outputs([F1, F2]) == pytest.approx([F1, F1 + F2, 2.0 * h1 + 1.0 * h2],
                                                  rel=1e-9)


def test_two_tank_only_inflow2_non_interacting():
    """Non-interacting with F1 = 0: tank 1 stays empty, H2 = R2 F2."""
    model = TwoTank(coupling='non_interacting', **TWO)
    sim, _ = simulate(model, 'rk4', 0.05, lambda t: [0.0, F2], 4000)
    assert sim.x == pytest.approx([0.0, 2.0 * F2], abs=1e-12)
    assert 'tank 1 empty' in model.health(sim.x)


def test_two_tank_flow_reverses_when_h2_above_h1():
    """Interacting with H2 > H1 the flow runs from tank 2 into tank 1."""
    model = TwoTank(coupling='interacting', initial_level1=0.1, initial_level2=0.5, **TWO)
    x = model.initial_state()
    flow12 = model.g(0.0, x, np.zeros(2))[0]
    assert flow12 == pytest.approx((0.1 - 0.5) / 1.5)
    assert model.f(0.0, x, np.zeros(2))[0] > 0.0
    assert 'flow reversed (tank 2 to tank 1)' in model.health(x)
    # Tank 1 empty, tank 2 full: tank 1 still fills from tank 2.
    assert model.f(0.0, np.array([0.0, 0.5]), np.zeros(2))[0] > 0.0
    # Without interaction the flow from tank 1 only depends on H1.
    plain = TwoTank(coupling='non_interacting', **TWO)
    assert plain.g(0.0, x, np.zeros(2))[0] == pytest.approx(0.1 / 1.5)


def test_two_tank_levels_never_negative():
    """A coarse Euler step that would overshoot below zero leaves the levels at zero."""
    model = TwoTank(coupling='non_interacting', area1=1.0, area2=1.0, resistance12=0.5,
                    resistance2=0.5, initial_level1=1.0, initial_level2=1.0)
    sim, states = simulate(model, 'euler', 1.0, lambda t: [0.0, 0.0], 6)
    assert np.all(states >= 0.0)
    assert sim.outputs([0.0, 0.0]) == pytest.approx([0.0, 0.0, 0.0], abs=0.0)


@pytest.mark.parametrize('coupling', ['interacting', 'non_interacting'])
def test_two_tank_matrices(coupling):
    """A, B, C, D as in section 2.6, and ``A x + B u`` equals ``f`` for positive levels."""
    a1, a2, r12, r2 = 2.0, 1.0, 1.5, 2.0
    model = TwoTank(coupling=coupling, **TWO)
    assert model.linear
    a, b, c, d = model.matrices()
    if coupling == 'interacting':
        a_ref = [[-1 / (a1 * r12), 1 / (a1 * r12)],
                 [1 / (a2 * r12), -1 / (a2 * r2) - 1 / (a2 * r12)]]
        c_ref = [[1 / r12, -1 / r12], [0.0, 1 / r2], [a1, a2]]
    else:
        a_ref = [[-1 / (a1 * r12), 0.0], [1 / (a2 * r12), -1 / (a2 * r2)]]
        c_ref = [[1 / r12, 0.0], [0.0, 1 / r2], [a1, a2]]
    assert a == pytest.approx(np.array(a_ref))
    assert b == pytest.approx(np.diag([1 / a1, 1 / a2]))
    assert c == pytest.approx(np.array(c_ref))
    assert d.shape == (3, 2) and not d.any()
    for x, u in (([0.3, 0.7], [0.2, 0.1]), ([1.2, 0.1], [0.0, 0.5])):
        x, u = np.array(x), np.array(u)
        assert model.f(0.0, x, u) == pytest.approx(a @ x + b @ u)
        assert model.g(0.0, x, u) == pytest.approx(c @ x + d @ u)


def test_two_tank_matches_matrix_exponential():
    """RK-4 of the interacting tanks matches ``x(T) = Phi x0 + Gamma u`` (scipy expm)."""
    model = TwoTank(coupling='interacting', initial_level1=0.2, **TWO)
    a = np.array([[-1 / 3, 1 / 3], [2 / 3, -2 / 3 - 1 / 2]])
    b = np.diag([0.5, 1.0])
    u = np.array([F1, F2])
    big = linalg.expm(np.block([[a, b], [np.zeros((2, 4))]]) * 5.0)
    expected = big[:2, :2] @ np.array([0.2, 0.0]) + big[:2, 2:] @ u
    sim, _ = simulate(model, 'rk4', 0.01, lambda t: u, 500)
    assert sim.x == pytest.approx(expected, abs=1e-9)


def test_two_tank_zoh_is_exact():
    """The linear declaration lets ``zoh`` run; for a held input it is exact at any step."""
    model = TwoTank(coupling='interacting', initial_level1=0.2, **TWO)
    a = np.array([[-1 / 3, 1 / 3], [2 / 3, -2 / 3 - 1 / 2]])
    b = np.diag([0.5, 1.0])
    u = np.array([F1, F2])
    big = linalg.expm(np.block([[a, b], [np.zeros((2, 4))]]) * 5.0)
    expected = big[:2, :2] @ np.array([0.2, 0.0]) + big[:2, 2:] @ u
    sim, _ = simulate(model, 'zoh', 2.5, lambda t: u, 2)
    assert sim.x == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize('plant, values, allowed', [
    ('tank', {}, True), ('tank', {'max_level': 2.0}, False),
    ('tank', {'outflow_model': 'sqrt'}, False), ('two_tank', {}, True),
    ('table', {}, True), ('lti', {}, True), ('aircraft_pitch', {}, False),
    ('aircraft_pitch', {'elevator_limit': 0.0}, True),
])
def test_zoh_only_for_linear_models(plant, values, allowed):
    """``zoh`` accepts exactly the models that declare themselves linear."""
    model = make_model(plant, values)
    assert model.linear is allowed
    if allowed:
        simulate(model, 'zoh', 0.1, lambda t: np.zeros(len(model.input_names)), 3)
    else:
        with pytest.raises(IntegratorError, match='needs a linear model'):
            simulate(model, 'zoh', 0.1, lambda t: np.zeros(len(model.input_names)), 3)


# --- table ------------------------------------------------------------------------------

def test_table_acceleration_output():
    """The output is ``(f + d - c v - k x) / m``; force and disturbance add."""
    table = Table(mass=2.0, stiffness=8.0, damping=0.5)
    x, u = np.array([0.1, -0.4]), np.array([3.0, -1.0])
    expected = (3.0 - 1.0 - 0.5 * -0.4 - 8.0 * 0.1) / 2.0
    assert table.g(0.0, x, u) == pytest.approx([expected])
    assert table.f(0.0, x, u) == pytest.approx([-0.4, expected])
    a, b, c, d = table.matrices()
    assert c @ x + d @ u == pytest.approx([expected])
    assert a @ x + b @ u == pytest.approx([-0.4, expected])


def test_table_initial_state_and_free_oscillation():
    """Undamped from x0 the table oscillates as ``x0 cos(wn t)``."""
    table = Table(mass=2.0, stiffness=8.0, damping=0.0, initial_position=0.05)
    _, states = simulate(table, 'rk4', 0.001, lambda t: [0.0, 0.0], 3000)
    t = 0.001 * np.arange(3001)
    assert states[:, 0] == pytest.approx(0.05 * np.cos(2.0 * t), abs=1e-9)


# --- aircraft pitch ---------------------------------------------------------------------

def test_aircraft_pitch_transfer_function():
    """pitch/elevator_cmd is the airframe's (1.151 s + 0.1774)/(s^3 + 0.739 s^2 + 0.921 s)."""
    tau = 0.05
    model = AircraftPitch(elevator_limit=0.0, actuator_time_constant=tau)
    assert model.linear
    a, b, c, d = model.matrices()
    num, den = signal.ss2tf(a, b, c[:1], d[:1])
    # Expected: airframe times the actuator lag 1 / (tau s + 1), monic denominator.
    num_ref = np.polymul([1.151, 0.1774], [1.0 / tau])
    den_ref = np.polymul([1.0, 0.739, 0.921, 0.0], [1.0, 1.0 / tau])
    num = np.trim_zeros(np.round(num[0], 12), 'f')
    assert num == pytest.approx(num_ref, rel=2e-3)
    assert den == pytest.approx(den_ref, rel=2e-3, abs=1e-9)


def test_aircraft_pitch_linearisation_with_limit():
    """With a limit the model is nonlinear; about trim it linearises to the small-signal model."""
    limited = AircraftPitch()
    assert not limited.linear
    with pytest.raises(TypeError, match='elevator_limit'):
        limited.matrices()
    a_lin, b_lin = limited.linearize()
    a, b, _, _ = AircraftPitch(elevator_limit=0.0).matrices()
    assert a_lin == pytest.approx(a, abs=1e-6)
    assert b_lin == pytest.approx(b, abs=1e-6)


def test_aircraft_pitch_equations():
    """``f`` is the spec's airframe driven by the actuator state, plus the lag."""
    model = AircraftPitch()
    x = np.array([0.01, -0.02, 0.05, 0.1])
    alpha, q, _, delta = x
    expected = [-0.313 * alpha + 56.7 * q + 0.232 * delta,
                -0.0139 * alpha - 0.426 * q + 0.0203 * delta,
                56.7 * q,
                (0.2 - delta) / 0.05]
    assert model.f(0.0, x, np.array([0.2])) == pytest.approx(expected)
    assert model.g(0.0, x, np.array([0.2])) == pytest.approx([0.05, -0.02, 0.1, 0.04])


def test_aircraft_pitch_elevator_saturates():
    """A command beyond the limit drives the elevator to the limit as a first-order lag."""
    limit, tau = 0.35, 0.05
    model = AircraftPitch(elevator_limit=limit, actuator_time_constant=tau)
    sim, states = simulate(model, 'rk4', 0.001, lambda t: [1.0], 500)
    t = 0.001 * np.arange(501)
    assert states[:, 3] == pytest.approx(limit * (1 - np.exp(-t / tau)), abs=1e-9)
    assert np.all(np.abs(states[:, 3]) <= limit)
    assert 'elevator at its limit' in model.health(sim.x)
    sim, states = simulate(model, 'rk4', 0.001, lambda t: [-1.0], 500)
    assert states[-1, 3] == pytest.approx(-limit, rel=1e-4)


# --- lti --------------------------------------------------------------------------------

def test_lti_default_is_first_order_lag():
    """The default is ``x' = -x + u``, ``y = x``, starting at zero."""
    model = LTI()
    assert (model.state_names, model.input_names, model.output_names) == (
        ('x',), ('u',), ('y',))
    sim, _ = simulate(model, 'rk4', 0.01, lambda t: [2.0], 100)
    assert sim.x[0] == pytest.approx(2.0 * (1 - math.exp(-1.0)), rel=1e-9)


def test_lti_two_states_against_scipy():
    """A 2-state, 2-input, 1-output LTI follows scipy's lsim (zero-order-held input)."""
    a = [0.0, 1.0, -4.0, -0.8]
    b = [0.0, 0.0, 1.0, 0.5]
    c = [1.0, 0.0]
    d = [0.0, 0.25]
    model = LTI(a=a, b=b, c=c, d=d, state_names=['pos', 'vel'],
                input_names=['push', 'wind'], output_names=['reading'],
                initial_state=[0.1, 0.0])
    u = np.array([1.0, -0.4])
    sim, states = simulate(model, 'rk4', 0.001, lambda t: u, 3000)
    t = 0.001 * np.arange(3001)
    sys = signal.StateSpace(np.reshape(a, (2, 2)), np.reshape(b, (2, 2)),
                            np.reshape(c, (1, 2)), np.reshape(d, (1, 2)))
    _, y, x = signal.lsim(sys, np.tile(u, (len(t), 1)), t, X0=[0.1, 0.0])
    assert states == pytest.approx(x, abs=1e-8)
    assert sim.outputs(u) == pytest.approx([y[-1]], abs=1e-8)


def test_lti_empty_d_and_initial_state_mean_zeros():
    """Empty ``d`` and ``initial_state`` are zeros of the right shapes."""
    model = LTI(a=[0.0, 1.0, -1.0, 0.0], b=[0.0, 1.0], c=[1.0, 0.0, 0.0, 1.0], d=[],
                state_names=['p', 'v'], input_names=['f'], output_names=['y1', 'y2'],
                initial_state=[])
    _, _, _, d = model.matrices()
    assert d.shape == (2, 1) and not d.any()
    assert list(model.initial_state()) == [0.0, 0.0]


@pytest.mark.parametrize('values, name, expected_text', [
    ({'b': [1.0, 2.0]}, 'b', 'length 1 (states x inputs = 1 x 1, row-major), got length 2'),
    ({'a': [1.0, 2.0, 3.0]}, 'a', 'length 1 (states x states = 1 x 1, row-major), got length 3'),
    ({'state_names': ['p', 'v'], 'b': [1.0, 1.0], 'c': [1.0, 0.0]}, 'a',
     'length 4 (states x states = 2 x 2, row-major), got length 1'),
    ({'c': [1.0, 1.0]}, 'c', 'length 1 (outputs x states = 1 x 1, row-major), got length 2'),
    ({'d': [1.0, 1.0]}, 'd', 'got length 2; or empty for zeros'),
    ({'initial_state': [1.0, 2.0]}, 'initial_state',
     'length 1 (one number per state), got length 2'),
])
def test_lti_length_mismatch_messages(values, name, expected_text):
    """A list of the wrong length names the parameter, its length and the expected one."""
    with pytest.raises(ParameterError) as err:
        LTI(**values)
    assert err.value.name == name
    assert f"parameter '{name}' = " in str(err.value)
    assert expected_text in str(err.value)


@pytest.mark.parametrize('values, name, bad', [
    ({'state_names': ['1x']}, 'state_names', "'1x'"),
    ({'input_names': ['u-1']}, 'input_names', "'u-1'"),
    ({'output_names': ['y/z']}, 'output_names', "'y/z'"),
    ({'output_names': ['x']}, 'output_names', "'x' is already used in state_names"),
    ({'state_names': ['p', 'p'], 'a': [0.0] * 4, 'b': [0.0] * 2, 'c': [0.0] * 2},
     'state_names', "'p' is already used"),
    ({'input_names': []}, 'input_names', 'at least one name'),
])
def test_lti_bad_names(values, name, bad):
    """Names must be topic tokens, unique across the lists, and at least one per list."""
    with pytest.raises(ParameterError) as err:
        LTI(**values)
    assert err.value.name == name
    assert bad in str(err.value)


def test_lti_good_names_accepted():
    """Underscores and digits after the first character are fine."""
    model = LTI(state_names=['_x1'], input_names=['u_in'], output_names=['y2_out'])
    assert model.output_names == ('y2_out',)


# --- parameter validation of every model ------------------------------------------------

@pytest.mark.parametrize('plant, name, value, allowed', [
    ('tank', 'area', float('nan'), 'a finite number > 0 [m^2]'),
    ('tank', 'area', 'big', 'a finite number > 0 [m^2]'),
    ('tank', 'area', -1.0, 'a finite number > 0 [m^2]'),
    ('tank', 'resistance', float('inf'), 'a finite number > 0 [s/m^2]'),
    ('tank', 'outflow_model', 'cubic', "one of 'linear', 'sqrt'"),
    ('tank', 'initial_level', -0.1, 'a finite number >= 0 [m]'),
    ('two_tank', 'area1', float('nan'), 'a finite number > 0 [m^2]'),
    ('two_tank', 'area2', -2.0, 'a finite number > 0 [m^2]'),
    ('two_tank', 'resistance12', '3', 'a finite number > 0 [s/m^2]'),
    ('two_tank', 'resistance2', 0.0, 'a finite number > 0 [s/m^2]'),
    ('two_tank', 'coupling', 'loose', "one of 'non_interacting', 'interacting'"),
    ('two_tank', 'initial_level2', -1.0, 'a finite number >= 0 [m]'),
    ('table', 'mass', float('nan'), 'a finite number > 0 [kg]'),
    ('table', 'mass', -18.0, 'a finite number > 0 [kg]'),
    ('table', 'stiffness', 'stiff', 'a finite number >= 0 [N/m]'),
    ('table', 'damping', -1.0, 'a finite number >= 0 [N s/m]'),
    ('table', 'initial_position', float('inf'), 'a finite number [m]'),
    ('aircraft_pitch', 'actuator_time_constant', float('nan'), 'a finite number > 0 [s]'),
    ('aircraft_pitch', 'actuator_time_constant', -0.05, 'a finite number > 0 [s]'),
    ('aircraft_pitch', 'elevator_limit', 'big', 'a finite number >= 0 and <= 1.5708 [rad]'),
    ('aircraft_pitch', 'elevator_limit', 2.0, 'a finite number >= 0 and <= 1.5708 [rad]'),
    ('aircraft_pitch', 'initial_pitch', float('nan'), 'a finite number [rad]'),
    ('aircraft_pitch', 'airframe_a', [float('nan')] * 9, 'a list of finite numbers [1/s]'),
    ('aircraft_pitch', 'airframe_a', [1.0] * 8, 'a list of exactly 9 numbers (got 8)'),
    ('aircraft_pitch', 'airframe_b', [1.0] * 4, 'a list of exactly 3 numbers (got 4)'),
    ('aircraft_pitch', 'airframe_b', 'ones', 'a list of finite numbers [1/s]'),
    ('lti', 'a', [float('nan')], 'a list of finite numbers [1/s]'),
    ('lti', 'b', 'one', 'a list of finite numbers'),
    ('lti', 'state_names', [3], 'a list of strings'),
])
def test_parameter_validation_messages(plant, name, value, allowed):
    """A bad value is a ParameterError naming the parameter, the value and what is allowed."""
    with pytest.raises(ParameterError) as err:
        make_model(plant, {name: value})
    assert err.value.name == name
    message = str(err.value)
    assert f"parameter '{name}' = " in message
    assert repr(value) in message or repr(list(value)) in message
    assert allowed in message


@pytest.mark.parametrize('plant', sorted(MODELS))
def test_unknown_parameter_lists_known(plant):
    """An unknown name is refused with the list of known parameters."""
    with pytest.raises(ParameterError, match='unknown parameter; known: '):
        make_model(plant, {'no_such_parameter': 1.0})


#: Plants that build from their defaults alone (``fmu`` needs a file: test_fmu.py).
BUILT_IN = sorted(name for name in MODELS if name != 'fmu')


@pytest.mark.parametrize('plant', BUILT_IN)
def test_defaults_build_and_are_consistent(plant):
    """Every model builds from its defaults with matching dimensions and finite values."""
    model = make_model(plant)
    x = model.initial_state()
    u = np.zeros(len(model.input_names))
    assert len(x) == len(model.state_names)
    assert len(model.f(0.0, x, u)) == len(model.state_names)
    assert len(model.g(0.0, x, u)) == len(model.output_names)
    assert np.all(np.isfinite(model.f(0.0, x, u)))
    for spec in model.parameters:
        assert spec.description, spec.name
        assert spec.unit or spec.kind != 'float', f'{spec.name} has no unit'
        assert spec.validate(spec.default) == spec.default, spec.name
    if model.linear:
        a, b, c, d = model.matrices()
        assert a.shape == (len(x), len(x)) and b.shape == (len(x), len(u))
        assert c.shape == (len(model.output_names), len(x))
        assert d.shape == (len(model.output_names), len(u))
        assert model.f(0.0, x + 0.1, u + 0.1) == pytest.approx(a @ (x + 0.1) + b @ (u + 0.1))


# --- shipped parameter files ------------------------------------------------------------

def load_config(path):
    """Return ``(plant, values)`` of a ROS 2 parameters file with one plant node."""
    data = yaml.safe_load(path.read_text())
    assert isinstance(data, dict) and len(data) == 1, path.name
    (plant, block), = data.items()
    assert set(block) == {'ros__parameters'}, path.name
    return plant, block['ros__parameters']


# Plant presets only; the closed-loop scenario files (scenario_*.yaml) have their own tests.
CONFIG_FILES = sorted(p for p in CONFIG.glob('*.yaml') if not p.name.startswith('scenario_'))


def test_expected_config_files_shipped():
    """The book examples, the first-order LTI and the lab presets are there."""
    names = {p.name for p in CONFIG_FILES}
    for expected in ('tank_example_1_2.yaml', 'table_example_2_2.yaml',
                     'two_tank_example_2_9.yaml', 'aircraft_pitch.yaml',
                     'lti_first_order.yaml', 'tank_lab.yaml', 'two_tank_lab.yaml'):
        assert expected in names


@pytest.mark.parametrize('path', CONFIG_FILES, ids=lambda p: p.name)
def test_config_file_builds_model(path):
    """Each file is keyed by a plant's node name and holds only valid model parameters."""
    plant, values = load_config(path)
    assert plant in MODELS, path.name
    assert path.name.startswith(plant), path.name
    known = {spec.name for spec in MODELS[plant].parameters}
    assert set(values) <= known, path.name
    model = make_model(plant, values)
    assert np.all(np.isfinite(model.initial_state()))
    assert path.read_text().lstrip().startswith('#'), 'every file says where it comes from'


def test_config_tank_example_1_2():
    """Example 1.2 in SI: tau = A R = 1200 s, gain R = 2 ft per ft^3/min, H0 = 4 ft."""
    _, values = load_config(CONFIG / 'tank_example_1_2.yaml')
    assert values['area'] * values['resistance'] == pytest.approx(1200.0, rel=1e-6)
    assert values['resistance'] == pytest.approx(2 * 0.3048 * 60 / 0.028316846592, rel=1e-6)
    assert values['initial_level'] == pytest.approx(1.2192)


def test_config_table_example_2_2():
    """Example 2.2 in SI gives the book's wn = 6.0187 rad/s and zeta = 0.2675."""
    _, v = load_config(CONFIG / 'table_example_2_2.yaml')
    wn = math.sqrt(v['stiffness'] / v['mass'])
    assert wn == pytest.approx(6.0187, abs=5e-5)
    assert v['damping'] / (2 * math.sqrt(v['stiffness'] * v['mass'])) == pytest.approx(
        0.2675, abs=5e-5)


def test_config_lti_first_order_is_example_1_1():
    """The first-order LTI file is dy/dt = -2 y + u, y(0) = 1."""
    _, v = load_config(CONFIG / 'lti_first_order.yaml')
    assert (v['a'], v['b'], v['c'], v['initial_state']) == ([-2.0], [1.0], [1.0], [1.0])


def time_constants(plant, values):
    """Return a lab preset's time constants [s], derived by hand from its parameters."""
    model = make_model(plant, values)
    p = model.params
    if plant == 'tank' and p['outflow_model'] == 'linear':
        return [p['area'] * p['resistance']]
    if plant == 'tank':
        # Linearised about half the rim height: dF0/dH = c / (2 sqrt(H)).
        return [2.0 * p['area'] * math.sqrt(p['max_level'] / 2) / p['discharge_coefficient']]
    return list(-1.0 / np.linalg.eigvals(model.matrices()[0]).real)


@pytest.mark.parametrize('name', ['tank_lab.yaml', 'two_tank_lab.yaml', 'tank_sqrt_lab.yaml'])
def test_config_lab_presets_are_fast(name):
    """Lab presets settle in seconds (time constants 0.5 s to 20 s); lab tanks have rims."""
    plant, values = load_config(CONFIG / name)
    taus = np.array(time_constants(plant, values))
    assert np.all((taus > 0.5) & (taus < 20.0)), taus
    if plant == 'tank':
        assert values['max_level'] > 0.0
