"""
The signal node's behaviour without ROS: a profile's value at a time, its cadence.

:class:`SignalCore` holds the ``profile`` and ``sample_time`` of the node
(:mod:`dynsim_ros.settings.signal_source`): :meth:`SignalCore.at` is the value
published at a time since the start, :attr:`SignalCore.cadence` when it is
published, :meth:`SignalCore.status` the node's status.  The ``signal`` node
and ``loop --offline`` both drive it.
"""

from dynsim_ros.cores.base import Cadence
from dynsim_ros.params.spec import validate_all
from dynsim_ros.runtime.diagnostics import OK, SignalKeys
from dynsim_ros.settings.signal_source import NODE_PARAMETERS, profile_signal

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

    def __init__(self, values):
        params = validate_all(NODE_PARAMETERS, {k: v for k, v in values.items() if k in _NAMES})
        self.signal = profile_signal(params['profile'])
        self.cadence = Cadence(params['sample_time'])
        self.value = None
        self.published = 0

    @staticmethod
    def check(values):
        """Raise ``ValueError`` for values the node refuses (a bad ``profile``)."""
        profile_signal(values['profile'])

    def change(self, changed):
        """Apply accepted run-time changes (a new ``profile``)."""
        if 'profile' in changed:
            self.signal = profile_signal(changed['profile'])

    def at(self, t):
        """Return the value published at ``t`` [s since the start], and count it."""
        self.value = float(self.signal(t))
        self.published += 1
        return self.value

    def status(self):
        """Return the node's ``(level, message, values)`` (always OK: it cannot fail)."""
        k = SignalKeys
        return OK, 'publishing' if self.published else 'starting', {
            k.PROFILE: self.signal.spec, k.SAMPLE_TIME: self.cadence.period,
            k.VALUE: self.value, k.PUBLISHED: self.published}
