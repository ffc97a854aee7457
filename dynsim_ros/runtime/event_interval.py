"""
Whether the inputs of an event-triggered node come every ``sample_time``.

With ``trigger: event`` the sensor samples each input sample and the
controller computes on each measurement, as they arrive; but the sensor's
lag and delay and the controller's discretisation still assume one sample
per ``sample_time``.  :class:`EventIntervals` measures the interval between
the inputs the node acts on (the median of the last :data:`WINDOW`, from
their times on the node clock: exact under simulated time and lockstep) and
says when it differs from ``sample_time`` by more than :data:`TOLERANCE`.
The sensor and controller nodes and the offline loop all use it; the nodes
put it in their status (:mod:`dynsim_ros.runtime.diagnostics`) and ``loop``
reports a mismatch as a problem (``doc/controller.md``, ``doc/sensor.md``).
"""

from collections import deque
import statistics

from dynsim_ros.runtime.diagnostics import text

#: How a mismatch message begins (a node's status message may carry it after others).
PREFIX = "trigger 'event': "

#: Largest relative difference between the measured interval and ``sample_time``.
TOLERANCE = 0.1

#: Intervals the median is taken over; it is known from :data:`MIN_INTERVALS` on.
WINDOW = 20
MIN_INTERVALS = 5


class EventIntervals:
    """
    The measured interval between an event-triggered node's inputs.

    Parameters
    ----------
    sample_time : float
        The node's ``sample_time`` [s].
    role : str
        ``sensor`` or ``controller``, for the message.

    """

    def __init__(self, sample_time: float, role: str):
        self.sample_time = float(sample_time)
        self.role = role
        self._last = None
        self._intervals = deque(maxlen=WINDOW)
        self.reported = False

    def add(self, t_ns: int) -> str:
        """
        Note an input at ``t_ns`` [ns on the node clock]; a time not later is ignored.

        Returns
        -------
        str
            :meth:`message` the first time a mismatch is found (to be said at
            start-up), else ''.

        """
        if self._last is not None and t_ns > self._last:
            self._intervals.append((t_ns - self._last) * 1e-9)
        if self._last is None or t_ns > self._last:
            self._last = t_ns
        if self.reported or not self.mismatch:
            return ''
        self.reported = True
        return self.message()

    def restart(self) -> None:
        """Forget the inputs (the clock went back)."""
        self._last = None
        self._intervals.clear()

    @property
    def measured(self):
        """Return the median interval [s], or None before :data:`MIN_INTERVALS` of them."""
        if len(self._intervals) < MIN_INTERVALS:
            return None
        return statistics.median(self._intervals)

    @property
    def mismatch(self) -> bool:
        """Return whether the measured interval differs from ``sample_time`` beyond tolerance."""
        measured = self.measured
        return measured is not None and \
            abs(measured - self.sample_time) > TOLERANCE * self.sample_time

    def message(self) -> str:
        """Return the mismatch in one line, naming both values and the fix ('' without one)."""
        if not self.mismatch:
            return ''
        what = {'sensor': 'the lag and delay assume', 'controller':
                "the controller's discretisation assumes"}.get(self.role, 'the node assumes')
        return (f'{PREFIX}inputs come every {self.measured:.3g} s but sample_time is '
                f'{self.sample_time:g} s, which {what} (more than {TOLERANCE:.0%} apart): set '
                f'sample_time to {self.measured:.3g}')


def status_values(intervals, keys) -> dict:
    """
    Return a node's status values of its :class:`EventIntervals` (None: timer-triggered).

    ``keys`` is the node's key class (``SensorKeys``, ``ControllerKeys``):
    ``event_interval`` (the measured interval [s], ``n/a`` while unknown or
    with ``trigger: timer``) and ``interval_mismatch``.
    """
    measured = None if intervals is None else intervals.measured
    return {keys.EVENT_INTERVAL: text(measured),
            keys.INTERVAL_MISMATCH: intervals is not None and intervals.mismatch}
