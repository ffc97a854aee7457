"""
A scenario's fault schedule (dynsim_ros.loop.scenario.fault_schedule), without ROS.

Every expected value and message is written out by hand from the module's
docstrings and doc/loop.md: the keys ``faults.<label>.<key>``, the errors
naming ``dynsim_loop.faults.<label>.<key>``, and each fault's effect on a
hand-made trace whose times and values are exact binary fractions.
"""

import dataclasses
import math

from dynsim_ros.loop.judging.evaluation import evaluate
from dynsim_ros.loop.judging.traces import Series, Trace
from dynsim_ros.loop.scenario import load_scenario
from dynsim_ros.loop.scenario.fault_schedule import effects, parse, ScheduledFault
from dynsim_ros.params.spec import ParameterError
import pytest

INPUTS = ('valve', 'pump')


def _refused(settings, command_input='valve'):
    """Return the message of the ParameterError that ``parse`` raises."""
    with pytest.raises(ParameterError) as err:
        parse(settings, INPUTS, command_input)
    return str(err.value)


def _message(name, value, allowed):
    """Return a ParameterError's message, written out."""
    return f"parameter '{name}' = {value!r} is not allowed: {allowed}"


# --- parse: accepted schedules -------------------------------------------------------------


def test_a_sensor_and_two_plant_faults_come_in_start_then_label_order():
    faults = parse({
        'duration': 5.0, 'command_input': 'valve',          # not faults: ignored
        'faults.zeta.node': 'plant', 'faults.zeta.fault': 'stuck', 'faults.zeta.start': 1,
        'faults.alpha.node': 'plant', 'faults.alpha.input': 'pump',
        'faults.alpha.fault': 'rate_limit', 'faults.alpha.start': 1.0,
        'faults.alpha.end': 2.5, 'faults.alpha.params.fault_rate': 0.25,
        'faults.mid.node': 'sensor', 'faults.mid.fault': 'offset', 'faults.mid.start': 0.5,
        'faults.mid.end': None, 'faults.mid.params.fault_offset': 2,
    }, INPUTS, 'valve')
    assert [f.label for f in faults] == ['mid', 'alpha', 'zeta']
    mid, alpha, zeta = faults
    assert mid == ScheduledFault('mid', 'sensor', 'offset', 0.5, None,
                                 {'fault': 'offset', 'fault_offset': 2.0}, {'fault': 'none'}, '')
    assert type(mid.parameters['fault_offset']) is float
    assert alpha == ScheduledFault('alpha', 'plant', 'rate_limit', 1.0, 2.5,
                                   {'pump.fault': 'rate_limit', 'pump.fault_rate': 0.25},
                                   {'pump.fault': 'none'}, 'pump')
    # Without an input a plant fault takes the command input; an int start is a float.
    assert zeta == ScheduledFault('zeta', 'plant', 'stuck', 1.0, None,
                                  {'valve.fault': 'stuck'}, {'valve.fault': 'none'}, 'valve')
    assert type(zeta.start) is float


def test_no_fault_keys_is_an_empty_schedule_and_start_zero_is_allowed():
    assert parse({'duration': 3.0}, INPUTS, 'valve') == ()
    (only,) = parse({'faults.a.node': 'sensor', 'faults.a.fault': 'stuck',
                     'faults.a.start': 0.0, 'faults.a.end': 0.125}, INPUTS, 'valve')
    assert (only.start, only.end, only.input_name) == (0.0, 0.125, '')


def test_every_plant_fault_parameter_is_accepted_under_its_input():
    (f,) = parse({'faults.s.node': 'plant', 'faults.s.fault': 'saturation',
                  'faults.s.start': 0.0, 'faults.s.params.fault_low': -1,
                  'faults.s.params.fault_high': 1.5, 'faults.s.params.fault_width': 0.5,
                  'faults.s.params.fault_effectiveness': 0.75}, INPUTS, 'pump')
    assert f.parameters == {'pump.fault': 'saturation', 'pump.fault_low': -1.0,
                            'pump.fault_high': 1.5, 'pump.fault_width': 0.5,
                            'pump.fault_effectiveness': 0.75}


def test_describe_names_the_node_the_kind_and_the_times():
    plant = ScheduledFault('a', 'plant', 'stuck', 1.0, 3.5, input_name='valve')
    sensor = ScheduledFault('b', 'sensor', 'drift', 0.25)
    assert plant.describe() == 'plant valve stuck from 1 s to 3.5 s after the step'
    assert sensor.describe() == 'sensor drift from 0.25 s to the end after the step'


# --- parse: refused schedules, each with its key, value and what is allowed ----------------

KEYS = 'one of node, input, fault, params.<name>, start, end'


@pytest.mark.parametrize('key, value, name, allowed', [
    ('faults.a', 1, 'dynsim_loop.faults.a',
     'faults.<label>.<key> with key one of node, input, fault, params, start, end'),
    ('faults.a.stop', 1.0, 'dynsim_loop.faults.a.stop', KEYS),
    ('faults.a.params', 1.0, 'dynsim_loop.faults.a.params', KEYS),
    ('faults.a.node.x', 'plant', 'dynsim_loop.faults.a.node.x', KEYS),
])
def test_a_malformed_key_is_refused(key, value, name, allowed):
    assert _refused({key: value}) == _message(name, value, allowed)


def _sensor(**keys):
    """Return the settings of one sensor fault ``f`` (stuck from 1 s), with ``keys``."""
    base = {'node': 'sensor', 'fault': 'stuck', 'start': 1.0}
    base.update(keys)
    return {f'faults.f.{k}': v for k, v in base.items() if v is not Ellipsis}


def _plant(**keys):
    """Return the settings of one plant fault ``f`` (stuck from 1 s), with ``keys``."""
    return _sensor(node='plant', **keys)


SENSOR_KINDS = 'one of stuck, offset, drift, gain, noise, dropout, spike'
PLANT_KINDS = 'one of stuck, saturation, rate_limit, deadband, loss'
TIME = 'a finite number >= 0 [s after the step]'


@pytest.mark.parametrize('settings, key, value, allowed', [
    (_sensor(node=...), 'node', None, 'one of plant, sensor'),
    (_sensor(node='clock'), 'node', 'clock', 'one of plant, sensor'),
    (_sensor(fault=...), 'fault', None, 'a fault kind (the key is missing)'),
    (_sensor(start=...), 'start', None, 'a time [s after the step] (the key is missing)'),
    (_sensor(start=True), 'start', True, TIME),
    (_sensor(start='1'), 'start', '1', TIME),
    (_sensor(start=math.nan), 'start', math.nan, TIME),
    (_sensor(start=math.inf), 'start', math.inf, TIME),
    (_sensor(start=-0.5), 'start', -0.5, TIME),
    (_sensor(end=-1.0), 'end', -1.0, TIME),
    (_sensor(end=1.0), 'end', 1.0, 'a time after start (1 s)'),
    (_sensor(end=0.5), 'end', 0.5, 'a time after start (1 s)'),
    (_sensor(input='valve'), 'input', 'valve', 'no input for a sensor fault'),
    (_sensor(fault='none'), 'fault', 'none', SENSOR_KINDS),
    (_sensor(fault='loss'), 'fault', 'loss', SENSOR_KINDS),
    (_sensor(**{'params.fault': 'gain'}), 'params.fault', 'gain',
     'one of fault_offset, fault_drift_rate, fault_gain, fault_noise_stddev, fault_spike'),
    (_sensor(**{'params.fault_low': 0.0}), 'params.fault_low', 0.0,
     'one of fault_offset, fault_drift_rate, fault_gain, fault_noise_stddev, fault_spike'),
    (_sensor(**{'params.fault.x': 1.0}), 'params.fault.x', 1.0,
     'one of fault_offset, fault_drift_rate, fault_gain, fault_noise_stddev, fault_spike'),
    (_plant(input='flow'), 'input', 'flow', 'an input of the plant: valve, pump'),
    (_plant(fault='none'), 'fault', 'none', PLANT_KINDS),
    (_plant(fault='drift'), 'fault', 'drift', PLANT_KINDS),
    (_plant(**{'params.fault': 'loss'}), 'params.fault', 'loss',
     'one of fault_low, fault_high, fault_rate, fault_width, fault_effectiveness'),
    (_plant(**{'params.fault_offset': 1.0}), 'params.fault_offset', 1.0,
     'one of fault_low, fault_high, fault_rate, fault_width, fault_effectiveness'),
])
def test_a_bad_fault_is_refused_naming_its_key(settings, key, value, allowed):
    assert _refused(settings) == _message(f'dynsim_loop.faults.f.{key}', value, allowed)


def test_a_bad_fault_parameter_value_is_refused_by_its_own_specification():
    assert _refused(_sensor(**{'params.fault_noise_stddev': -1.0})) == _message(
        'fault_noise_stddev', -1.0, 'a finite number >= 0')
    assert _refused(_plant(**{'params.fault_rate': -2.0}), 'pump') == _message(
        'pump.fault_rate', -2.0, 'a finite number >= 0 [1/s]')


# --- effects -------------------------------------------------------------------------------

#: The step at 1 s; the setpoint 1 from 0.5 s, 2 from 2 s (the first value also before 0.5 s).
T_STEP, BAND = 1.0, 0.25
SETPOINT = [(0.5, 1.0), (2.0, 2.0)]
#: Output samples (time, value); |error| in the comment.
OUTPUT = [
    (0.0, 9.0),     # 8 (before the first setpoint sample: against setpoint 1)
    (1.0, 1.0),     # 0
    (1.5, 2.5),     # 1.5: the first sample of fault ``a`` (start 0.5 s)
    (1.75, 1.5),    # 0.5
    (2.0, 6.0),     # 4: at a's end (1 s): not active, but after it
    (2.25, 2.25),   # 0.25: on the band's edge, inside it
    (2.5, 1.5),     # 0.5: outside
    (2.75, 2.0),    # 0: back for good
    (3.0, 2.125),   # 0.125
]


def _trace(output=OUTPUT, setpoint=SETPOINT):
    """Return a trace of the output and setpoint series."""
    empty = Series.of([])
    return Trace(mode='offline', output=Series.of(output), setpoint=Series.of(setpoint),
                 measurement=empty, command=empty)


def _fault(start, end=None):
    """Return a sensor fault from ``start`` to ``end`` after the step."""
    return ScheduledFault(f'{start}-{end}', 'sensor', 'stuck', start, end)


def test_effects_measure_deviation_while_active_and_recovery_after_the_end():
    faults = [_fault(0.5, 1.0), _fault(1.0, 1.5), _fault(0.0), _fault(0.25, 0.375),
              _fault(1.5, 3.0), _fault(1.75, 2.0)]
    a, b, c, d, e, f = effects(faults, _trace(), T_STEP, BAND, False)
    # a: active on [1.5, 2.0): errors 1.5, 0.5; after 2.0 the last outside is 2.5,
    # back inside at 2.75.
    assert (a.fault, a.max_deviation, a.recovery_time, a.requirements_held) == (
        faults[0], 1.5, 0.75, False)
    # b: active on [2.0, 2.5): 4, 0.25; from 2.5 on: outside at 2.5, back at 2.75.
    assert (b.max_deviation, b.recovery_time) == (4.0, 0.25)
    # c: to the end: active from 1.0 on, no recovery time.
    assert (c.max_deviation, c.recovery_time) == (4.0, None)
    # d: [1.25, 1.375) has no sample; after it the output leaves the band and comes back.
    assert math.isnan(d.max_deviation) and d.recovery_time == 1.375
    # e: ends after the last sample: nothing after its end.
    assert e.max_deviation == 0.5 and math.isnan(e.recovery_time)
    # f: [2.75, 3.0): error 0; from 3.0 on inside the band: recovery 0.
    assert (f.max_deviation, f.recovery_time) == (0.0, 0.0)


def test_an_output_still_outside_at_the_last_sample_did_not_recover():
    output = OUTPUT[:-2] + [(2.75, 2.5)]
    (g,) = effects([_fault(0.5, 1.0)], _trace(output), T_STEP, BAND, True)
    assert g.max_deviation == 1.5 and math.isnan(g.recovery_time)
    assert g.requirements_held is True


def test_an_output_back_at_the_last_sample_recovered_there():
    # a's end at 2.0: outside at 2.0 and 2.5 (the second to last), inside at 2.75.
    (j,) = effects([_fault(0.5, 1.0)], _trace(OUTPUT[:-1]), T_STEP, BAND, True)
    assert j.recovery_time == 0.75


def test_before_the_first_setpoint_sample_the_error_is_against_its_value():
    # The step at 0 s: the fault from 0 s sees 0.25 s, before the setpoint's 0.5 s.
    output = [(0.25, 3.0), (1.0, 1.0)]
    (k,) = effects([_fault(0.0, 2.0)], _trace(output), 0.0, BAND, True)
    assert k.max_deviation == 2.0


def test_an_error_on_the_band_edge_is_inside_the_band():
    output = OUTPUT[:5] + [(2.25, 2.25), (2.5, 1.75)]
    (k,) = effects([_fault(1.0, 1.25)], _trace(output), T_STEP, BAND, True)
    assert (k.max_deviation, k.recovery_time) == (4.0, 0.0)


def test_without_a_setpoint_the_error_is_unknown():
    (h,) = effects([_fault(0.0, 1.0)], _trace(setpoint=[]), T_STEP, BAND, True)
    assert math.isnan(h.max_deviation) and h.recovery_time == 0.0


# --- through evaluate: the band from the scenario ------------------------------------------


def test_evaluate_measures_a_setpoint_fault_against_its_settling_band():
    tank = load_scenario('tank')
    controller = {**tank.params['controller'], 'setpoint_profile': 'step:0.25,0.5,5.0'}
    # The step 0.25 -> 0.5 at 5 s, the band 0.5 of it: 0.125; the fault from 6 to 7 s.
    scenario = dataclasses.replace(
        tank, params={**tank.params, 'controller': controller}, duration=4.0,
        settling_threshold=0.5, spec={'overshoot_max': 50.0}, faults=(_fault(1.0, 2.0),))
    output = Series.of(zip([5.0, 6.0, 7.0, 8.0, 9.0], [0.25, 0.375, 0.75, 0.5, 0.5]))
    setpoint = Series.of([(0.0, 0.25), (5.0, 0.5)])
    trace = Trace('offline', output, setpoint, setpoint, Series.of([(5.0, 1.0)]))
    run = evaluate(scenario, trace)
    (effect,) = run.faults
    # At 6 s the error 0.125 (on the edge); after 7 s: 0.25 outside at 7 s, back at 8 s.
    # The overshoot of 100 % fails the requirement.
    assert (effect.fault, effect.max_deviation, effect.recovery_time) == (
        scenario.faults[0], 0.125, 1.0)
    assert effect.requirements_held is False


def test_evaluate_measures_a_disturbance_fault_against_the_passive_peak():
    table = load_scenario('table')
    step = table.step
    # The band 0.5 of the passive peak 0.5: 0.25; the fault from 5 to 6 s.
    scenario = dataclasses.replace(table, duration=3.0, settling_threshold=0.5, spec={},
                                   faults=(_fault(0.0, 1.0),))
    output = Series.of(zip([5.0, 6.0, 7.0, 8.0], [0.0, -0.375, 0.125, 0.0]))
    trace = Trace('offline', output, Series.of([(0.0, 0.0)]), Series.of([]),
                  Series.of([(5.0, 1.0)]),
                  disturbance=Series.of([(0.0, step.initial), (5.0, step.final)]))
    (effect,) = evaluate(scenario, trace, passive_peak=0.5).faults
    # At 5 s the error 0; after 6 s: 0.375 outside at 6 s, back at 7 s.
    assert (effect.max_deviation, effect.recovery_time) == (0.0, 1.0)
    assert effect.requirements_held is True
    # Without the passive peak the band is unknown: nothing counts as outside it.
    (unknown,) = evaluate(scenario, trace).faults
    assert (unknown.max_deviation, unknown.recovery_time) == (0.0, 0.0)
