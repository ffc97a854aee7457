"""
What the node cores share: when a node acts, which inputs count, what is said.

A node's :class:`Cadence` gives its period for a timer (seconds), for the
lockstep follower (whole nanoseconds, :func:`dynsim_ros.runtime.clock.to_ns`)
and for the offline loop (a whole number of plant frames).
"""

import math

from dynsim_ros.runtime.clock import to_ns


def finite(value):
    """Return whether an input value (a message's) is a finite number."""
    return isinstance(value, (int, float)) and math.isfinite(value)


def note_interval(intervals, t_ns, log):
    """Note an event-triggered input at ``t_ns`` in ``intervals``; say a mismatch once."""
    mismatch = intervals.add(t_ns)
    if mismatch:
        log.warning(mismatch)


class Silent:
    """A log that says nothing (the offline loop's): ``info(text)``, ``warning(text)``."""

    def info(self, text):
        """Say nothing."""

    def warning(self, text):
        """Say nothing."""


class Cadence:
    """
    A node's period.

    Parameters
    ----------
    sample_time : float
        The node's ``sample_time`` [s].

    """

    def __init__(self, sample_time):
        self.period = float(sample_time)
        self.period_ns = to_ns(self.period)

    def frames(self, step):
        """Return the period in frames of ``step`` [s] (at least one)."""
        return max(1, round(self.period / step))

    def due(self, frame, step):
        """Return whether the node acts at frame ``frame`` of a grid of ``step`` [s]."""
        return frame % self.frames(step) == 0

    def tick(self, elapsed):
        """Return whether ``elapsed`` [ns since the start] is one of the node's ticks."""
        return elapsed % self.period_ns == 0
