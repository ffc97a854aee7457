"""
The signal node's behaviour without ROS: a profile's value at a time, its cadence.

:class:`SignalCore` holds the ``profile`` and ``sample_time`` of the node
(:mod:`dynsim_ros.settings.signal_source`): :meth:`SignalCore.at` is the value
published at a time since the start, :attr:`SignalCore.cadence` when it is
published, :meth:`SignalCore.status` the node's status.  The ``signal`` node
and ``loop --offline`` both drive it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TYPE_CHECKING

from dynsim_ros.cores.base import Cadence, Status
from dynsim_ros.params.spec import validate_all
from dynsim_ros.runtime.diagnostics import OK, SignalKeys
from dynsim_ros.settings.signal_source import NODE_PARAMETERS, profile_signal

if TYPE_CHECKING:  # imported for the annotations only
    from dynsim_ros.numerics.signals import Signal

_NAMES = tuple(p.name for p in NODE_PARAMETERS)


class SignalCore:
    """
    The signal node's decisions.

    Parameters
    ----------
    values : mapping
        Parameter values by name; other names are ignored, missing ones take
        their defaults.

    Raises
    ------
    dynsim_ros.params.spec.ParameterError
        For a bad ``profile`` or ``sample_time``.

    """

    def __init__(self, values: Mapping[str, Any]) -> None:
        params = validate_all(NODE_PARAMETERS, {k: v for k, v in values.items() if k in _NAMES})
        self.signal: Signal = profile_signal(params['profile'])
        self.cadence = Cadence(params['sample_time'])
        self.value: float | None = None
        self.published = 0

    @staticmethod
    def check(values: Mapping[str, Any]) -> None:
        """Raise ``ValueError`` for values the node refuses (a bad ``profile``)."""
        profile_signal(values['profile'])

    def change(self, changed: Mapping[str, Any]) -> None:
        """Apply accepted run-time changes (a new ``profile``)."""
        if 'profile' in changed:
            self.signal = profile_signal(changed['profile'])

    def at(self, t: float) -> float:
        """Return the value published at ``t`` [s since the start], and count it."""
        self.value = float(self.signal(t))
        self.published += 1
        return self.value

    def status(self) -> Status:
        """Return the node's ``(level, message, values)`` (always OK: it cannot fail)."""
        k = SignalKeys
        return OK, 'publishing' if self.published else 'starting', {
            k.PROFILE: self.signal.spec, k.SAMPLE_TIME: self.cadence.period,
            k.VALUE: self.value, k.PUBLISHED: self.published}
