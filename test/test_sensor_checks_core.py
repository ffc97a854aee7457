"""
The sensor's checks, counters and lag model found unpinned by mutation testing, ROS-free.

The expected values are worked out by hand in the comments from the module
docstring of dynsim_ros.sensors.sensor_model (explicit Euler on the lag:
``xs += T (Ks x - xs) / taus``; ZOH: ``xs += (Ks x - xs) (1 - exp(-T / taus))``);
the messages are the ParameterError's text written out.
"""

import math

from dynsim_ros.params.spec import ParameterError
from dynsim_ros.sensors.sensor_model import SensorLag, SensorModel
import numpy as np
import pytest


def _refused(call, **values):
    """Return the message of the ParameterError that ``call(**values)`` raises."""
    with pytest.raises(ParameterError) as err:
        call(**values)
    return str(err.value)


def _message(name, value, allowed):
    """Return a ParameterError's message, written out."""
    return f"parameter '{name}' = {value!r} is not allowed: {allowed}"


# --- the lag as a model --------------------------------------------------------------------


def test_the_lag_model_is_ks_over_taus_s_plus_one():
    lag = SensorLag(gain=2.0, time_constant=0.5)
    # xs' = (2 x - xs) / 0.5 at x = 3, xs = 1: (6 - 1) / 0.5 = 10.
    assert list(lag.f(0.0, np.array([1.0]), np.array([3.0]))) == [10.0]
    assert list(lag.g(0.0, np.array([1.5]), np.array([3.0]))) == [1.5]
    assert list(lag.initial_state()) == [0.0]
    a, b, c, d = lag.matrices()
    assert (a.tolist(), b.tolist(), c.tolist(), d.tolist()) == (
        [[-2.0]], [[4.0]], [[1.0]], [[0.0]])


def test_an_explicit_integrator_steps_the_lag_equation():
    sensor = SensorModel(sample_time=0.1, time_constant=0.5, gain=2.0, integrator='euler')
    assert sensor.sample(0.0) == 0.0
    # 0 + 0.1 (2 * 2 - 0) / 0.5 = 0.8.
    assert sensor.sample(2.0) == pytest.approx(0.8)


def test_a_new_integrator_alone_replaces_the_old_one():
    sensor = SensorModel(sample_time=0.1, time_constant=0.5)
    sensor.sample(0.0)
    sensor.update(integrator='euler')
    # 0 + 0.1 (1 - 0) / 0.5 = 0.2 (zoh would give 1 - exp(-0.2) = 0.181).
    assert sensor.sample(1.0) == pytest.approx(0.2)


def test_gain_time_constant_and_integrator_changed_at_once_all_take_effect():
    sensor = SensorModel(sample_time=0.1, time_constant=1.0)
    sensor.sample(0.0)
    sensor.update(gain=2.0, time_constant=0.5, integrator='euler')
    # 0 + 0.1 (2 * 1 - 0) / 0.5 = 0.4.
    assert sensor.sample(1.0) == pytest.approx(0.4)
    sensor.update(integrator='zoh')
    # 0.4 + (2 - 0.4) (1 - exp(-0.2)).
    assert sensor.sample(1.0) == pytest.approx(0.4 + 1.6 * (1.0 - math.exp(-0.2)))


def test_without_a_lag_any_integrator_is_accepted():
    sensor = SensorModel(sample_time=1.0, time_constant=0.0, integrator='ab4')
    assert sensor.sample(3.0) == 3.0


# --- checks and their messages -------------------------------------------------------------


def test_the_range_must_not_be_empty():
    assert _refused(SensorModel, min_value=1.0, max_value=1.0) == _message(
        'max_value', 1.0, 'a number > min_value (1)')


def test_a_fractional_delay_names_the_two_nearest_delays():
    assert _refused(SensorModel, sample_time=0.1, delay=0.25) == _message(
        'delay', 0.25, 'a whole multiple of sample_time (0.1 s), e.g. 0.2 or 0.3 [s]')


def test_an_unstable_integrator_names_its_limit():
    assert _refused(SensorModel, sample_time=0.5, time_constant=0.1,
                    integrator='euler') == _message(
        'integrator', 'euler',
        "a method stable on the sensor lag: 'euler' diverges with sample_time 0.5 s and "
        'time_constant 0.1 s; it is stable only for sample_time <= 2 time_constant (here '
        '0.2 s); use zoh, a smaller sample_time or a larger time_constant')


def test_a_read_only_parameter_cannot_change_at_run_time():
    sensor = SensorModel(seed=3)
    assert _refused(sensor.update, seed=4) == _message(
        'seed', 4, 'read-only at run time (fixed at start)')
    sensor.update(seed=3, bias=1.0)
    assert sensor.params['bias'] == 1.0


# --- the counters --------------------------------------------------------------------------


def test_samples_count_every_call_until_reset():
    sensor = SensorModel(delay=0.2)
    assert [sensor.sample(1.0) for _ in range(3)] == [None, None, 1.0]
    assert (sensor.samples, sensor.dropped) == (3, 0)
    sensor.reset()
    assert sensor.samples == 0
    sensor.sample(1.0)
    assert sensor.samples == 1
