"""
The event-interval rule (dynsim_ros.runtime.event_interval) by hand, without ROS.

The inputs' times are whole milliseconds, so every interval, median and
message below is written out from the module's docstrings: the median of the
last ``WINDOW`` = 20 intervals, known from ``MIN_INTERVALS`` = 5 on, a
mismatch beyond ``TOLERANCE`` = 10 % of ``sample_time``.
"""

from dynsim_ros.runtime.diagnostics import ControllerKeys, SensorKeys
from dynsim_ros.runtime.event_interval import (
    EventIntervals, MIN_INTERVALS, PREFIX, status_values, TOLERANCE, WINDOW)
import pytest

MS = 1_000_000


def fed(times_ms, sample_time=0.01, role='sensor'):
    """Return an EventIntervals given inputs at ``times_ms`` [ms], and what ``add`` said."""
    check = EventIntervals(sample_time, role)
    said = [check.add(t * MS) for t in times_ms]
    return check, said


def test_the_constants_are_the_documented_ones():
    assert (WINDOW, MIN_INTERVALS, TOLERANCE) == (20, 5, 0.1)
    assert PREFIX == "trigger 'event': "


def test_the_interval_is_known_from_the_fifth_interval_on():
    """Five inputs are four intervals: unknown; the sixth input makes five: known."""
    check, said = fed([0, 10, 20, 30, 40], sample_time=0.02)
    assert check.measured is None and check.mismatch is False and said == [''] * 5
    assert check.message() == ''
    assert check.add(50 * MS) != ''
    assert check.measured == pytest.approx(0.01, rel=1e-12)


def test_the_median_is_over_the_last_twenty_intervals():
    """
    One interval of 100 ms, ten of 10 ms, ten of 30 ms.

    The last 20 are ten of 10 ms and ten of 30 ms: median (10 + 30) / 2 = 20 ms.
    Over 21 (the 100 ms too) the median would be the 11th, 30 ms; over 19, 30 ms.
    """
    times = [0, 100]
    for step in [10] * 10 + [30] * 10:
        times.append(times[-1] + step)
    check, _ = fed(times, sample_time=0.02)
    assert check.measured == pytest.approx(0.02, rel=1e-12)
    assert check.mismatch is False


def test_a_time_that_is_not_later_is_ignored():
    """
    Inputs at 0, 10, 30, 70, 120 ms are the intervals 10, 20, 40, 50 ms.

    Then 100 (earlier) and 120 (the same) are ignored, and 150 adds 30 ms:
    the median of 10, 20, 30, 40, 50 is 30 ms.  Taking 100 as the last time
    would add 50 ms (median 40 ms); taking 120 again would add 0 (median 25).
    """
    check, said = fed([0, 10, 30, 70, 120, 100, 120, 150], sample_time=0.03)
    assert check.measured == pytest.approx(0.03, rel=1e-12)
    assert said == [''] * 8


def test_restart_forgets_the_inputs():
    """After a restart the times start again; only the new intervals count."""
    check, _ = fed([1000, 1010, 1020, 1030, 1040, 1050])
    check.restart()
    assert check.measured is None and check.mismatch is False
    for t in (0, 40, 80, 120, 160):                      # earlier than 1050: taken
        check.add(t * MS)
    assert check.measured is None                       # four intervals: still unknown
    check.add(200 * MS)
    assert check.measured == pytest.approx(0.04, rel=1e-12)


@pytest.mark.parametrize('interval_ms, mismatch', [
    (10_000, False), (10_500, False), (9_500, False),
    (11_000, False), (9_000, False),                     # exactly 10 % apart: not beyond
    (11_001, True), (8_999, True), (20_000, True), (5_000, True)])
def test_a_mismatch_is_more_than_ten_percent_apart(interval_ms, mismatch):
    """``sample_time`` 10 s: 11 s and 9 s are 1 s = 10 % apart (exact floats), not beyond."""
    check, said = fed([k * interval_ms for k in range(6)], sample_time=10.0)
    assert check.mismatch is mismatch
    assert (said[-1] != '') is mismatch


def test_a_mismatch_is_said_once_naming_both_values():
    check, said = fed([k * 10 for k in range(12)], sample_time=0.02, role='controller')
    expected = ("trigger 'event': inputs come every 0.01 s but sample_time is 0.02 s, which "
                "the controller's discretisation assumes (more than 10% apart): set "
                'sample_time to 0.01')
    assert said == [''] * 5 + [expected] + [''] * 6     # the sixth input: five intervals
    assert check.message() == expected and check.reported is True


@pytest.mark.parametrize('role, what', [
    ('sensor', 'the lag and delay assume'),
    ('controller', "the controller's discretisation assumes"),
    ('signal', 'the node assumes')])
def test_the_message_names_what_assumes_the_sample_time(role, what):
    """Inputs every 40 ms, ``sample_time`` 0.1 s; a role not known gets 'the node'."""
    check, _ = fed([k * 40 for k in range(6)], sample_time=0.1, role=role)
    assert check.message() == (f'{PREFIX}inputs come every 0.04 s but sample_time is 0.1 s, '
                               f'which {what} (more than 10% apart): set sample_time to 0.04')


def test_sample_time_is_kept_as_a_float():
    check = EventIntervals(1, 'sensor')
    assert check.sample_time == 1.0 and isinstance(check.sample_time, float)
    assert check.role == 'sensor'


@pytest.mark.parametrize('keys', [SensorKeys, ControllerKeys])
def test_status_values(keys):
    """Timer-triggered (None) and unknown: ``n/a`` and no mismatch; then the median's text."""
    assert status_values(None, keys) == {'event_interval': 'n/a', 'interval_mismatch': False}
    check, _ = fed([0, 10, 20], sample_time=0.01)
    assert status_values(check, keys) == {'event_interval': 'n/a', 'interval_mismatch': False}
    check, _ = fed([k * 10 for k in range(6)], sample_time=0.01)
    assert status_values(check, keys) == {'event_interval': '0.01', 'interval_mismatch': False}
    check, _ = fed([k * 10 for k in range(6)], sample_time=0.02)
    values = status_values(check, keys)
    assert values == {'event_interval': '0.01', 'interval_mismatch': True}
    assert values['interval_mismatch'] is True
