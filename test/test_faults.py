"""Each actuator and sensor fault's equation, ROS-free, with values worked by hand."""

import math

from dynsim_ros.faults.actuator import actuator_parameters, ActuatorFault, fault_settings
from dynsim_ros.params.spec import ParameterError, validate_all
from dynsim_ros.sensors import SensorModel
import pytest

SETTINGS = {'low': -1.0, 'high': 2.0, 'rate': 0.5, 'width': 0.25, 'effectiveness': 0.4}


def faulted(kind, samples, settings=SETTINGS, before=(0.0, 3.0), start=1.0):
    """Return the outputs of a fault started at ``start`` for ``(t, u)`` samples after it."""
    fault = ActuatorFault('u')
    fault.apply(before[1], before[0])           # the actuator's value before the fault
    fault.start(kind, settings, start)
    return [fault.apply(u, t) for t, u in samples]


SAMPLES = [(1.0, 1.0), (1.5, -3.0), (2.0, 0.1), (3.0, 5.0)]


def test_none_passes_the_sample():
    """``none``: y = u."""
    assert faulted('none', SAMPLES) == [1.0, -3.0, 0.1, 5.0]


def test_stuck_holds_the_value_at_the_start():
    """``stuck``: the value before the fault (3.0), whatever comes."""
    assert faulted('stuck', SAMPLES) == [3.0] * 4


def test_stuck_without_history_holds_the_first_sample():
    """No value yet when the fault began: the first sample after it is held."""
    fault = ActuatorFault('u')
    fault.start('stuck', SETTINGS, 0.0)
    assert [fault.apply(u, t) for t, u in SAMPLES] == [1.0] * 4


def test_saturation_clips_to_low_high():
    """``saturation``: clip(u, -1, 2)."""
    assert faulted('saturation', SAMPLES) == [1.0, -1.0, 0.1, 2.0]


def test_rate_limit_moves_at_most_rate_dt_from_the_value_at_the_start():
    """``rate_limit`` 0.5/s from 3.0 at t = 0 (the last call)."""
    # t = 1: dt 1, 3 -> 1 limited to 2.5; t = 1.5: towards -3 by 0.25 -> 2.25;
    # t = 2: towards 0.1 by 0.25 -> 2.0; t = 3: towards 5 by 0.5 -> 2.5.
    assert faulted('rate_limit', SAMPLES) == pytest.approx([2.5, 2.25, 2.0, 2.5])


def test_rate_limit_same_instant_twice_gives_the_same_value():
    """A frame asked twice for its input (a retry) sees one value."""
    fault = ActuatorFault('u')
    fault.apply(0.0, 0.0)
    fault.start('rate_limit', SETTINGS, 0.0)
    assert fault.apply(10.0, 1.0) == 0.5 and fault.apply(10.0, 1.0) == 0.5
    assert fault.apply(10.0, 2.0) == 1.0


def test_deadband_zero_inside_shifted_outside():
    """``deadband`` width 0.25: |u| <= 0.25 gives 0, else u - 0.25 sign(u)."""
    samples = [(1.0, 0.2), (1.1, -0.25), (1.2, 1.0), (1.3, -3.0)]
    assert faulted('deadband', samples) == pytest.approx([0.0, 0.0, 0.75, -2.75])


def test_loss_scales_by_effectiveness():
    """``loss`` 0.4: y = 0.4 u."""
    assert faulted('loss', SAMPLES) == pytest.approx([0.4, -1.2, 0.04, 2.0])


def test_changing_only_settings_keeps_the_start():
    """A new rate keeps the fault's start time and its state."""
    fault = ActuatorFault('u')
    fault.start('stuck', SETTINGS, 2.0)
    fault.apply(1.0, 2.0)
    fault.start('stuck', {**SETTINGS, 'rate': 9.0}, 5.0)
    assert fault.since == 2.0 and fault.apply(7.0, 6.0) == 1.0
    assert fault.describe() == 'stuck since t = 2 s'
    fault.start('none', SETTINGS, 7.0)
    assert not fault.active and fault.describe() == 'none' and fault.apply(7.0, 8.0) == 7.0


def test_saturation_with_low_above_high_is_refused():
    """fault_low > fault_high names both parameters."""
    fault = ActuatorFault('force')
    with pytest.raises(ParameterError, match='force.fault_high.*force.fault_low'):
        fault.start('saturation', {**SETTINGS, 'low': 3.0}, 0.0)
    assert fault.kind == 'none'


def test_actuator_parameters_default_to_the_input_range():
    """``<input>.fault_low/high`` default to the input's range; kind must be a known one."""
    specs = actuator_parameters('inflow', 'm^3/s', 0.0, 10.0)
    values = validate_all(specs, {'inflow.fault': 'loss'})
    kind, settings = fault_settings('inflow', values)
    assert kind == 'loss' and settings['low'] == 0.0 and settings['high'] == 10.0
    with pytest.raises(ParameterError, match="'inflow.fault'.*'stuck'"):
        validate_all(specs, {'inflow.fault': 'broken'})
    with pytest.raises(ParameterError, match='inflow.fault_effectiveness'):
        validate_all(specs, {'inflow.fault_effectiveness': 1.5})


# ----------------------------------------------------------------- sensor faults

T = 0.1
INPUTS = [1.0, 2.0, 3.0, 4.0, 5.0]


def sensor_run(fault, before=2, **params):
    """Return a plain sensor's outputs: ``before`` samples clean, then ``fault``."""
    sensor = SensorModel(sample_time=T, seed=1, **params)
    out = [sensor.sample(x) for x in INPUTS[:before]]
    sensor.update(fault=fault)
    return out + [sensor.sample(x) for x in INPUTS[before:]], sensor


def test_sensor_stuck_holds_the_last_measurement():
    """``stuck``: 2.0 (the last before the fault) from then on."""
    assert sensor_run('stuck')[0] == [1.0, 2.0, 2.0, 2.0, 2.0]


def test_sensor_offset_adds_a_constant():
    """``offset`` 0.5."""
    assert sensor_run('offset', fault_offset=0.5)[0] == [1.0, 2.0, 3.5, 4.5, 5.5]


def test_sensor_drift_adds_a_ramp_from_zero():
    """``drift`` 2/s: + 2 k T with k = 0, 1, 2 from the first faulted sample."""
    out = sensor_run('drift', fault_drift_rate=2.0)[0]
    assert out == pytest.approx([1.0, 2.0, 3.0, 4.2, 5.4])


def test_sensor_gain_scales():
    """``gain`` 1.5."""
    assert sensor_run('gain', fault_gain=1.5)[0] == pytest.approx([1.0, 2.0, 4.5, 6.0, 7.5])


def test_sensor_noise_is_seeded_and_leaves_the_own_noise_alone():
    """``noise``: the same seed gives the same extra noise; sd 0 gives the clean value."""
    noisy, _ = sensor_run('noise', fault_noise_stddev=0.1)
    again, _ = sensor_run('noise', fault_noise_stddev=0.1)
    silent, _ = sensor_run('noise', fault_noise_stddev=0.0)
    assert noisy == again and silent == INPUTS
    assert noisy[:2] == [1.0, 2.0] and all(a != b for a, b in zip(noisy[2:], INPUTS[2:]))
    assert all(abs(a - b) < 0.6 for a, b in zip(noisy, INPUTS))
    own, _ = sensor_run('none', noise_stddev=0.01)
    own_faulted, _ = sensor_run('noise', noise_stddev=0.01, fault_noise_stddev=0.0)
    assert own == own_faulted


def test_sensor_dropout_reports_nothing_and_counts():
    """``dropout``: None from the fault on, counted apart from random dropout."""
    out, sensor = sensor_run('dropout')
    assert out == [1.0, 2.0, None, None, None]
    assert sensor.fault.suppressed == 3 and sensor.dropped == 0


def test_sensor_spike_is_one_sample():
    """``spike`` 10: only the first faulted sample."""
    assert sensor_run('spike', fault_spike=10.0)[0] == [1.0, 2.0, 13.0, 4.0, 5.0]


def test_sensor_fault_none_restores_and_reset_restarts():
    """Back to ``none`` gives the clean value; after reset a drift starts from 0 again."""
    sensor = SensorModel(sample_time=T, seed=1, fault='drift', fault_drift_rate=1.0)
    assert [sensor.sample(1.0) for _ in range(3)] == pytest.approx([1.0, 1.1, 1.2])
    sensor.reset()
    assert sensor.sample(1.0) == 1.0
    sensor.update(fault='none')
    assert sensor.sample(1.0) == 1.0


def test_sensor_fault_parameters_are_checked():
    """An unknown fault names the allowed ones; a negative noise is refused."""
    with pytest.raises(ParameterError, match="'fault'.*'drift'"):
        SensorModel(fault='frozen')
    with pytest.raises(ParameterError, match='fault_noise_stddev'):
        SensorModel(fault_noise_stddev=-1.0)
    assert math.isclose(SensorModel(fault='gain', fault_gain=2.0).sample(1.5), 3.0)
