"""
ROS-free tests of the plant's frame scheduling, input stream and timing statistics.

Expected values are worked out by hand from the definitions: frame ``n`` is
due at ``anchor + n * period``; at most ``max_catch_up`` frames run per
wake-up in real time, the rest are dropped by moving the anchor.
"""

import math

from dynsim_ros.runtime.diagnostics import ERROR, OK, WARN
from dynsim_ros.runtime.input_stream import InputStream
from dynsim_ros.runtime.plant_health import assess, FAULT, FINISHED, PAUSED, RUNNING
from dynsim_ros.runtime.scheduling import Due, FrameScheduler
from dynsim_ros.runtime.timing_stats import TimingStats, Window
import numpy as np
import pytest

P = 10_000_000  # 10 ms in ns
A = 5_000_000_000  # anchor: 5 s


def started(max_catch_up=10):
    """Return a scheduler anchored at ``A``."""
    s = FrameScheduler(P, max_catch_up)
    s.start(A)
    return s


def test_nothing_due_before_start():
    """An unstarted scheduler has nothing due and no stamps."""
    s = FrameScheduler(P)
    assert not s.started
    assert s.due(A).count == 0
    with pytest.raises(RuntimeError):
        s.stamp(0)


def test_frames_due_on_time():
    """Frame 0 is due at the anchor, frame n at anchor + n P, each exactly once."""
    s = started()
    assert s.due(A) == Due(0, 1, 0, 0, False)
    assert s.due(A + P - 1).count == 0
    due = s.due(A + P)
    assert (due.first, due.count, due.lateness) == (1, 1, 0)
    due = s.due(A + 2 * P + 300_000)
    assert (due.first, due.count, due.lateness) == (2, 1, 300_000)
    assert s.due(A + 2 * P + 400_000).count == 0
    assert s.stamp(7) == A + 7 * P
    assert list(Due(3, 2).frames) == [3, 4]


def test_catch_up_runs_every_missed_frame():
    """A wake-up 3.5 periods late runs the 4 frames due, the first 3.5 P late."""
    s = started()
    s.due(A)
    due = s.due(A + 4 * P + P // 2)
    assert (due.first, due.count, due.dropped) == (1, 4, 0)
    assert due.lateness == 3 * P + P // 2
    assert s.next_frame == 5


def test_slip_beyond_the_catch_up_limit():
    """25 frames due with a limit of 10: the last 10 run, 15 are dropped, the grid keeps phase."""
    s = started(max_catch_up=10)
    s.due(A)
    now = A + 25 * P + 1_000
    due = s.due(now)
    assert (due.first, due.count, due.dropped) == (1, 10, 15)
    assert due.lateness == now - (A + P)
    assert s.anchor == A + 15 * P
    # The last frame run is the one due at the latest grid point before now.
    assert s.stamp(10) == A + 25 * P
    assert s.due(A + 26 * P) == Due(11, 1, 0, 0, False)


def test_no_slip_under_a_simulated_clock():
    """With slip=False every due frame runs, however many."""
    s = started(max_catch_up=10)
    s.due(A)
    due = s.due(A + 1000 * P, slip=False)
    assert (due.first, due.count, due.dropped) == (1, 1000, 0)
    assert s.anchor == A


def test_catch_up_limit_is_validated():
    """The limit and the period are integers >= 1."""
    with pytest.raises(ValueError, match='max_catch_up'):
        FrameScheduler(P, 0)
    with pytest.raises(ValueError, match='period'):
        FrameScheduler(0)
    s = started()
    s.max_catch_up = 3
    s.due(A)
    assert s.due(A + 10 * P).count == 3


def test_pause_and_resume_without_burst():
    """Paused: nothing due for 1 s; resumed: the next frame is due at once, alone."""
    s = started()
    s.due(A)
    s.due(A + P)
    s.pause()
    assert s.due(A + 50 * P).count == 0
    resume = A + 100 * P + 123
    s.resume(resume)
    due = s.due(resume)
    assert (due.first, due.count, due.lateness, due.dropped) == (2, 1, 0, 0)
    assert s.stamp(2) == resume
    assert s.due(resume + P - 1).count == 0
    assert s.due(resume + P).first == 3


def test_resume_before_start_only_unpauses():
    """Resuming an unstarted scheduler leaves it unstarted."""
    s = FrameScheduler(P)
    s.pause()
    s.resume(A)
    assert not s.paused and not s.started


def test_backward_clock_reanchors():
    """A reading earlier than the last re-anchors: the next frame is due at once."""
    s = started()
    for k in range(5):
        s.due(A + k * P)
    back = A - 2_000_000_000
    due = s.due(back)
    assert due.backward and (due.first, due.count) == (5, 1)
    assert s.stamp(5) == back
    assert s.due(back + P).first == 6


def test_same_reading_twice_is_not_backward():
    """An unchanged clock reading is not a jump."""
    s = started()
    s.due(A)
    due = s.due(A)
    assert not due.backward and due.count == 0


def test_restart_forgets_the_anchor():
    """After restart the next frame is 0 and nothing is due until start."""
    s = started()
    s.due(A + 3 * P)
    s.restart(0)
    assert not s.started and s.next_frame == 0
    s.start(A + 10 * P)
    assert s.due(A + 10 * P) == Due(0, 1, 0, 0, False)


def test_progress_tracks_the_clock_and_freezes_when_paused():
    """Progress advances with the clock while frames keep up, holds while paused."""
    s = started()
    assert s.progress(A) == 0.0
    s.due(A)
    assert s.progress(A + P // 4) == 0.25
    s.due(A + P)
    assert s.progress(A + P + P // 2) == 1.5
    s.pause()
    assert s.progress(A + 10 * P) == 2.0
    s.resume(A + 20 * P)
    assert s.progress(A + 20 * P) == 2.0
    s.due(A + 20 * P)
    assert s.progress(A + 20 * P + P // 2) == 2.5


def test_progress_loses_the_slipped_frames():
    """Over a slip of 15 frames the progress gains 10 frames in 25 periods."""
    s = started()
    s.due(A)
    before = s.progress(A)
    s.due(A + 25 * P)
    assert s.progress(A + 25 * P) - before == 10.0


# --------------------------------------------------------------- input stream


def stream(timeout=0, failsafe=None):
    """Return a two-input stream: ``a`` in [0, 10], ``b`` unbounded."""
    return InputStream(('a', 'b'), ((0.0, 10.0), (-math.inf, math.inf)), failsafe, timeout)


def test_sample_is_latest_arrived_by_then():
    """The sample at t is the last one that had arrived by t; before any, the failsafe."""
    s = stream(failsafe=(1.0, -1.0))
    assert s.offer('a', 2.0, 100) is None
    assert s.offer('b', 7.0, 150) is None
    assert s.offer('a', 3.0, 200) is None
    np.testing.assert_array_equal(s.sample(99), [1.0, -1.0])
    np.testing.assert_array_equal(s.sample(100), [2.0, -1.0])
    np.testing.assert_array_equal(s.sample(199), [2.0, 7.0])
    np.testing.assert_array_equal(s.sample(10_000), [3.0, 7.0])
    assert s.latest('a') == (3.0, 200)
    assert s.accepted == {'a': 2, 'b': 1}


@pytest.mark.parametrize('value', [math.nan, math.inf, -math.inf, -0.5, 10.5, 'x'])
def test_bad_samples_are_rejected_and_counted(value):
    """NaN, infinite, out-of-range or non-numeric samples are ignored; the previous stays."""
    s = stream()
    s.offer('a', 4.0, 10)
    reason = s.offer('a', value, 20)
    assert reason and repr(value) in reason
    assert s.rejected['a'] == 1
    assert s.sample(30)[0] == 4.0


def test_stale_sample_takes_failsafe_and_fresh_one_restores():
    """Older than the timeout: failsafe; a new sample: normal again."""
    s = stream(timeout=50, failsafe=(9.0, 0.0))
    s.start(0)
    s.offer('a', 2.0, 100)
    assert s.sample(150)[0] == 2.0
    assert s.sample(151)[0] == 9.0
    assert not s.stale('a', 150) and s.stale('a', 151)
    s.offer('a', 3.0, 160)
    assert s.sample(170)[0] == 3.0 and not s.stale('a', 170)
    assert s.age('a', 170) == pytest.approx(10e-9)


def test_never_received_is_stale_after_timeout_from_start():
    """Without any sample an input is stale once the timeout has passed since start."""
    s = stream(timeout=50)
    assert not s.stale('b', 10**9)  # not started
    s.start(1000)
    assert not s.stale('b', 1050) and s.stale('b', 1051)
    assert s.age('b', 2000) is None
    assert not stream(timeout=0).stale('a', 10**12)


def test_prune_keeps_the_sample_in_force():
    """Pruning drops only samples superseded before the cut."""
    s = stream()
    for k in range(5):
        s.offer('a', float(k), 100 * k)
    s.prune(250)
    assert s.sample(250)[0] == 2.0
    assert s.sample(400)[0] == 4.0
    assert s.sample(150)[0] == 0.0  # superseded samples are forgotten: failsafe


def test_clock_reset_keeps_latest_values():
    """After the clock went back the latest value stays in force from the new time."""
    s = stream()
    s.offer('a', 1.0, 1000)
    s.offer('a', 2.0, 2000)
    s.clock_reset(10)
    assert s.sample(10)[0] == 2.0
    s.offer('b', 5.0, 5)  # arrives "before" the kept one: the clock went back again
    assert s.sample(5).tolist() == [2.0, 5.0]


def test_failsafe_must_match_inputs():
    """One failsafe value per input, or none."""
    with pytest.raises(ValueError, match='2 inputs'):
        stream(failsafe=(1.0,))


# ------------------------------------------------------------ timing and health


def test_timing_stats_count_the_scheduler_reports():
    """Late wake-ups (> P/2), catch-up frames, slips and jumps are counted."""
    stats = TimingStats(0.01)
    stats.record_due(Due(0, 1, 1_000_000))
    stats.record_due(Due(1, 3, 25_000_000))
    stats.record_due(Due(4, 10, 200_000_000, dropped=15))
    stats.record_due(Due(14, 1, backward=True))
    stats.record_due(Due(15, 0))
    assert (stats.late_callbacks, stats.catch_up_frames, stats.slips, stats.dropped_frames,
            stats.backward_jumps) == (2, 11, 1, 15, 1)
    p50, p99, worst = stats.lateness()
    assert p50 == pytest.approx(0.025) and worst == pytest.approx(0.2)
    assert p99 == pytest.approx(np.percentile([0.001, 0.025, 0.2], 99))
    for c in (1e-4, 3e-4):
        stats.record_frame(c)
    assert stats.frames == 2
    assert stats.compute() == pytest.approx((2e-4, 3e-4))


def test_real_time_factor_of_a_window():
    """The factor is simulated seconds per clock second; None without a window."""
    stats = TimingStats(0.01)
    assert stats.close_window(10.0, 0.0).real_time_factor is None
    stats.record_due(Due(0, 10, 0, dropped=3))
    window = stats.close_window(12.0, 1.0)
    assert window == Window(0.5, 1, 0)
    assert stats.close_window(12.0, 1.0) == Window(None, 0, 0)


def test_health_levels():
    """ERROR for a fault, WARN for stale/slip/jump/RTF off > 5 %, OK otherwise."""
    ok = Window(1.02, 0, 0)
    assert assess(RUNNING, window=ok, window_running=True) == (OK, 'running')
    level, message = assess(RUNNING, notes=['tank empty'])
    assert (level, message) == (OK, 'running; tank empty')
    assert assess(RUNNING, fault='state not finite')[0] == ERROR
    assert assess(RUNNING, stale=["input 'a' stale"])[0] == WARN
    assert assess(RUNNING, window=Window(1.0, 1, 0))[0] == WARN
    assert assess(RUNNING, window=Window(1.0, 0, 2))[0] == WARN
    level, message = assess(RUNNING, window=Window(0.94, 0, 0), window_running=True)
    assert level == WARN and '0.940' in message
    assert assess(RUNNING, window=Window(0.94, 0, 0), window_running=False)[0] == OK
    assert assess(PAUSED, window=Window(0.0, 0, 0), window_running=True)[0] == OK


@pytest.mark.parametrize('rtf, level', [(0.951, OK), (1.049, OK), (0.949, WARN), (1.051, WARN)])
def test_real_time_factor_warning_is_more_than_5_percent_off_1_either_way(rtf, level):
    """4.9 % off 1 (slow or fast) is fine; 5.1 % off 1 either way warns."""
    got, message = assess(RUNNING, window=Window(rtf, 0, 0), window_running=True)
    assert got == level, message
    if level == WARN:
        assert f'{rtf:.3f}' in message and '5%' in message


# ------------------------------------------------ edges of each promise, by hand


def test_period_and_limit_are_integers_of_at_least_one():
    """1 is allowed; 0, 1.5 and True (a bool is no count) are not, each error naming which."""
    s = FrameScheduler(1, 1)
    assert (s.period, s.max_catch_up) == (1, 1)
    assert FrameScheduler(P).max_catch_up == 10                      # the default limit
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match=r'^period = .* is not allowed: an integer >= 1$'):
            FrameScheduler(bad)
        with pytest.raises(ValueError, match=r'^max_catch_up = '):
            FrameScheduler(P, bad)


def test_a_new_scheduler_is_not_paused_and_resume_unpauses():
    s = FrameScheduler(P)
    assert s.paused is False
    s.pause()
    assert s.paused is True
    s.resume(A)
    assert s.paused is False


def test_stamp_before_start_says_the_scheduler_is_not_started():
    with pytest.raises(RuntimeError, match='^the scheduler is not started$'):
        FrameScheduler(P).stamp(0)


def test_nothing_due_names_the_next_frame_and_no_lateness():
    """Paused, not started, or between two frames: ``Due(next_frame, 0)`` exactly."""
    s = FrameScheduler(P)
    assert s.due(A) == Due(0, 0, 0, 0, False)                        # not started
    s.start(A)
    s.due(A)
    assert s.due(A + P // 2) == Due(1, 0, 0, 0, False)              # frame 1 is due at A + P
    s.pause()
    assert s.due(A + 5 * P) == Due(1, 0, 0, 0, False)


def test_restart_defaults_to_frame_zero_and_progress_before_start_is_the_next_frame():
    s = started()
    s.due(A + 4 * P)
    s.restart()
    assert s.next_frame == 0 and s.progress(A) == 0.0
    s.restart(5)
    assert not s.started and s.progress(A + 100 * P) == 5.0          # not started: next frame


def test_the_recent_window_keeps_the_last_1000_wake_ups_and_frames():
    """One wake-up 1 s late and one frame of 1 s, then 1000 of 1 ms: the first ones age out."""
    stats = TimingStats(0.01)
    stats.record_due(Due(0, 1, 1_000_000_000))
    stats.record_frame(1.0)
    for k in range(1000):
        stats.record_due(Due(k + 1, 1, 1_000_000))
        stats.record_frame(0.001)
    assert stats.lateness()[2] == pytest.approx(0.001)
    assert stats.compute() == pytest.approx((0.001, 0.001))
    assert stats.late_callbacks == 1                                  # the counters keep it


def test_every_report_is_counted_in_the_totals_and_the_window():
    """Two slips (3 and 4 frames) and two backward jumps: 2, 7 and 2, also in the window."""
    stats = TimingStats(0.01)
    assert stats.close_window(1.0, 0.0) == Window(None, 0, 0)        # a fresh window: zeros
    for due in (Due(0, 10, 0, dropped=3), Due(10, 1, backward=True),
                Due(11, 10, 0, dropped=4), Due(21, 1, backward=True)):
        stats.record_due(due)
    assert (stats.slips, stats.dropped_frames, stats.backward_jumps) == (2, 7, 2)
    assert stats.close_window(2.0, 0.5) == Window(0.5, 2, 2)
    assert stats.close_window(3.0, 1.5) == Window(1.0, 0, 0)


def test_a_wake_up_exactly_half_a_period_late_is_not_late():
    """Period 0.25 s: 125 ms late (exactly half) is not late, 125 ms + 1 ns is."""
    stats = TimingStats(0.25)
    stats.record_due(Due(0, 1, 125_000_000))
    assert stats.late_callbacks == 0
    stats.record_due(Due(1, 1, 125_000_001))
    assert stats.late_callbacks == 1


def test_the_real_time_factor_counts_from_the_window_start_position():
    """From (10 s, 3 s simulated) to (12 s, 4 s): 1 simulated second in 2, 0.5."""
    stats = TimingStats(0.01)
    stats.restart_window(10.0, 3.0)
    assert stats.close_window(12.0, 4.0).real_time_factor == 0.5


def test_health_messages_in_full():
    assert assess(RUNNING, fault='state not finite') == (
        ERROR, 'fault: state not finite; call reset')
    assert assess(FAULT) == (ERROR, 'fault: unknown; call reset')
    assert assess(FINISHED) == (
        OK, 'finished: reached the stop time of the model; call reset to run again')
    assert assess(RUNNING, stale=["input 'a' stale"], window=Window(1.0, 2, 3)) == (
        WARN, "input 'a' stale; slipped 2 time(s) in the last window (fell behind by more "
              'than max_catch_up_frames); clock went backwards 3 time(s) in the last window')


def test_the_real_time_factor_is_not_judged_unless_the_plant_ran_the_whole_window():
    """``window_running`` defaults to False: a factor of 0.5 alone is then no warning."""
    assert assess(RUNNING, window=Window(0.5, 0, 0)) == (OK, 'running')


def test_the_range_ends_are_allowed_and_every_rejection_is_counted():
    s = stream()
    assert s.offer('a', 0.0, 10) is None and s.offer('a', 10.0, 20) is None
    assert s.offer('a', -1.0, 30) and s.offer('a', 11.0, 40)
    assert s.rejected['a'] == 2 and s.accepted['a'] == 2
    s.refuse('a', 20, 0.0)
    s.offer('a', 1.0, 50)
    s.refuse('a', 50, 0.0)
    assert s.rejected['a'] == 4                                        # two refusals more


def test_samples_of_two_inputs_at_the_same_time_are_no_clock_reset():
    """``a`` at 100 and 200, then ``b`` at 200: the clock did not go back, ``a``'s 100 stays."""
    s = stream()
    s.offer('a', 1.0, 100)
    s.offer('a', 2.0, 200)
    s.offer('b', 5.0, 200)
    assert s.sample(150).tolist() == [1.0, 0.0]


def test_each_input_is_sampled_on_its_own():
    """An input with no sample yet, or a stale one, does not hide the next input's sample."""
    s = stream(timeout=50, failsafe=(9.0, -9.0))
    s.offer('b', 5.0, 100)
    assert s.sample(120).tolist() == [9.0, 5.0]                       # ``a``: none yet
    s.offer('a', 1.0, 130)
    s.offer('b', 6.0, 200)
    assert s.sample(200).tolist() == [9.0, 6.0]                       # ``a``: 70 ns old, stale


def test_a_timeout_of_one_nanosecond_is_a_timeout():
    s = stream(timeout=1)
    s.start(0)
    s.offer('a', 4.0, 100)
    assert s.sample(101)[0] == 4.0 and s.sample(102)[0] == 0.0
    assert not s.stale('a', 101) and s.stale('a', 102)


def test_a_timeout_of_zero_is_never_stale_even_when_started():
    s = stream(timeout=0)
    s.start(0)
    assert s.stale('a', 10**12) is False


def test_the_age_of_a_sample_just_arrived_is_zero():
    s = stream()
    s.offer('a', 1.0, 100)
    assert s.age('a', 100) == 0.0 and s.age('a', 50) == 0.0           # never negative


def test_prune_forgets_a_single_superseded_sample():
    """Samples at 100 and 200, pruned at 250: the one at 100 is gone (failsafe at 150)."""
    s = stream(failsafe=(7.0, 0.0))
    s.offer('a', 1.0, 100)
    s.offer('a', 2.0, 200)
    s.prune(250)
    assert s.sample(150)[0] == 7.0 and s.sample(250)[0] == 2.0


def test_a_clock_reset_restarts_the_wait_for_a_first_sample():
    """Started at 1000, the clock goes back to 10: ``b`` (none yet) is stale from 10 + 50 on."""
    s = stream(timeout=50)
    s.start(1000)
    s.clock_reset(10)
    assert not s.stale('b', 60) and s.stale('b', 61)
    unstarted = stream(timeout=50)
    unstarted.clock_reset(10)
    assert unstarted.stale('b', 10**9) is False                       # not started: never
