"""
Frame scheduling of a plant that runs in step with a clock, without ROS.

Frame ``n`` of a plant is due at ``anchor + n * period`` on the clock the
plant follows (integer nanoseconds, as ROS keeps time, so that a long run
accumulates no rounding).  At each wake-up the caller asks
:meth:`FrameScheduler.due` which frames are due at ``now`` and runs them in
order; a late wake-up therefore runs the frames it missed (catch-up) and the
series of frames stays complete and evenly spaced.

- **Catch-up limit and slip.**  When more than ``max_catch_up`` frames are
  due at once, only the last ``max_catch_up`` of them run; the anchor moves
  forward by the number of frames dropped (a *slip*), so the simulated time
  loses that much against the clock.  The anchor moves by whole frames, so
  the frame grid keeps its phase.  A caller following a simulated clock
  passes ``slip=False`` and runs every due frame.
- **Pause.**  A paused scheduler has nothing due and counts nothing late;
  :meth:`FrameScheduler.resume` re-anchors so that the next frame is due at
  the moment of resuming: no burst of catch-up frames.
- **Clock going backwards.**  A reading earlier than the previous one (a
  simulated clock restarted, the system clock set back) re-anchors so that
  the next frame is due at once; :attr:`Due.backward` reports it.

The frame indices keep counting through slips, pauses and backward jumps;
only the mapping of frames to clock times changes.  Nothing here reads a
clock: the caller passes ``now``.
"""

from dataclasses import dataclass
import numbers


@dataclass(frozen=True)
class Due:
    """
    The frames due at one wake-up.

    Attributes
    ----------
    first : int
        Index of the first frame to run.
    count : int
        Number of frames to run now, ``first, first + 1, ...``.
    lateness : int
        ``now`` minus the time the first of them was due [ns] (before any
        slip moved the anchor); 0 when nothing is due.
    dropped : int
        Frames skipped by a slip at this wake-up.
    backward : bool
        Whether the clock went backwards and the scheduler re-anchored.

    """

    first: int
    count: int
    lateness: int = 0
    dropped: int = 0
    backward: bool = False

    @property
    def frames(self):
        """Return the indices of the frames to run, in order."""
        return range(self.first, self.first + self.count)


def _positive_int(name, value):
    """Return ``value`` if it is an integer >= 1, else raise ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f'{name} = {value!r} is not allowed: an integer >= 1')
    return int(value)


class FrameScheduler:
    """
    Which frames are due when, for a frame period in nanoseconds.

    Parameters
    ----------
    period : int
        Frame period [ns], >= 1.
    max_catch_up : int
        Most frames one wake-up runs before the rest are dropped (a slip).

    Notes
    -----
    Until :meth:`start` the scheduler is not started and nothing is due.

    """

    def __init__(self, period, max_catch_up=10):
        self.period = _positive_int('period', period)
        self.max_catch_up = max_catch_up
        self.anchor = None
        self.next_frame = 0
        self.paused = False
        self._last_now = None

    @property
    def max_catch_up(self):
        """Return the most frames one wake-up runs."""
        return self._max_catch_up

    @max_catch_up.setter
    def max_catch_up(self, value):
        """Set the most frames one wake-up runs (an integer >= 1)."""
        self._max_catch_up = _positive_int('max_catch_up', value)

    @property
    def started(self):
        """Whether the scheduler has an anchor."""
        return self.anchor is not None

    def stamp(self, frame):
        """Return the time frame ``frame`` is (or was) due at [ns]."""
        if self.anchor is None:
            raise RuntimeError('the scheduler is not started')
        return self.anchor + frame * self.period

    def progress(self, now):
        """
        Return how far the frames have got at ``now`` [ns], in frames (a float).

        The last frame run counts from its due time for at most one period:
        ``(next_frame - 1) + min(max((now - due) / period, 0), 1)``.  While
        the frames keep up this advances with the clock; it stands still
        when paused and falls behind by the frames a slip drops, so its rate
        is the real-time factor.  Before the first frame it is ``next_frame``.
        """
        last = self.next_frame - 1
        if not self.started or last < 0:
            return float(self.next_frame)
        fraction = (int(now) - self.stamp(last)) / self.period
        return last + min(max(fraction, 0.0), 1.0)

    def restart(self, frame=0):
        """Forget the anchor; the next frame is ``frame`` once :meth:`start` is called."""
        self.anchor = None
        self.next_frame = int(frame)
        self._last_now = None

    def start(self, now):
        """Anchor the frames so that the next frame is due at ``now`` [ns]."""
        self.anchor = int(now) - self.next_frame * self.period
        self._last_now = int(now)

    def pause(self):
        """Stop: nothing is due until :meth:`resume`."""
        self.paused = True

    def resume(self, now):
        """Continue; when started, the next frame is due at ``now`` [ns] (no catch-up)."""
        self.paused = False
        if self.started:
            self.start(now)

    def due(self, now, slip=True):
        """
        Return the frames due at ``now`` and count them as run.

        Parameters
        ----------
        now : int
            The clock's reading [ns].
        slip : bool
            Drop frames beyond ``max_catch_up`` (real time); with False every
            due frame runs (a simulated clock).

        Returns
        -------
        Due
            The frames to run now; nothing when paused or not started.

        """
        now = int(now)
        if self.paused or not self.started:
            return Due(self.next_frame, 0)
        if now < self._last_now:
            self.start(now)
            self.next_frame += 1
            return Due(self.next_frame - 1, 1, backward=True)
        self._last_now = now
        elapsed = now - self.anchor
        if elapsed < self.next_frame * self.period:
            return Due(self.next_frame, 0)
        count = elapsed // self.period - self.next_frame + 1
        lateness = now - self.stamp(self.next_frame)
        dropped = 0
        if slip and count > self.max_catch_up:
            dropped = count - self.max_catch_up
            self.anchor += dropped * self.period
            count = self.max_catch_up
        first = self.next_frame
        self.next_frame += count
        return Due(first, count, lateness, dropped)
