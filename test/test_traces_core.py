"""
The trace of a run (dynsim_ros.loop.judging.traces), without ROS: series and the step's time.

The expected values are read off the hand-made samples.
"""

from dynsim_ros.loop.judging.traces import Series, Trace
from dynsim_ros.loop.scenario import Step
import numpy as np

EMPTY = Series.of([])


def _trace(setpoint=EMPTY, disturbance=None):
    """Return a trace with only a setpoint (and a disturbance) series."""
    return Trace('offline', EMPTY, setpoint, EMPTY, EMPTY, disturbance=disturbance)


def test_a_series_holds_float_arrays_even_of_integers():
    series = Series.of([(1, 2), (3, 4)])
    assert series.t.dtype == np.float64 and series.v.dtype == np.float64
    assert list(series.t) == [1.0, 3.0] and list(series.v) == [2.0, 4.0]
    assert len(series) == 2 and len(EMPTY) == 0


def test_between_keeps_both_ends():
    series = Series.of([(0.0, 0.0), (1.0, 1.0), (2.0, 2.0), (3.0, 3.0)])
    part = series.between(1.0, 2.0)
    assert list(part.t) == [1.0, 2.0] and list(part.v) == [1.0, 2.0]


SETPOINT = Step('setpoint', 'setpoint', 2.0, 4.0, 1.0)
LOAD = Step('disturbance', 'load', 0.0, 1.0, 1.0)


def test_the_step_time_is_the_first_sample_nearer_the_final_value():
    # 3.0 is half way (not nearer), 3.5 is nearer 4 than 2.
    setpoint = Series.of([(0.0, 2.0), (1.0, 3.0), (1.5, 3.5), (2.0, 4.0)])
    assert _trace(setpoint).step_time(SETPOINT) == 1.5
    assert _trace(Series.of([(0.0, 2.0), (1.0, 4.0)])).step_time(SETPOINT) == 1.0
    assert _trace(Series.of([(0.0, 2.0), (1.0, 2.5)])).step_time(SETPOINT) is None


def test_a_disturbance_step_is_read_from_the_disturbance_series():
    load = Series.of([(0.5, 0.0), (2.5, 1.0)])
    trace = _trace(Series.of([(0.0, 1.0)]), disturbance=load)
    assert trace.step_time(LOAD) == 2.5
    assert trace.first_value(LOAD) == 0.0
    assert trace.first_value(SETPOINT) == 1.0


def test_without_the_step_series_there_is_no_step_time_or_first_value():
    assert _trace().step_time(SETPOINT) is None
    assert _trace().first_value(SETPOINT) is None
    assert _trace(Series.of([(0.0, 1.0)])).step_time(LOAD) is None
    assert _trace(Series.of([(0.0, 1.0)])).first_value(LOAD) is None
    assert _trace(disturbance=EMPTY).first_value(LOAD) is None
    assert _trace(disturbance=EMPTY).step_time(LOAD) is None
