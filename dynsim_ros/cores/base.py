"""
What the node cores share: when a node acts, which inputs count, what is said.

A node's :class:`Cadence` gives its period for a timer (seconds), for the
lockstep follower (whole nanoseconds, :func:`dynsim_ros.runtime.clock.to_ns`)
and for the offline loop (a whole number of plant frames).
"""

from __future__ import annotations

import math
from typing import Protocol, TYPE_CHECKING, TypeAlias, TypeGuard

from dynsim_ros.runtime.clock import to_ns

if TYPE_CHECKING:  # imported for the annotations only
    from dynsim_ros.runtime.event_interval import EventIntervals

#: A node's status: ``(level, message, values)``, the level one of
#: :mod:`dynsim_ros.runtime.diagnostics`' ``OK``, ``WARN``, ``ERROR``.
Status: TypeAlias = tuple[int, str, dict[str, object]]


class Log(Protocol):
    """What a core says things to: ``info(text)``, ``warning(text)`` (a node's logger)."""

    def info(self, text: str, /) -> object:
        """Say ``text``."""

    def warning(self, text: str, /) -> object:
        """Warn with ``text``."""


def finite(value: object) -> TypeGuard[float]:
    """Return whether an input value (a message's) is a finite number."""
    return isinstance(value, (int, float)) and math.isfinite(value)


def note_interval(intervals: EventIntervals | None, t_ns: int, log: Log) -> None:
    """Note an event-triggered input at ``t_ns`` in ``intervals``; say a mismatch once."""
    assert intervals is not None, 'an event-triggered node keeps its intervals'
    mismatch = intervals.add(t_ns)
    if mismatch:
        log.warning(mismatch)


class Silent:
    """A log that says nothing (the offline loop's): ``info(text)``, ``warning(text)``."""

    def info(self, text: str) -> None:
        """Say nothing."""

    def warning(self, text: str) -> None:
        """Say nothing."""


class Cadence:
    """
    A node's period.

    Parameters
    ----------
    sample_time : float
        The node's ``sample_time`` [s].

    """

    def __init__(self, sample_time: float) -> None:
        self.period = float(sample_time)
        self.period_ns: int = to_ns(self.period)

    def frames(self, step: float) -> int:
        """Return the period in frames of ``step`` [s] (at least one)."""
        return max(1, round(self.period / step))

    def due(self, frame: int, step: float) -> bool:
        """Return whether the node acts at frame ``frame`` of a grid of ``step`` [s]."""
        return frame % self.frames(step) == 0

    def tick(self, elapsed: int) -> bool:
        """Return whether ``elapsed`` [ns since the start] is one of the node's ticks."""
        return elapsed % self.period_ns == 0
