"""
The ROS-free sensor model, each part against its definition.

Expected values are analytic: the lag's step response
``Ks (1 - exp(-t / taus))``, and for the explicit Runge-Kutta methods the
textbook fact that an s-stage method of order s <= 4 multiplies the free
response of ``x' = lambda x`` by the truncated exponential series
``R(z) = sum_{j <= s} z^j / j!`` per step, so with the input held the lag
gives ``Ks (1 - R(z)^k)`` exactly.  Statistics use bounds of several
standard errors for the sample sizes.
"""

import math

from dynsim_ros.params.spec import ParameterError
from dynsim_ros.sensors import SensorModel
import numpy as np
import pytest


def _run(model, inputs):
    """Return the model's output for each input in turn."""
    return [model.sample(x) for x in inputs]


def _step_response(model, samples):
    """Return the outputs for a unit step just after sample 0 (x(0) = 0)."""
    return np.array(_run(model, [0.0] + [1.0] * samples), dtype=float)


# -- lag and gain -------------------------------------------------------------

@pytest.mark.parametrize('gain, tau, period', [(1.0, 1.0, 0.1), (2.5, 0.3, 0.05),
                                               (-0.8, 2.0, 1.5), (1.0, 0.01, 0.5)])
def test_lag_zoh_is_exact_step_response(gain, tau, period):
    """With zoh the lag equals Ks (1 - exp(-t/taus)) at every sample time."""
    model = SensorModel(gain=gain, time_constant=tau, sample_time=period)
    y = _step_response(model, 60)
    t = period * np.arange(61)
    np.testing.assert_allclose(y, gain * (1.0 - np.exp(-t / tau)), rtol=0, atol=1e-12)


def test_default_integrator_is_zoh():
    """The lag's default integrator is the exact one for a held input."""
    assert SensorModel().params['integrator'] == 'zoh'


@pytest.mark.parametrize('name, stages', [('euler', 1), ('rk2_midpoint', 2),
                                          ('rk2_heun', 2), ('rk3_rt', 3), ('rk3', 3),
                                          ('rk4', 4)])
def test_lag_runge_kutta_matches_its_stability_function(name, stages):
    """Each explicit RK method gives Ks (1 - R(z)^k) with R the truncated exp series."""
    gain, tau, period = 1.7, 0.5, 0.2
    z = -period / tau
    r = sum(z ** j / math.factorial(j) for j in range(stages + 1))
    model = SensorModel(gain=gain, time_constant=tau, sample_time=period, integrator=name)
    y = _step_response(model, 40)
    k = np.arange(41)
    np.testing.assert_allclose(y, gain * (1.0 - r ** k), rtol=0, atol=1e-12)
    # ... and that is within the method's error of the exact response.
    exact = gain * (1.0 - np.exp(-k * period / tau))
    assert np.max(np.abs(y - exact)) < 2.0 * gain * abs(z) ** stages


@pytest.mark.parametrize('name, order', [('ab2', 2), ('ab3', 3), ('ab4', 4), ('rtam2', 2)])
def test_lag_multistep_within_its_error(name, order):
    """Multistep methods follow the analytic response within C (T/taus)^order."""
    gain, tau, period = 1.0, 1.0, 0.05
    model = SensorModel(gain=gain, time_constant=tau, sample_time=period, integrator=name)
    y = _step_response(model, 100)
    exact = gain * (1.0 - np.exp(-period * np.arange(101) / tau))
    error = np.max(np.abs(y - exact))
    assert error < (period / tau) ** order
    assert error > 0.0


def test_lag_starts_in_steady_state_at_first_sample():
    """A constant input gives Ks x from the first sample on: no start-up transient."""
    model = SensorModel(gain=2.0, time_constant=3.0, sample_time=0.1)
    np.testing.assert_allclose(_run(model, [1.5] * 20), 3.0, rtol=0, atol=1e-12)


def test_lag_from_nonzero_initial_value():
    """From steady state at x(0) = 2, a step to 5 approaches Ks 5 exponentially."""
    gain, tau, period = 0.5, 0.4, 0.1
    model = SensorModel(gain=gain, time_constant=tau, sample_time=period)
    y = np.array(_run(model, [2.0] + [5.0] * 30))
    t = period * np.arange(31)
    np.testing.assert_allclose(y, gain * (2.0 + 3.0 * (1.0 - np.exp(-t / tau))), atol=1e-12)


def test_no_lag_is_gain_times_input():
    """With time_constant 0 the output is Ks x at once."""
    model = SensorModel(gain=-3.0)
    assert _run(model, [0.0, 1.0, 2.5, -4.0]) == [0.0, -3.0, -7.5, 12.0]


def test_default_sensor_is_identity():
    """Every part at its default: the measurement is the true value."""
    values = [0.0, 1.25, -7.5e3, 1e-9, 3.0e12]
    assert _run(SensorModel(), values) == values


def test_reset_restarts_the_lag():
    """After reset the lag starts in steady state at the next sample again."""
    model = SensorModel(time_constant=1.0, sample_time=0.1)
    _run(model, [0.0, 1.0, 1.0])
    model.reset()
    assert model.samples == 0
    assert model.sample(4.0) == pytest.approx(4.0, abs=1e-12)


def test_runtime_time_constant_change_keeps_the_state():
    """A new time constant continues from the current lag output."""
    period = 0.1
    model = SensorModel(time_constant=1.0, sample_time=period)
    _run(model, [0.0] + [1.0] * 10)
    xs = model.lag_output
    assert xs == pytest.approx(1.0 - math.exp(-1.0), abs=1e-12)
    model.update(time_constant=0.5)
    y = _run(model, [1.0] * 5)
    expected = 1.0 - (1.0 - xs) * np.exp(-period * np.arange(1, 6) / 0.5)
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-12)
    model.update(time_constant=0.0)
    assert model.sample(2.0) == 2.0
    model.update(time_constant=2.0)
    assert model.sample(2.0) == pytest.approx(2.0, abs=1e-12)


# -- bias, noise, quantization, limits ----------------------------------------

def test_bias_is_added():
    """The bias is a constant offset (after the gain)."""
    model = SensorModel(gain=2.0, bias=-0.75)
    assert _run(model, [0.0, 1.0, -2.0]) == [-0.75, 1.25, -4.75]


def test_noise_statistics_with_a_seed():
    """Seeded noise has mean 0 and the given standard deviation within 5 standard errors."""
    n, sigma, x = 20000, 0.5, 3.0
    y = np.array(_run(SensorModel(noise_stddev=sigma, seed=42), [x] * n))
    error = y - x
    assert abs(error.mean()) < 5.0 * sigma / math.sqrt(n)
    assert abs(error.std(ddof=1) - sigma) < 5.0 * sigma / math.sqrt(2.0 * (n - 1))
    # Gaussian, not e.g. uniform: about 68.27 % within one sigma.
    inside = np.mean(np.abs(error) < sigma)
    assert abs(inside - 0.6827) < 5.0 * math.sqrt(0.6827 * 0.3173 / n)


def test_same_seed_same_sequence():
    """The same seed repeats the noise; another seed and reset behave as documented."""
    first = _run(SensorModel(noise_stddev=1.0, seed=7), [0.0] * 50)
    again = _run(SensorModel(noise_stddev=1.0, seed=7), [0.0] * 50)
    other = _run(SensorModel(noise_stddev=1.0, seed=8), [0.0] * 50)
    assert first == again
    assert first != other
    model = SensorModel(noise_stddev=1.0, seed=7)
    _run(model, [0.0] * 10)
    model.reset()
    assert _run(model, [0.0] * 50) == first


def test_negative_seed_is_nondeterministic():
    """A negative seed draws fresh entropy: two sensors differ."""
    a = _run(SensorModel(noise_stddev=1.0, seed=-1), [0.0] * 20)
    b = _run(SensorModel(noise_stddev=1.0, seed=-1), [0.0] * 20)
    assert a != b


def test_noise_scale_change_keeps_the_sequence():
    """Changing noise_stddev at run time scales the same random numbers."""
    base = _run(SensorModel(noise_stddev=1.0, seed=3), [0.0] * 20)
    model = SensorModel(noise_stddev=1.0, seed=3)
    y = _run(model, [0.0] * 10)
    model.update(noise_stddev=2.0)
    y += _run(model, [0.0] * 10)
    np.testing.assert_allclose(y[:10], base[:10], rtol=0, atol=0)
    np.testing.assert_allclose(y[10:], 2.0 * np.array(base[10:]), rtol=1e-15)


def test_quantization_rounds_to_nearest_multiple():
    """Values go to the nearest multiple of the step; halfway goes up."""
    model = SensorModel(quantization=0.25)
    got = _run(model, [0.1, 0.13, -0.13, 0.125, -0.125, 1.0, 2.37, -2.37])
    assert got == [0.0, 0.25, -0.25, 0.25, 0.0, 1.0, 2.25, -2.25]
    coarse = SensorModel(quantization=0.1)
    assert coarse.sample(0.349) == pytest.approx(0.3, abs=1e-15)
    assert coarse.sample(0.351) == pytest.approx(0.4, abs=1e-15)


def test_limits_clip():
    """The measurement is clipped to [min_value, max_value]."""
    model = SensorModel(min_value=-1.0, max_value=2.0)
    assert _run(model, [-5.0, -1.0, 0.5, 2.0, 7.0]) == [-1.0, -1.0, 0.5, 2.0, 2.0]


def test_default_has_no_limits():
    """The defaults leave any realistic value alone."""
    model = SensorModel()
    assert _run(model, [-1e200, 1e200]) == [-1e200, 1e200]


def test_order_gain_bias_quantization_limits():
    """Gain, then bias, then quantization, then limits (as documented)."""
    model = SensorModel(gain=2.0, bias=0.2, quantization=0.5, max_value=2.6)
    # 2 * 0.45 + 0.2 = 1.1 -> 1.0 (gain before bias, bias before quantization)
    assert model.sample(0.45) == 1.0
    # 2 * 1.3 + 0.2 = 2.8 -> 3.0 -> limited to 2.6 (limits after quantization)
    assert model.sample(1.3) == 2.6


def test_order_lag_before_bias():
    """The bias is added after the lag and gain: it is neither lagged nor scaled."""
    model = SensorModel(gain=2.0, time_constant=1.0, bias=0.5, sample_time=0.1)
    y = _step_response(model, 10)
    t = 0.1 * np.arange(11)
    np.testing.assert_allclose(y, 2.0 * (1.0 - np.exp(-t)) + 0.5, atol=1e-12)


def test_order_noise_before_quantization():
    """
    Noise is added before quantization: every measurement is a multiple of the step.

    (Bias and noise are both added, so their order has no observable effect.)
    """
    step = 0.25
    y = np.array(_run(SensorModel(noise_stddev=0.3, quantization=step, bias=0.1, seed=3),
                      [0.3] * 200))
    assert len(set(y)) >= 4  # the noise shows
    np.testing.assert_array_equal(y / step, np.round(y / step))


def test_order_limits_before_delay():
    """The limits act when the measurement is made, before it enters the delay line."""
    model = SensorModel(sample_time=0.1, delay=0.2, max_value=10.0)
    got = _run(model, [5.0, 5.0, 5.0])
    model.update(max_value=1.0)
    got += _run(model, [5.0, 5.0, 5.0])
    # the two measurements in the line were made under the old limit
    assert got == [None, None, 5.0, 5.0, 5.0, 1.0]


def test_order_delay_before_dropout():
    """Dropout acts on what would be reported: after the delay line, not before."""
    almost_surely = 1.0 - 1e-12
    model = SensorModel(sample_time=0.1, delay=0.2, seed=0)
    assert _run(model, [1.0, 2.0, 3.0, 4.0]) == [None, None, 1.0, 2.0]
    model.update(dropout_probability=almost_surely)
    assert model.sample(5.0) is None  # the measurement 3.0, made before the change, is lost
    assert model.dropped == 1
    filling = SensorModel(sample_time=0.1, delay=0.2, seed=0,
                          dropout_probability=almost_surely)
    assert _run(filling, [1.0, 2.0]) == [None, None]
    assert filling.dropped == 0  # nothing was due yet, so nothing was lost
    assert _run(filling, [3.0, 4.0]) == [None, None] and filling.dropped == 2


# -- delay and dropout --------------------------------------------------------

@pytest.mark.parametrize('delay, period, k', [(0.3, 0.1, 3), (0.0, 0.1, 0),
                                              (2.0, 0.5, 4), (0.015, 0.005, 3)])
def test_delay_shifts_by_whole_samples(delay, period, k):
    """The output equals the input shifted by exactly k samples; None while filling."""
    rng = np.random.default_rng(1)
    x = list(rng.normal(size=30))
    model = SensorModel(delay=delay, sample_time=period)
    assert model.delay_in_samples == k
    y = _run(model, x)
    assert y[:k] == [None] * k
    assert y[k:] == x[:len(x) - k]
    assert model.dropped == 0


def test_delay_with_lag_delays_the_lag_output():
    """Delay acts after the lag: the step response appears k samples late."""
    model = SensorModel(time_constant=1.0, sample_time=0.1, delay=0.2)
    y = _run(model, [0.0] + [1.0] * 20)
    assert y[:2] == [None, None]
    t = 0.1 * np.arange(19)
    np.testing.assert_allclose(y[2:], 1.0 - np.exp(-t), atol=1e-12)


def test_dropout_rate_within_binomial_bounds():
    """Dropped samples occur at the given rate; the rest pass unchanged."""
    n, p = 10000, 0.3
    model = SensorModel(dropout_probability=p, seed=5)
    x = list(np.arange(n, dtype=float))
    y = _run(model, x)
    lost = sum(v is None for v in y)
    assert abs(lost - n * p) < 5.0 * math.sqrt(n * p * (1.0 - p))
    assert model.dropped == lost
    assert all(v == xi for v, xi in zip(y, x) if v is not None)


def test_dropout_does_not_change_the_noise():
    """Dropout has its own random stream: the noise of kept samples is unchanged."""
    clean = _run(SensorModel(noise_stddev=1.0, seed=11), [0.0] * 200)
    lossy = _run(SensorModel(noise_stddev=1.0, seed=11, dropout_probability=0.5), [0.0] * 200)
    assert any(v is None for v in lossy)
    assert all(v == c for v, c in zip(lossy, clean) if v is not None)


# -- validation -----------------------------------------------------------------

@pytest.mark.parametrize('values, name, allowed', [
    ({'noise_stddev': -1.0}, 'noise_stddev', '>= 0'),
    ({'dropout_probability': 1.0}, 'dropout_probability', '< 1'),
    ({'sample_time': 0.0}, 'sample_time', '> 0'),
    ({'time_constant': -0.1}, 'time_constant', '>= 0'),
    ({'quantization': -0.5}, 'quantization', '>= 0'),
    ({'integrator': 'bogus'}, 'integrator', "'zoh'"),
    ({'seed': 1.5}, 'seed', 'an integer'),
    ({'bias': float('nan')}, 'bias', 'a finite number'),
    ({'delay': 0.25, 'sample_time': 0.1}, 'delay', 'a whole multiple of sample_time'),
    ({'min_value': 3.0, 'max_value': 1.0}, 'max_value', '> min_value (3)'),
    ({'integrator': 'euler', 'time_constant': 0.01, 'sample_time': 0.1}, 'integrator',
     'stable on the sensor lag'),
    ({'colour': 'red'}, 'colour', 'unknown parameter; known:'),
])
def test_validation_messages(values, name, allowed):
    """Each bad value is refused with its name, the value and what is allowed."""
    with pytest.raises(ParameterError) as info:
        SensorModel(**values)
    message = str(info.value)
    assert info.value.name == name
    assert f"'{name}'" in message
    assert repr(values[name]) in message
    assert allowed in message


@pytest.mark.parametrize('name, limit', [('euler', 2.0), ('rk2_heun', 2.0), ('rk4', 2.7853)])
def test_explicit_lag_stability_limit(name, limit):
    """An explicit method is accepted just inside its real-axis limit, refused just outside."""
    # Real-axis stability limits of T / taus: 2 for RK-1 and RK-2, about 2.7853 for RK-4.
    tau = 0.1
    model = SensorModel(integrator=name, time_constant=tau, sample_time=0.98 * limit * tau)
    assert model.sample(1.0) == pytest.approx(1.0, abs=1e-12)
    with pytest.raises(ParameterError, match='stable only for sample_time'):
        SensorModel(integrator=name, time_constant=tau, sample_time=1.02 * limit * tau)


def test_update_refuses_read_only_and_bad_values():
    """Run-time changes of sample_time, seed or delay, or bad values, change nothing."""
    model = SensorModel(noise_stddev=0.1, seed=1)
    before = dict(model.params)
    for values in ({'sample_time': 0.2}, {'seed': 2}, {'delay': 0.1},
                   {'noise_stddev': -1.0}, {'max_value': -1e301}):
        with pytest.raises(ParameterError) as info:
            model.update(**values)
        assert next(iter(values)) in str(info.value) or 'max_value' in str(info.value)
        assert model.params == before
    model.update(seed=1, bias=0.5)
    assert model.params['bias'] == 0.5


def test_nonfinite_input_is_refused():
    """A NaN or infinite true value raises and leaves the sensor unchanged."""
    model = SensorModel(delay=0.1)
    for bad in (float('nan'), float('inf'), -float('inf')):
        with pytest.raises(ValueError, match='not a finite number'):
            model.sample(bad)
    assert model.samples == 0
    assert _run(model, [1.0, 2.0]) == [None, 1.0]
