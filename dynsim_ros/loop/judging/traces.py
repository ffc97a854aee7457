"""
The signals of one closed-loop run, offline or online, in one form.

A :class:`Trace` holds time series ``(t, value)`` of the loop's signals on
one time axis [s]: the controlled plant output at the plant's frame times,
and the setpoint, measurement, command and disturbance at the times they
were made (offline) or arrived at the monitor (online).  The evaluation
reads only a trace, so offline and online runs are judged by the same code.
"""

from dataclasses import dataclass, field

import numpy as np

#: Two times of a trace closer than this are the same instant [s]: a sample at
#: most this much after a row's time, or a window's end, counts as at it.
TIME_TOLERANCE = 1e-9


@dataclass
class Series:
    """
    One signal: sample times [s] and values, both float arrays.

    Attributes
    ----------
    t, v : numpy.ndarray
        Times and values, in arrival order.

    """

    t: np.ndarray
    v: np.ndarray

    @classmethod
    def of(cls, pairs):
        """Return a Series from ``(t, v)`` pairs."""
        pairs = list(pairs)
        if not pairs:
            return cls(np.empty(0), np.empty(0))
        arr = np.asarray(pairs, dtype=float)
        return cls(arr[:, 0].copy(), arr[:, 1].copy())

    def __len__(self):
        """Return the number of samples."""
        return int(self.t.size)

    def between(self, start, end):
        """Return the samples with ``start <= t <= end``."""
        k = (self.t >= start) & (self.t <= end)
        return Series(self.t[k], self.v[k])


@dataclass
class Trace:
    """
    The recorded signals of one run.

    Attributes
    ----------
    mode : str
        ``offline`` or ``online``.
    output : Series
        The controlled plant output at the plant's frame times.
    setpoint, measurement, command : Series
        As produced (offline) or received (online).
    disturbance : Series or None
        The disturbance input, for a disturbance scenario.
    note : str
        How the signals were obtained (transport model, clocks).
    extra : dict
        Mode-specific data (online: frame stamps, arrival times, diagnostics).

    """

    mode: str
    output: Series
    setpoint: Series
    measurement: Series
    command: Series
    disturbance: Series = None
    note: str = ''
    extra: dict = field(default_factory=dict)

    def step_time(self, step):
        """
        Return when the judged step happened: the first sample at its final value.

        Parameters
        ----------
        step : dynsim_ros.loop.scenario.Step
            The scenario's step; its ``topic`` says which series carries it.

        Returns
        -------
        float or None
            The time of the first sample of the step series whose value is
            nearer the final than the initial value; None if there is none.

        """
        series = self.disturbance if step.kind == 'disturbance' else self.setpoint
        if series is None or not len(series):
            return None
        after = np.abs(series.v - step.final) < np.abs(series.v - step.initial)
        hits = np.nonzero(after)[0]
        return float(series.t[hits[0]]) if hits.size else None

    def first_value(self, step):
        """Return the first recorded value of the step's series, or None."""
        series = self.disturbance if step.kind == 'disturbance' else self.setpoint
        if series is None or not len(series):
            return None
        return float(series.v[0])
