"""
The controller node's behaviour without ROS: when it computes, what it commands.

:class:`ControllerCore` wraps a :mod:`dynsim_ros.control` controller with the
node's own settings (:mod:`dynsim_ros.settings.controller`): the measurement
it keeps (finite values only) and its age, the setpoint (profile, topic or
``initial_setpoint``), the action at each sample (``waiting`` for the first
measurement: ``failsafe_command``; a stale measurement: ``stale_action``;
else ``control``), the event trigger (compute on each measurement, its
interval checked against ``sample_time``), retuning and the node's status.
The ``controller`` node and ``loop --offline`` both drive it; times are
seconds since the start, or whole nanoseconds on the node clock.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TYPE_CHECKING

from dynsim_ros.control import controller_class
from dynsim_ros.cores.base import Cadence, finite, Log, note_interval, Silent, Status
from dynsim_ros.params.spec import validate_all
from dynsim_ros.runtime.diagnostics import CONTROLLER, ControllerKeys, ERROR, OK, WARN
from dynsim_ros.runtime.event_interval import EventIntervals, status_values
from dynsim_ros.settings.controller import NODE_PARAMETERS, setpoint_signal, TYPE_PARAMETER
from dynsim_ros.settings.trigger import event_triggered

if TYPE_CHECKING:  # imported for the annotations only
    from dynsim_ros.control.base import Controller
    from dynsim_ros.numerics.signals import Signal

#: The actions besides ``stale_action``'s (``hold``, ``failsafe``).
WAITING, CONTROL = 'waiting', 'control'


def controller_type(values: Mapping[str, Any]) -> str:
    """Return the controller type of a mapping of parameter values (default ``pid``)."""
    return TYPE_PARAMETER.validate(values.get('type', TYPE_PARAMETER.default))


class ControllerCore:
    """
    The controller node's decisions.

    Parameters
    ----------
    values : mapping
        Parameter values by name (``type``, the controller's and the
        node's); other names are ignored, missing ones take their defaults.
    log : object, optional
        Has ``info(text)`` and ``warning(text)`` (e.g. a node's logger):
        retuning, the changes of action and the event-interval mismatch are
        said there.
    start_ns : int
        When the node started [ns on its clock], for the command rate.

    Raises
    ------
    ValueError
        For an unknown type, or a value or combination the node refuses.

    """

    def __init__(self, values: Mapping[str, Any], log: Log | None = None,
                 start_ns: int = 0) -> None:
        self.type: str = controller_type(values)
        cls = controller_class(self.type)
        self.names = tuple(p.name for p in cls.parameters)
        specs = tuple(cls.parameters) + NODE_PARAMETERS
        known = {p.name for p in specs}
        self.params = validate_all(specs, {k: v for k, v in values.items() if k in known})
        self.controller: Controller = cls(**{n: self.params[n] for n in self.names})
        self.profile: Signal | None = setpoint_signal(self.params['setpoint_profile'])
        self.event = event_triggered(self.params)
        self.cadence = Cadence(self.controller.sample_time)
        self.intervals = EventIntervals(self.cadence.period, CONTROLLER) if self.event else None
        self._log: Log = Silent() if log is None else log
        self.measurement: float | None = None
        self.measurement_ns: int | None = None
        self.topic_setpoint: float | None = None
        self.setpoint: float = self.params['initial_setpoint']
        self.command: float = self.params['failsafe_command']
        self.action = WAITING
        self.counts = {'commands': 0, 'saturated': 0, 'rejected_measurements': 0,
                       'rejected_setpoints': 0}
        self._diag_last = (start_ns, 0)

    @staticmethod
    def check(type_name: str, values: Mapping[str, Any]) -> None:
        """Raise ``ValueError`` for values a ``type_name`` controller node refuses."""
        cls = controller_class(type_name)
        cls.check({p.name: values[p.name] for p in cls.parameters})
        setpoint_signal(values['setpoint_profile'])

    def change(self, changed: Mapping[str, Any]) -> None:
        """Apply accepted run-time changes: retune the controller, switch the profile."""
        self.params.update({k: v for k, v in changed.items() if k in self.params})
        tuning = {n: v for n, v in changed.items() if n in self.names}
        if tuning:
            self.controller.retune(**tuning)
            self._log.info('retuned: ' + ', '.join(
                f'{n}={v!r}' for n, v in sorted(tuning.items())))
        if 'setpoint_profile' in changed:
            self.profile = setpoint_signal(changed['setpoint_profile'])

    # Inputs -----------------------------------------------------------------

    def accept(self, kind: str, value: object) -> bool:
        """Return whether a ``kind`` (``measurement``, ``setpoint``) value is finite; count it."""
        if finite(value):
            return True
        self.counts[f'rejected_{kind}s'] += 1
        return False

    def measure(self, value: float, t_ns: int) -> bool:
        """Keep a measurement that arrived at ``t_ns`` if finite; return whether it was kept."""
        if not self.accept('measurement', value):
            return False
        self.measurement = value
        self.measurement_ns = t_ns
        return True

    def arrived(self, value: float, t_ns: int) -> bool:
        """Take a measurement that arrived at ``t_ns``; return whether the trigger computes now."""
        if not self.measure(value, t_ns) or not self.event:
            return False
        self.note_interval(t_ns)
        return True

    def note_interval(self, t_ns: int) -> None:
        """Event trigger: note a measurement computed on at ``t_ns``; say a mismatch once."""
        note_interval(self.intervals, t_ns, self._log)

    def take_setpoint(self, value: float) -> bool:
        """
        Keep a finite setpoint from the topic (ignored while a profile is in use).

        Returns False when it was refused and counted (not finite).
        """
        if self.profile is not None:
            return True
        if not self.accept('setpoint', value):
            return False
        self.topic_setpoint = value
        return True

    # Decisions --------------------------------------------------------------

    def age(self, now_ns: int) -> float | None:
        """Return the age of the last measurement at ``now_ns`` [s], or None before one."""
        return None if self.measurement_ns is None else (now_ns - self.measurement_ns) * 1e-9

    def stale(self, age: float | None) -> bool:
        """Return whether the measurement is stale: older than ``measurement_timeout``."""
        timeout = self.params['measurement_timeout']
        return age is not None and timeout > 0.0 and age > timeout

    def watch_due(self, age: float | None) -> bool:
        """Event trigger's timer: return whether it samples (no measurement, or a stale one)."""
        return age is None or self.stale(age)

    def event_computes(self, fresh: bool, tick: bool) -> bool:
        """
        Event trigger on instants: return whether an instant computes.

        On a ``fresh`` measurement of the instant; before the first one at
        the ``sample_time`` ticks (``tick``), commanding the failsafe value.
        """
        return fresh or (tick and self.measurement is None)

    def setpoint_at(self, t: float) -> float:
        """Return (and keep) the setpoint at ``t`` [s since the start]."""
        if self.profile is not None:
            self.setpoint = self.profile(t)
        elif self.topic_setpoint is not None:
            self.setpoint = self.topic_setpoint
        else:
            self.setpoint = self.params['initial_setpoint']
        return self.setpoint

    def _decide(self, age: float | None) -> tuple[str, float]:
        """Return ``(action, command)`` for a measurement ``age`` [s] old (None: none yet)."""
        failsafe = self.params['failsafe_command']
        if age is None:
            return WAITING, failsafe
        if self.stale(age):
            action = self.params['stale_action']
            return action, self.command if action == 'hold' else failsafe
        command = self.controller.update(self.setpoint, self.measurement)
        if self.controller.saturated:
            self.counts['saturated'] += 1
        return CONTROL, command

    def sample(self, t: float, age: float | None) -> float:
        """
        One sample at ``t`` [s since the start], the measurement ``age`` [s] old.

        Returns
        -------
        float
            The command to publish (the setpoint in force is :attr:`setpoint`).

        """
        self.setpoint_at(t)
        action, command = self._decide(age)
        if action != self.action:
            self._say_transition(action, age)
        self.action = action
        self.command = float(command)
        self.counts['commands'] += 1
        return self.command

    def _failsafe_text(self, action: str) -> str:
        """Return what the node publishes with a stale measurement (``action``), in words."""
        return ('holding the last command' if action == 'hold' else
                f"publishing failsafe_command {self.params['failsafe_command']:g}")

    def _say_transition(self, action: str, age: float | None) -> None:
        """Say when the node starts or stops controlling."""
        if action == CONTROL:
            self._log.info('measurement received: controlling')
        elif action != WAITING:
            self._log.warning(f'measurement stale ({age:.3f} s old > measurement_timeout '
                              f"{self.params['measurement_timeout']:g} s): "
                              + self._failsafe_text(action))

    # Status -----------------------------------------------------------------

    def interval_problem(self) -> str:
        """Return the event trigger's interval mismatch in one line, or ''."""
        return '' if self.intervals is None else self.intervals.message()

    def _level_message(self, age: float | None) -> tuple[int, str]:
        """Return the status level and message of the current action."""
        if self.action == WAITING:
            level, message = WARN, ('no measurement yet: publishing failsafe_command '
                                    f"{self.params['failsafe_command']:g}")
        elif self.action in ('hold', 'failsafe'):
            level = ERROR
            message = f'measurement stale ({age:.3f} s old): {self._failsafe_text(self.action)}'
        else:
            level = OK
            message = 'controlling' + (' (command saturated)'
                                       if self.controller.saturated else '')
        if self.interval_problem():
            level = max(level, WARN)
            message = f'{message}; {self.interval_problem()}'
        return level, message

    def status(self, now_ns: int, age: float | None) -> Status:
        """Return the ``(level, message, values)`` at ``now_ns`` (measurement ``age`` [s])."""
        last_ns, last_count = self._diag_last
        elapsed = (now_ns - last_ns) * 1e-9
        rate = (self.counts['commands'] - last_count) / elapsed if elapsed > 0.0 else 0.0
        self._diag_last = (now_ns, self.counts['commands'])
        level, message = self._level_message(age)
        k, p = ControllerKeys, self.params
        return level, message, {
            k.TYPE: self.type,
            k.SAMPLE_TIME: f'{self.controller.sample_time:g}',
            k.COMMAND_RATE: f'{rate:.3f}',
            k.COMMANDS_PUBLISHED: self.counts['commands'],
            k.COMMAND: f'{self.command:.9g}',
            k.SETPOINT: f'{self.setpoint:.9g}',
            k.SETPOINT_SOURCE: 'profile' if self.profile is not None else 'topic',
            k.MEASUREMENT_AGE: 'none' if age is None else f'{age:.3f}',
            k.MEASUREMENT_TIMEOUT: f"{p['measurement_timeout']:g}",
            k.STALE: self.action in ('hold', 'failsafe'),
            k.STALE_ACTION: p['stale_action'],
            k.ACTION: self.action,
            k.SATURATED_COMMANDS: self.counts['saturated'],
            k.REJECTED_MEASUREMENTS: self.counts['rejected_measurements'],
            k.REJECTED_SETPOINTS: self.counts['rejected_setpoints'],
            **status_values(self.intervals, k),
        }
