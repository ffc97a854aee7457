"""
The fault modules' smaller promises, ROS-free: found by mutation testing (doc/testing.md).

Each test kills mutants of ``dynsim_ros.faults`` that the other fast tests let
live: the parameter table of doc/plant.md, the status text, the first sample of
a fault without history, a reset, the fault noise's own stream.
"""

from dynsim_ros.faults.actuator import (
    actuator_parameters, ActuatorFault, ActuatorFaults, check_settings)
from dynsim_ros.params.spec import ParameterError
from dynsim_ros.sensors import SensorModel
import numpy as np
import pytest


def test_actuator_parameters_are_the_table_of_the_plant_page():
    """Defaults, units and bounds of ``<input>.fault*`` (doc/plant.md)."""
    specs = {p.name: p for p in actuator_parameters('inflow', 'm^3/s', 0.0, 10.0)}
    assert list(specs) == ['inflow.fault', 'inflow.fault_low', 'inflow.fault_high',
                           'inflow.fault_rate', 'inflow.fault_width',
                           'inflow.fault_effectiveness']
    defaults = {n: p.default for n, p in specs.items()}
    assert defaults == {'inflow.fault': 'none', 'inflow.fault_low': 0.0,
                        'inflow.fault_high': 10.0, 'inflow.fault_rate': 1.0,
                        'inflow.fault_width': 0.0, 'inflow.fault_effectiveness': 0.5}
    units = {n: p.unit for n, p in specs.items()}
    assert units == {'inflow.fault': '', 'inflow.fault_low': 'm^3/s',
                     'inflow.fault_high': 'm^3/s', 'inflow.fault_rate': 'm^3/s/s',
                     'inflow.fault_width': 'm^3/s', 'inflow.fault_effectiveness': ''}
    bounds = {n: (p.minimum, p.maximum) for n, p in specs.items()}
    assert bounds['inflow.fault_rate'] == (0.0, None)
    assert bounds['inflow.fault_width'] == (0.0, None)
    assert bounds['inflow.fault_effectiveness'] == (0.0, 1.0)
    assert all(p.description and 'inflow' in p.description for p in specs.values())
    # A unitless input's rate is per second.
    rate = {p.name: p for p in actuator_parameters('u', '', -1.0, 1.0)}['u.fault_rate']
    assert rate.unit == '1/s'


def test_saturation_may_clip_to_one_value_and_names_the_high_end():
    """``fault_low == fault_high`` is allowed; ``low > high`` names ``fault_high``'s value."""
    check_settings('u', 'saturation', {'low': 1.0, 'high': 1.0})
    with pytest.raises(ParameterError) as info:
        check_settings('u', 'saturation', {'low': 2.0, 'high': 1.0})
    assert (info.value.name, info.value.value) == ('u.fault_high', 1.0)
    faults = ActuatorFaults(['u'])
    values = {'u.fault': 'saturation', 'u.fault_low': 2.0, 'u.fault_high': 1.0,
              'u.fault_rate': 1.0, 'u.fault_width': 0.0, 'u.fault_effectiveness': 0.5}
    with pytest.raises(ParameterError, match='u.fault_high'):
        faults.check(values)


def test_describe_names_the_kind_its_setting_and_since():
    """The status text of each kind, e.g. ``stuck since t = 12.5 s`` (doc/plant.md)."""
    settings = {'low': -1.0, 'high': 2.0, 'rate': 0.5, 'width': 0.25, 'effectiveness': 0.4}
    expected = {'stuck': 'stuck since t = 12.5 s',
                'saturation': 'saturation [-1, 2] since t = 12.5 s',
                'rate_limit': 'rate_limit 0.5/s since t = 12.5 s',
                'deadband': 'deadband width 0.25 since t = 12.5 s',
                'loss': 'loss effectiveness 0.4 since t = 12.5 s'}
    for kind, text in expected.items():
        fault = ActuatorFault('u')
        fault.start(kind, settings, 12.5)
        assert fault.describe() == text and fault.since == 12.5
        fault.start('none', settings, 13.0)
        assert fault.describe() == 'none' and fault.since is None and not fault.active


def test_a_rate_limit_without_history_starts_at_the_first_sample():
    """No value before the fault: the first sample passes, then at most ``rate dt``."""
    fault = ActuatorFault('u')
    fault.start('rate_limit', {'low': -9.0, 'high': 9.0, 'rate': 2.0, 'width': 0.0,
                               'effectiveness': 0.5}, 0.0)
    assert fault.apply(0.0, 0.0) == 0.0
    # 2 per second towards 10: 2 at t = 1, 4 at t = 2 (the value 2 equals the time 2).
    assert [fault.apply(10.0, t) for t in (1.0, 2.0, 2.0, 3.0)] == [2.0, 4.0, 4.0, 6.0]


def test_reset_forgets_the_held_value_not_the_fault():
    """After ``reset`` a stuck actuator holds the next sample; the kind stays."""
    faults = ActuatorFaults(['u'])
    faults([1.0], 0)
    values = {'u.fault': 'stuck', 'u.fault_low': -9.0, 'u.fault_high': 9.0,
              'u.fault_rate': 1.0, 'u.fault_width': 0.0, 'u.fault_effectiveness': 0.5}
    changed = faults.configure(values, 2.0)
    assert [(f.name, before, f.kind, f.since) for f, before in changed] == [
        ('u', 'none', 'stuck', 2.0)]
    assert faults.configure(values, 3.0) == []            # no change of kind
    assert faults([5.0], 3_000_000_000).tolist() == [1.0]
    faults.reset()
    assert faults([5.0], 4_000_000_000).tolist() == [5.0]
    assert faults([6.0], 5_000_000_000).tolist() == [5.0]
    assert [f.name for f in faults.active()] == ['u']


def test_actuator_faults_take_clock_time_in_nanoseconds():
    """``faults(u, t_ns)``: a rate limit of 1/s moves 0.5 over 500 000 000 ns."""
    faults = ActuatorFaults(['u'])
    faults([0.0], 1_000_000_000)
    faults.configure({'u.fault': 'rate_limit', 'u.fault_low': -9.0, 'u.fault_high': 9.0,
                      'u.fault_rate': 1.0, 'u.fault_width': 0.0,
                      'u.fault_effectiveness': 0.5}, 1.0)
    assert faults([3.0], 1_500_000_000).tolist() == [0.5]


def test_a_stuck_sensor_without_history_holds_its_first_sample():
    """``stuck`` from the start: the first measurement, held; the count starts at 0."""
    sensor = SensorModel(sample_time=0.1, seed=1, fault='stuck')
    assert [sensor.sample(x) for x in (1.0, 2.0, 3.0)] == [1.0, 1.0, 1.0]
    clean = SensorModel(sample_time=0.1, seed=1)
    clean.sample(1.0)
    assert clean.fault.samples == 0                       # ``none`` counts nothing


def test_the_noise_fault_adds_stddev_times_its_own_normal_stream():
    """``y + fault_noise_stddev * n(k)``, ``n`` the third stream spawned from ``seed``."""
    sensor = SensorModel(sample_time=0.1, seed=5, fault='noise', fault_noise_stddev=0.1)
    got = [sensor.sample(1.0) for _ in range(4)]
    stream = np.random.default_rng(np.random.SeedSequence(5).spawn(3)[2])
    expected = [1.0 + 0.1 * stream.standard_normal() for _ in range(4)]
    assert got == pytest.approx(expected, rel=1e-12)
