"""
Timing statistics of a plant running in step with a clock, without ROS.

:class:`TimingStats` counts what the scheduler reports
(:class:`dynsim_ros.runtime.scheduling.Due`): frames run, late wake-ups, catch-up
frames, slips and backward clock jumps, and keeps the lateness of the last
``window`` wake-ups and the compute time of the last ``window`` frames for
percentiles.  It also measures the real-time factor over a monitoring window
(simulated seconds per clock second) from the simulated *position* the
caller passes, see :meth:`dynsim_ros.runtime.scheduling.FrameScheduler.progress`.
"""

from collections import deque
from dataclasses import dataclass

import numpy as np

#: A wake-up later than this fraction of a frame period counts as late.
LATE_FRACTION = 0.5


class TimingStats:
    """
    Counters and recent timing of one plant.

    Parameters
    ----------
    period : float
        Frame period [s].
    window : int
        Number of recent wake-ups and frames kept for the percentiles.

    """

    def __init__(self, period, window=1000):
        self.period = float(period)
        self.frames = 0
        self.late_callbacks = 0
        self.catch_up_frames = 0
        self.slips = 0
        self.dropped_frames = 0
        self.backward_jumps = 0
        self._lateness = deque(maxlen=window)
        self._compute = deque(maxlen=window)
        self.window_slips = 0
        self.window_backward_jumps = 0
        self._window_start = None

    def record_due(self, due):
        """Count one wake-up's :class:`dynsim_ros.runtime.scheduling.Due`."""
        if due.backward:
            self.backward_jumps += 1
            self.window_backward_jumps += 1
        if due.dropped:
            self.slips += 1
            self.window_slips += 1
            self.dropped_frames += due.dropped
        if due.count and not due.backward:
            lateness = due.lateness * 1e-9
            self._lateness.append(lateness)
            if lateness > LATE_FRACTION * self.period:
                self.late_callbacks += 1
            self.catch_up_frames += due.count - 1

    def record_frame(self, compute):
        """Count one frame run, whose step took ``compute`` seconds."""
        self.frames += 1
        self._compute.append(float(compute))

    def lateness(self):
        """Return ``(p50, p99, max)`` of the recent wake-up lateness [s], or None."""
        if not self._lateness:
            return None
        values = np.fromiter(self._lateness, float)
        p50, p99 = np.percentile(values, [50.0, 99.0])
        return float(p50), float(p99), float(values.max())

    def compute(self):
        """Return ``(mean, max)`` of the recent compute time per frame [s], or None."""
        if not self._compute:
            return None
        values = np.fromiter(self._compute, float)
        return float(values.mean()), float(values.max())

    def restart_window(self, now=None, position=None):
        """
        Start a new monitoring window at clock time ``now`` [s].

        ``position`` is the simulated time [s] reached at ``now``; without
        them the next :meth:`close_window` only starts a window.
        """
        self.window_slips = 0
        self.window_backward_jumps = 0
        self._window_start = None if now is None else (float(now), float(position))

    def close_window(self, now, position):
        """
        End the monitoring window at ``now`` [s] and start the next one.

        Parameters
        ----------
        now : float
            Clock time [s].
        position : float
            Simulated time reached at ``now`` [s].

        Returns
        -------
        Window
            The real-time factor (simulated seconds per clock second; None
            when there was no window or the clock did not advance) and the
            slips and backward clock jumps of the window.

        """
        start = self._window_start
        rtf = None
        if start is not None and now > start[0]:
            rtf = (position - start[1]) / (now - start[0])
        window = Window(rtf, self.window_slips, self.window_backward_jumps)
        self.restart_window(now, position)
        return window


@dataclass(frozen=True)
class Window:
    """
    One monitoring window of :class:`TimingStats`.

    Attributes
    ----------
    real_time_factor : float or None
        Simulated seconds per clock second, None when not measurable.
    slips : int
        Slips in the window.
    backward_jumps : int
        Backward clock jumps in the window.

    """

    real_time_factor: object
    slips: int
    backward_jumps: int
