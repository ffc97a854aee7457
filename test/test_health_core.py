"""
An online run's health and latencies (dynsim_ros.loop.judging.health) from hand-made records.

ROS-free.  The times are exact binary fractions (eighths of a second, and
steps of 1/64 s for the frames), so every expected value below is written
out by hand from the definitions in doc/loop.md and the module's docstrings.
"""

from dynsim_ros.loop.judging.health import (
    assess, Health, input_fed, interval_mismatch, latencies, stale_measurement)
from dynsim_ros.loop.judging.traces import Series, Trace
import numpy as np


def _eighths(*values):
    """Return ``values`` [1/8 s] in seconds."""
    return [v / 8 for v in values]


# --- Health ------------------------------------------------------------------------------


def test_the_real_time_factor_needs_both_times():
    assert Health(wall_time=2.0, sim_time=1.0).real_time_factor == 0.5
    assert Health(wall_time=2.0, sim_time=0.0).real_time_factor == 0.0
    assert Health(wall_time=0.0, sim_time=1.0).real_time_factor is None
    assert Health(wall_time=None, sim_time=1.0).real_time_factor is None
    assert Health(wall_time=2.0).real_time_factor is None


def test_a_run_is_healthy_without_problems():
    assert Health().healthy is True
    assert Health(problems=['x']).healthy is False


# --- input_fed ---------------------------------------------------------------------------


def _plant_values(**values):
    """Return a plant status's values: running, no fault, with ``values`` (as text)."""
    base = {'mode': 'running', 'fault': ''}
    base.update(values)
    return base


def test_an_input_is_fed_once_its_age_is_a_number_by_the_given_time():
    statuses = [(1.0, 0, '', _plant_values(**{'input_age.valve': 'n/a'})),
                (2.0, 0, '', _plant_values(**{'input_age.pump': '0.5'})),
                (3.0, 0, '', _plant_values(**{'input_age.valve': '0.25'}))]
    assert input_fed(statuses, 'valve') is True
    assert input_fed(statuses, 'valve', before=3.0) is True
    assert input_fed(statuses, 'valve', before=2.5) is False
    assert input_fed(statuses, 'pump', before=2.0) is True
    assert input_fed(statuses, 'flow') is False
    assert input_fed(iter(statuses), 'valve') is True


# --- latencies ---------------------------------------------------------------------------

#: Frame stamps 1, 2, 3, 4, 6 (unsorted, 2 twice); the window [0.5, 6.5]; all in 1/8 s.
STAMPS = _eighths(2, 1, 3, 2, 6, 4)
MEASUREMENTS = _eighths(0, 0.5, 2, 3.5, 5, 6, 6.25, 7)
COMMANDS = _eighths(3, 0.25, 6.125, 0.5, 5.5, 2)


def test_latencies_chain_measurements_commands_and_frames():
    out = latencies(STAMPS, MEASUREMENTS, COMMANDS, 0.5 / 8, 6.5 / 8)
    # Measurements in the window: 0.5 (before any frame), 2, 3.5, 5, 6, 6.25.
    assert out['plant_sensor'] == _eighths(0, 0.5, 1, 0, 0.25)
    # The next command strictly after each: 2, 3, 5.5, 5.5, 6.125, none.
    assert out['sensor_command'] == _eighths(1.5, 1, 2, 0.5, 0.125)
    # Commands in the window 0.5, 2, 3, 5.5, 6.125: the first frame at or after each.
    assert out['command_plant'] == _eighths(0.5, 0, 0, 0.5)
    # Measurement -> next command -> its frame: 2, 3, 6, 6 (6.125 has no frame after it).
    assert out['loop'] == _eighths(1.5, 1, 2.5, 1)
    assert set(out) == {'plant_sensor', 'sensor_command', 'command_plant', 'loop'}


def test_latencies_count_the_window_ends():
    out = latencies([0.0, 1.0], [1.0], [1.0, 0.0], 0.0, 1.0)
    assert out == {'plant_sensor': [0.0], 'sensor_command': [], 'command_plant': [0.0, 0.0],
                   'loop': []}


def test_latencies_without_frames_keep_only_measurement_to_command():
    out = latencies([], [1.0, 2.0], [1.5], 0.0, 3.0)
    assert out == {'plant_sensor': [], 'sensor_command': [0.5], 'command_plant': [],
                   'loop': []}


# --- stale_measurement, interval_mismatch ------------------------------------------------


def _status(arrival, message, **values):
    """Return one status record at level OK."""
    return (arrival, 0, message, values)


def test_the_first_stale_controller_status_in_the_window_is_returned():
    statuses = [_status(0.5, 'early', stale='true'), _status(1.0, 'first', stale='true'),
                _status(1.5, 'fresh', stale='false'), _status(2.0, 'last', stale='true'),
                _status(2.5, 'late', stale='true')]
    assert stale_measurement(statuses, 1.0, 2.0) == 'first'
    assert stale_measurement(statuses[2:], 1.0, 2.0) == 'last'
    assert stale_measurement(statuses[2:3], 0.0, 9.0) is None
    assert stale_measurement(statuses, 0.75, 0.875) is None


def test_the_last_interval_mismatch_is_returned_from_its_prefix_on():
    key = 'interval_mismatch'
    statuses = [_status(1.0, "sensor: trigger 'event': first", interval_mismatch='true'),
                _status(2.0, "sensor: trigger 'event': second", interval_mismatch='true'),
                _status(3.0, 'sensor: fine', interval_mismatch='false')]
    assert interval_mismatch(statuses, key) == "trigger 'event': second"
    assert interval_mismatch(iter(statuses[:1]), key) == "trigger 'event': first"
    assert interval_mismatch([_status(1.0, 'no prefix', interval_mismatch='true')],
                             key) == 'no prefix'
    assert interval_mismatch(statuses[2:], key) is None


# --- assess ------------------------------------------------------------------------------

#: The step at 1 s, judged for 1 s: the window [1, 2]; frames every 1/16 s.
T_STEP, DURATION, FRAME, PERIOD, DIAGNOSTICS = 1.0, 1.0, 1 / 16, 1 / 8, 0.5


def _plant(arrival, level=0, message='ok', **values):
    """Return a plant status record: running, no fault, ``values`` as text."""
    return (arrival, level, message, _plant_values(**values))


def _trace(stamps, arrivals=None, measurements=(), commands=()):
    """Return an online trace with the frame stamps and the arrival times."""
    stamps = np.asarray(stamps, dtype=float)
    empty = Series.of([])
    return Trace(mode='online', output=empty, setpoint=empty,
                 measurement=Series.of((t, 0.0) for t in measurements),
                 command=Series.of((t, 0.0) for t in commands),
                 extra={'stamps': stamps,
                        'stamp_arrivals': stamps if arrivals is None else arrivals})


def _assess(diagnostics, trace=None, **records):
    """Return the health of the run with these records."""
    records = {'diagnostics': diagnostics, 'controller': [], **records}
    if trace is None:
        trace = _trace([T_STEP, T_STEP + DURATION])
    return assess(records, trace, T_STEP, DURATION, FRAME, PERIOD, DIAGNOSTICS)


QUIET = [_plant(0.5, slips='1', slipped_frames='3', late_callbacks='2',
                catch_up_frames='5', real_time_factor='0.25'),
         _plant(1.0, slips='2', slipped_frames='4', late_callbacks='3',
                catch_up_frames='6', real_time_factor='0.75'),
         _plant(1.5, slips='2', slipped_frames='4', late_callbacks='7',
                catch_up_frames='8', real_time_factor='0.625'),
         _plant(2.75, slips='2', slipped_frames='4', late_callbacks='9',
                catch_up_frames='n/a', real_time_factor='0.5'),
         _plant(3.0, slips='2', slipped_frames='4', late_callbacks='9',
                catch_up_frames='n/a', real_time_factor='0.125')]


def test_the_counters_split_at_the_last_status_by_the_step():
    health = _assess(QUIET)
    assert health.problems == [] and health.healthy
    # The status at 1.0 s (the step's arrival) is the last before the step.
    assert health.before_step == {'slips': 2, 'slipped_frames': 4, 'late_callbacks': 3,
                                  'catch_up_frames': 6}
    # The last status reports no catch_up_frames: 0 - 6.
    assert health.window == {'slips': 0, 'slipped_frames': 0, 'late_callbacks': 6,
                             'catch_up_frames': -6}
    assert health.plant == QUIET[-1][3]
    # Real-time factors from 1 s to 2 + 1.5 * 0.5 = 2.75 s count; 3.0 s is too late.
    assert health.rtf_min == 0.5
    assert (health.clock, health.exit_codes, health.wall_time, health.sim_time) == (
        'wall', {}, None, None)


def test_without_a_status_before_the_step_the_counters_start_at_zero():
    health = _assess([_plant(1.25, slips='0', late_callbacks='4', real_time_factor='n/a')])
    assert health.before_step == {'slips': 0, 'slipped_frames': 0, 'late_callbacks': 0,
                                  'catch_up_frames': 0}
    assert health.window == {'slips': 0, 'slipped_frames': 0, 'late_callbacks': 4,
                             'catch_up_frames': 0}
    assert health.rtf_min is None
    # A real-time factor reported as the step arrives counts.
    first = _assess([_plant(1.0, real_time_factor='0.25'), _plant(1.5, real_time_factor='0.5')])
    assert first.rtf_min == 0.25


def test_a_slip_after_the_step_names_the_counts():
    health = _assess([_plant(0.5, slips='1', slipped_frames='2'),
                      _plant(1.5, slips='3', slipped_frames='7')])
    # The base of late_callbacks and catch_up_frames, missing before the step, is 0.
    assert health.before_step == {'slips': 1, 'slipped_frames': 2, 'late_callbacks': 0,
                                  'catch_up_frames': 0}
    assert health.problems == [
        'the plant slipped 2 time(s) after the step (5 frames): it fell behind real time by '
        'more than max_catch_up_frames']


def test_plant_faults_modes_and_silence_are_problems():
    assert _assess([]).problems == ['no diagnostics from the plant']
    assert _assess([_plant(1.5, level=2, message='boom')]).problems == ['plant fault: boom']
    assert _assess([_plant(1.5, level=1, message='slow')]).problems == []
    assert _assess([_plant(1.5, level=1, fault='stuck')]).problems == ['plant fault: stuck']
    assert _assess([_plant(1.5, mode='paused')]).problems == [
        "plant mode 'paused' at the end (not running)"]


def test_a_stale_controller_and_interval_mismatches_are_problems():
    mismatch = "trigger 'event': inputs come every 0.2 s"
    health = _assess(QUIET, controller=[_status(1.5, 'stale 2 s', stale='true'),
                                        _status(1.75, 'late', interval_mismatch='true')],
                     sensor=[_status(1.5, f'x: {mismatch}', interval_mismatch='true')])
    assert health.problems == [
        f'the sensor: {mismatch}', 'the controller: late',
        'the controller had a stale measurement during the run (stale 2 s)']
    assert _assess(QUIET, controller=[_status(2.25, 'after', stale='true')]).healthy


def test_frames_in_the_window_missing_ones_and_the_stamp_rate():
    # Frames every 1/16 s from 0.75 to 2.25 s, less 1.25 and 1.5 s; 1.0625 twice.
    stamps = [n / 16 for n in range(12, 37) if n not in (20, 24)] + [17 / 16]
    arrivals = [2 * s for s in stamps]
    health = _assess(QUIET, _trace(stamps, arrivals))
    # In [1, 2]: 1 + 16 frames less the two lost.
    assert (health.frames_received, health.frames_missing) == (15, 2)
    # 1 s of stamps arrived over 2 s.
    assert health.rtf_stamps == 0.5


def test_one_frame_or_frames_arriving_at_once_give_no_stamp_rate():
    one = _assess(QUIET, _trace([0.5, 1.5, 2.5]))
    assert (one.frames_received, one.frames_missing, one.rtf_stamps) == (1, 0, None)
    together = _assess(QUIET, _trace([1.0, 1.25], [3.0, 3.0]))
    assert (together.frames_received, together.frames_missing) == (2, 3)
    assert together.rtf_stamps is None


def test_more_frames_than_the_period_allows_are_not_negative_missing():
    health = _assess(QUIET, _trace([1.0, 1.03125, 1.0625]))
    assert (health.frames_received, health.frames_missing) == (3, 0)


def test_latencies_beyond_the_transport_model_are_counted():
    # Allowed: plant -> sensor 1/16 s + slack, the loop 1/8 + 1/16 s + slack.
    stamps = [1.0, 1.125, 1.25, 1.5, 1.5625, 1.8125, 2.0]
    trace = _trace(stamps, measurements=[1.0625, 1.375, 1.5, 1.8125],
                   commands=[1.09375, 1.4375, 1.75, 1.9375])
    health = _assess(QUIET, trace)
    assert health.latency['plant_sensor'] == [0.0625, 0.125, 0.0, 0.0]   # 0.125 beyond
    # 0.3125 beyond; 0.1875 exactly the model, within.
    assert health.latency['loop'] == [0.0625, 0.125, 0.3125, 0.1875]
    assert (health.beyond_model, health.latency_samples) == (2, 8)
    # The stamps arrived as stamped: 1 s over 1 s.
    assert health.rtf_stamps == 1.0
