"""
The sensor node's behaviour without ROS: what it samples, when, and its status.

:class:`SensorCore` wraps the :class:`dynsim_ros.sensors.SensorModel` with the
node's own settings (:mod:`dynsim_ros.settings.sensor`): the input it keeps
(finite samples only), its trigger (every ``sample_time``, or each input
sample with ``trigger: event``, whose interval is checked against
``sample_time``, :mod:`dynsim_ros.runtime.event_interval`), the
measurements it publishes and counts, the fault it reports and its status.
The ``sensor`` node and ``loop --offline`` both drive it; times are whole
nanoseconds on the node clock.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from dynsim_ros.cores.base import Cadence, finite, Log, note_interval, Silent, Status
from dynsim_ros.params.spec import validate_all
from dynsim_ros.runtime.diagnostics import NOT_AVAILABLE, OK, SENSOR, SensorKeys, WARN
from dynsim_ros.runtime.event_interval import EventIntervals, status_values
from dynsim_ros.sensors.sensor_model import SensorModel
from dynsim_ros.settings.sensor import NODE_PARAMETERS
from dynsim_ros.settings.trigger import event_triggered

_MODEL_NAMES = tuple(p.name for p in SensorModel.parameters)
_NODE_NAMES = tuple(p.name for p in NODE_PARAMETERS)


def model_values(values: Mapping[str, Any]) -> dict[str, Any]:
    """Return the sensor model's share of a mapping of parameter values."""
    return {k: v for k, v in values.items() if k in _MODEL_NAMES}


class SensorCore:
    """
    The sensor node's decisions.

    Parameters
    ----------
    values : mapping
        Parameter values by name (the model's and the node's); other names
        are ignored, missing ones take their defaults.
    log : object, optional
        Has ``info(text)`` and ``warning(text)`` (e.g. a node's logger): the
        fault changes and the event-interval mismatch are said there.
    now : float
        The time of the start [s], from which a fault given at start runs.

    Raises
    ------
    dynsim_ros.params.spec.ParameterError
        For a value or combination the sensor refuses.

    """

    def __init__(self, values: Mapping[str, Any], log: Log | None = None,
                 now: float = 0.0) -> None:
        # The node's own settings (stale_timeout, trigger), the model's in model.params.
        self.settings = validate_all(NODE_PARAMETERS, {k: v for k, v in values.items()
                                                       if k in _NODE_NAMES})
        self.model = SensorModel(**model_values(values))
        self.event = event_triggered(self.settings)
        self.cadence = Cadence(self.model.params['sample_time'])
        self.intervals = EventIntervals(self.cadence.period, SENSOR) if self.event else None
        self._log: Log = Silent() if log is None else log
        self.latest: float | None = None
        self.last_input_ns: int | None = None
        self.fault_since: float | None = None
        self.received = self.rejected = self.published = 0
        self._rejected_reported = 0
        self._report: tuple[int, int] | None = None
        self.note_fault('none', now)

    @staticmethod
    def check(values: Mapping[str, Any]) -> None:
        """Raise ``ValueError`` for a combination of values the sensor model refuses."""
        SensorModel.validate(model_values(values))

    # Parameters and faults --------------------------------------------------

    def change(self, changed: Mapping[str, Any], now: float) -> None:
        """Apply accepted run-time changes at ``now`` [s] (the next sample on)."""
        before = self.model.params['fault']
        self.settings.update({k: v for k, v in changed.items() if k in _NODE_NAMES})
        values = model_values(changed)
        if values:
            self.model.update(**values)
        self.note_fault(before, now)

    def note_fault(self, before: str, now: float) -> None:
        """Say a change of the fault from ``before`` once and note when it began."""
        kind = self.model.params['fault']
        if kind == before:
            return
        self.fault_since = None if kind == 'none' else now
        if kind == 'none':
            self._log.info(f"sensor fault '{before}' cleared at t = {now:.6g} s")
        else:
            self._log.warning(f'sensor fault: {self.fault_description()}')

    def fault_description(self) -> str:
        """Return the sensor fault in force, e.g. ``drift 0.01/s since t = 3 s``, or ``none``."""
        p = self.model.params
        kind = p['fault']
        if kind == 'none':
            return 'none'
        detail = {'offset': f" {p['fault_offset']:g}",
                  'drift': f" {p['fault_drift_rate']:g}/s", 'gain': f" x{p['fault_gain']:g}",
                  'noise': f" stddev {p['fault_noise_stddev']:g}",
                  'spike': f" {p['fault_spike']:g}"}.get(kind, '')
        return f'{kind}{detail} since t = {self.fault_since:.6g} s'

    # Sampling ---------------------------------------------------------------

    def accept(self, x: object, t_ns: int) -> bool:
        """Keep the input sample ``x`` that arrived at ``t_ns`` if finite; count it."""
        if not finite(x):
            self.rejected += 1
            return False
        self.latest = float(x)
        self.last_input_ns = t_ns
        self.received += 1
        return True

    def note_interval(self, t_ns: int) -> None:
        """Event trigger: note an input sample taken at ``t_ns``; say a mismatch once."""
        note_interval(self.intervals, t_ns, self._log)

    def _measure(self, x: float) -> float | None:
        """Return the model's measurement of ``x`` (None: none at this sample); count it."""
        value = self.model.sample(x)
        if value is not None:
            self.published += 1
        return value

    def sample_latest(self) -> float | None:
        """Return the timer tick's measurement of the latest input (None: none to publish)."""
        return None if self.latest is None else self._measure(self.latest)

    def sample_event(self, t_ns: int) -> float | None:
        """Event trigger: the input accepted at ``t_ns`` is sampled at once."""
        self.note_interval(t_ns)
        return self.sample_latest()

    def sample_at(self, x: float | None, t_ns: int) -> float | None:
        """
        Return the measurement of the input sample ``x`` of the instant ``t_ns``.

        The lockstep node's and the offline loop's sample: None when there is
        no sample (``x`` None), it is not finite, or the model reports none
        (dropout, delay line filling).
        """
        if not finite(x):
            return None
        if self.intervals is not None:
            self.note_interval(t_ns)
        return self._measure(float(x))

    # Status -----------------------------------------------------------------

    def stale_timeout(self) -> float:
        """Return the input age [s] beyond which the input is stale."""
        timeout = self.settings['stale_timeout']
        return timeout if timeout > 0.0 else 3.0 * self.cadence.period

    def interval_problem(self) -> str:
        """Return the event trigger's interval mismatch in one line, or ''."""
        return '' if self.intervals is None else self.intervals.message()

    def _rate(self, now_ns: int) -> float | None:
        """Return the publish rate [1/s] since the last status (None the first time)."""
        rate = None
        if self._report is not None:
            elapsed = (now_ns - self._report[0]) * 1e-9
            if elapsed > 0.0:
                rate = (self.published - self._report[1]) / elapsed
        self._report = (now_ns, self.published)
        return rate

    def _problems(self, age: float | None, stale: bool) -> list[str]:
        """Return the status problems (fault first), noting the rejections reported."""
        new_rejected = self.rejected - self._rejected_reported
        self._rejected_reported = self.rejected
        problems = []
        if age is None:
            problems.append('no input received yet')
        elif stale:
            problems.append(f'input stale ({age:.3g} s old)')
        if new_rejected:
            problems.append(f'{new_rejected} non-finite input sample(s) ignored')
        if self.model.params['fault'] != 'none':
            problems.insert(0, f'sensor fault: {self.fault_description()}')
        if self.interval_problem():
            problems.append(self.interval_problem())
        return problems

    def status(self, now_ns: int) -> Status:
        """Return the node's ``(level, message, values)`` at ``now_ns``."""
        rate = self._rate(now_ns)
        age = None if self.last_input_ns is None else \
            max((now_ns - self.last_input_ns) * 1e-9, 0.0)
        timeout = self.stale_timeout()
        stale = age is None or age > timeout
        problems = self._problems(age, stale)
        k = SensorKeys
        values = {
            k.PUBLISH_RATE: NOT_AVAILABLE if rate is None else f'{rate:.4g}',
            k.EXPECTED_RATE: f'{1.0 / self.cadence.period:.4g}',
            k.INPUT_AGE: NOT_AVAILABLE if age is None else f'{age:.4g}',
            k.STALE: stale,
            k.STALE_TIMEOUT: f'{timeout:.4g}',
            k.INPUTS_RECEIVED: self.received,
            k.SAMPLES: self.model.samples,
            k.PUBLISHED: self.published,
            k.DROPPED: self.model.dropped,
            k.REJECTED: self.rejected,
            k.FAULT: self.fault_description(),
            k.SUPPRESSED: self.model.fault.suppressed,
            **status_values(self.intervals, k),
        }
        return WARN if problems else OK, '; '.join(problems) or 'measuring', values
