"""
Input policies: their effect on accuracy, and which methods they can serve.

Plant: the linear-outflow tank with A = 1 m^2 and R = 1 s/m^2, i.e.
``y' = -a y + b u`` with a = b = 1 and y(0) = 1, driven by
``u(t) = U0 + U1 sin(w t + phi)``.  Its closed-form solution is

    y(t) = y0 e^(-a t) + b U0 (1 - e^(-a t)) / a
           + b U1 Im[e^(i phi) (e^(i w t) - e^(-a t)) / (a + i w)].

Theory of the orders (global error, smooth input): a policy hands stage
``c`` an input with an error ``e(c)``; per frame the plant integrates
``h sum_i b_i e(c_i)`` of it, so the run's error is O(h^k) when ``e`` is
O(h^k) and that weighted sum does not vanish; the method's own O(h^p) error
adds, giving order min(p, k).

- ``exact``: e = 0, the method's order (rk4: 4).
- ``hold``: e(c) = -c h u' + O(h^2); sum b_i c_i = 1/2 for every method of
  order >= 2, so order 1 (the input is in effect h/2 late).
- ``delay``: e(c) = -h u' + O(h^2): order 1, with twice hold's error.
- ``extrapolate_linear``: e(c) = -u'' h^2 c (c + 1) / 2; for rk4
  sum b_i c_i (c_i + 1) / 2 = 5/12, so order 2.
- ``extrapolate_quadratic``: e(c) = -u''' h^3 c (c + 1) (c + 2) / 6; for
  rk4 the weighted sum is 3/8, so order 3 -- provided the start-up frames,
  which have fewer past samples (frame 0 holds, frame 1 extrapolates
  linearly), do not dominate: frame 0's hold leaves an O(h^2) error
  proportional to u'(0).  With u'(0) = 0 (phi = pi/2) the order is 3; with
  u'(0) != 0 (phi = 0) it is 2.
- ``subframe``: samples at the stage times themselves, e = 0, so a
  real-time-compatible method keeps its order (rk3_rt: 3, rk2_midpoint: 2).
"""

import math

from dynsim_ros.models.tank import Tank
from dynsim_ros.numerics.integrators import make_integrator
from dynsim_ros.numerics.open_loop import run
from dynsim_ros.numerics.policies import make_policy, POLICY_NAMES, PolicyError
from dynsim_ros.numerics.simulation import Simulation
from dynsim_ros.settings.plant_setup import open_loop_setup, setup_plant
import numpy as np
import pytest

A = B = 1.0
Y0 = 1.0
#: The tank of the runs: area 1 m^2, resistance 1 s/m^2, so a = b = 1.
TANK = {'area': 1.0, 'resistance': 1.0, 'initial_level': Y0}
U0, U1, W = 2.0, 1.0, 2.0
DURATION = 4.0
STEPS = (0.1, 0.05, 0.025, 0.0125)
SINE, COSINE = 0.0, math.pi / 2


def exact(t, phi):
    """Return the closed-form level for the input ``U0 + U1 sin(W t + phi)``."""
    t = np.asarray(t, float)
    decay = np.exp(-A * t)
    forced = np.imag(np.exp(1j * phi) * (np.exp(1j * W * t) - decay) / (A + 1j * W))
    return Y0 * decay + B * U0 * (1.0 - decay) / A + B * U1 * forced


def max_error(integrator, policy, h, phi):
    """Return the largest |simulated - exact| level over a run with step ``h``."""
    setup = open_loop_setup('tank', {**TANK, 'integrator': integrator, 'input_policy': policy,
                                     'step_size': h},
                            {'inflow': lambda s: U0 + U1 * math.sin(W * s + phi)})
    t, x, _ = run(setup, DURATION)
    return float(np.max(np.abs(x[:, 0] - exact(t, phi))))


def fitted_order(integrator, policy, phi):
    """Return the log-log slope of the maximum error against the step size."""
    errors = [max_error(integrator, policy, h, phi) for h in STEPS]
    return float(np.polyfit(np.log(STEPS), np.log(errors), 1)[0])


def test_closed_form_matches_an_independent_integration():
    """The closed form agrees with scipy's solve_ivp at tight tolerances."""
    from scipy.integrate import solve_ivp
    for phi in (SINE, COSINE):
        sol = solve_ivp(lambda t, y: -A * y + B * (U0 + U1 * np.sin(W * t + phi)),
                        (0.0, DURATION), [Y0], rtol=1e-12, atol=1e-12, dense_output=True)
        times = np.linspace(0.0, DURATION, 9)
        assert np.allclose(sol.sol(times)[0], exact(times, phi), rtol=0, atol=1e-9)


@pytest.mark.parametrize('integrator, policy, phi, order', [
    ('rk4', 'exact', SINE, 4),
    ('rk4', 'hold', SINE, 1),
    ('rk4', 'delay', SINE, 1),
    ('rk4', 'extrapolate_linear', SINE, 2),
    ('rk4', 'extrapolate_linear', COSINE, 2),
    ('rk4', 'extrapolate_quadratic', COSINE, 3),
    ('rk4', 'extrapolate_quadratic', SINE, 2),
    ('rk3_rt', 'subframe', SINE, 3),
    ('rk3_rt', 'hold', SINE, 1),
    ('rk2_midpoint', 'subframe', SINE, 2),
    ('euler', 'hold', SINE, 1),
])
def test_order_with_a_sinusoidal_input(integrator, policy, phi, order):
    """The fitted order of accuracy is the one derived in the module docstring."""
    assert fitted_order(integrator, policy, phi) == pytest.approx(order, abs=0.3)


def test_delay_error_is_twice_the_hold_error():
    """A whole-frame delay costs twice the half-frame effective lag of hold."""
    h = STEPS[-1]
    ratio = max_error('rk4', 'delay', h, SINE) / max_error('rk4', 'hold', h, SINE)
    assert ratio == pytest.approx(2.0, abs=0.1)


def test_subframe_equals_exact_for_a_compatible_method():
    """Sampling at the stage times gives the exact policy's numbers."""
    h = 0.05
    assert max_error('rk3_rt', 'subframe', h, SINE) == pytest.approx(
        max_error('rk3_rt', 'exact', h, SINE), rel=1e-12, abs=0.0)


def _policy_inputs(name, u, frames, h=0.5):
    """Return the input a policy gives at c = 0.5 in each frame for a sampled ``u``."""
    policy = make_policy(name)
    values = []
    for n in range(frames):
        t = n * h
        policy.begin_frame(t, h)
        for c in policy.sample_times(make_integrator('rk4')):
            policy.record(c, [u(t + c * h)])
        values.append(float(policy.input_at(0.5)[0]))
    return values


def test_extrapolation_is_exact_for_polynomials_once_it_has_history():
    """Linear is exact for a ramp from frame 1, quadratic for a parabola from frame 2."""
    def ramp(t):
        """Return a ramp."""
        return 1.0 + 2.0 * t

    def parabola(t):
        """Return a parabola."""
        return 1.0 - t + 3.0 * t * t

    got = _policy_inputs('extrapolate_linear', ramp, 5)
    assert got[1:] == pytest.approx([ramp(n * 0.5 + 0.25) for n in range(1, 5)])
    assert got[0] == ramp(0.0)
    got = _policy_inputs('extrapolate_quadratic', parabola, 5)
    assert got[2:] == pytest.approx([parabola(n * 0.5 + 0.25) for n in range(2, 5)])


def test_delay_gives_the_input_one_frame_late():
    """For a ramp, delay at t_n + c h gives u(t_n + c h - h) exactly (after frame 0)."""
    got = _policy_inputs('delay', lambda t: 4.0 * t, 4)
    assert got[1:] == pytest.approx([4.0 * (n * 0.5 + 0.25 - 0.5) for n in range(1, 4)])


@pytest.mark.parametrize('integrator', ['rk4', 'rk3', 'rk2_heun'])
def test_subframe_refuses_an_incompatible_method(integrator):
    """A method with a stage at the frame end cannot use subframe; the message says why."""
    method = make_integrator(integrator)
    with pytest.raises(PolicyError) as err:
        make_policy('subframe').check(method)
    text = str(err.value)
    assert integrator in text and 'end of the frame' in text
    for works in ('hold', 'extrapolate_linear', 'extrapolate_quadratic', 'delay'):
        assert f"'{works}'" in text
    assert 'rk3_rt' in text
    with pytest.raises(PolicyError):
        Simulation(Tank(), method, make_policy('subframe'), 0.01)


@pytest.mark.parametrize('integrator', ['euler', 'rk2_midpoint', 'rk3_rt'])
def test_subframe_accepts_a_compatible_method(integrator):
    """Real-time-compatible methods are accepted by subframe."""
    Simulation(Tank(), make_integrator(integrator), make_policy('subframe'), 0.01)


def test_unknown_policy_lists_the_valid_names():
    """An unknown name is refused with every valid name in the message."""
    with pytest.raises(ValueError) as err:
        make_policy('zero_order')
    for name in POLICY_NAMES:
        assert name in str(err.value)


def test_exact_needs_a_function():
    """The exact policy without an input function says it is offline only."""
    with pytest.raises(ValueError, match='offline'):
        make_policy('exact')


def test_run_rows_and_outputs():
    """``run`` gives N + 1 rows from t = 0, and row n's outputs are g(t_n, x_n, u(t_n))."""
    model = Tank(**TANK)
    inflow = lambda s: 1.0 + s  # noqa: E731
    setup = open_loop_setup('tank', {**TANK, 'integrator': 'rk4', 'input_policy': 'hold',
                                     'step_size': 0.1}, {'inflow': inflow})
    t, x, y = run(setup, 0.3)
    assert t.tolist() == [0.0, 0.1, 0.2, 0.30000000000000004]
    assert x.shape == (4, 1) and y.shape == (4, 3)
    for n in range(4):
        assert y[n].tolist() == model.g(t[n], x[n], np.array([inflow(t[n])])).tolist()


def test_run_without_input_functions_holds_the_failsafe_inputs():
    """A setup with no known input runs on its failsafe inputs, from t = 0 at every run."""
    setup = setup_plant('tank', {**TANK, 'initial_level': 0.0, 'integrator': 'zoh',
                                 'input_policy': 'hold', 'step_size': 0.1,
                                 'failsafe_inputs': (2.0,)})
    t, x, _ = run(setup, 1.0)
    np.testing.assert_allclose(x[:, 0], B * 2.0 * (1.0 - np.exp(-A * t)) / A, rtol=0,
                               atol=1e-12)  # zoh is exact for a constant input
    assert run(setup, 1.0)[1].tolist() == x.tolist()


def test_run_hold_equals_exact_for_euler():
    """Euler only samples the frame start, so hold and exact give the same numbers."""
    inputs = {'inflow': lambda s: U0 + U1 * math.sin(W * s)}
    held, exact_x = (run(open_loop_setup('tank', {**TANK, 'integrator': 'euler', 'step_size': 0.1,
                                                  'input_policy': policy}, inputs), 1.0)[1]
                     for policy in ('hold', 'exact'))
    assert held.tolist() == exact_x.tolist()


def test_run_refuses_unknown_inputs_and_bad_samples():
    """An unknown input name lists the plant's inputs; an out-of-range sample is named."""
    values = {'integrator': 'rk4', 'step_size': 0.1}
    with pytest.raises(ValueError, match='inflow'):
        open_loop_setup('tank', {**values, 'input_policy': 'exact'}, {'outflow': lambda s: 1.0})
    setup = open_loop_setup('tank', {**values, 'input_policy': 'hold'},
                            {'inflow': lambda s: 0.5 - s})
    with pytest.raises(ValueError, match="'inflow' = -0.1.* at t = 0.6 s"):
        run(setup, 1.0)
