"""
Actuator faults: what reaches the model of a plant input, ROS-free.

An :class:`ActuatorFault` sits between the sample a plant received on one
input and the model; ``apply(u, t)`` returns the value the model gets at
time ``t`` [s].  The kinds (``u`` the received sample, ``y`` what the model
gets, ``y_prev`` its value at the previous call, ``dt`` the time since):

- ``none``: ``y = u``;
- ``stuck``: ``y`` holds the value the actuator had when the fault began
  (the first sample after it, if it had none yet);
- ``saturation``: ``y = clip(u, low, high)``, tighter limits than the
  input's range;
- ``rate_limit``: ``y = y_prev + clip(u - y_prev, -rate dt, rate dt)``,
  starting from the value the actuator had when the fault began;
- ``deadband``: ``y = 0`` for ``|u| <= width``, else ``u - width sign(u)``
  (a dead zone about zero that does not jump at its edges);
- ``loss``: ``y = effectiveness u``, ``effectiveness`` in [0, 1].

The node parameters of input ``<input>`` are :func:`actuator_parameters`:
``<input>.fault`` (the kind), ``<input>.fault_low``, ``<input>.fault_high``,
``<input>.fault_rate``, ``<input>.fault_width`` and
``<input>.fault_effectiveness``; in a parameters file they nest as
``<input>: {fault: stuck, ...}``.
"""

import math

from dynsim_ros.params.spec import NO_LIMIT, Param, ParameterError
import numpy as np

#: The actuator fault kinds, ``none`` first.
ACTUATOR_FAULTS = ('none', 'stuck', 'saturation', 'rate_limit', 'deadband', 'loss')

#: Names of an actuator fault's own parameters (after ``<input>.fault_``).
ACTUATOR_FAULT_KEYS = ('low', 'high', 'rate', 'width', 'effectiveness')


def actuator_parameters(name, unit, low, high):
    """
    Return the fault parameters of input ``name`` (unit ``unit``, range ``[low, high]``).

    ``fault_low`` and ``fault_high`` default to the input's range (an
    infinite end as +-``NO_LIMIT``: ROS doubles must be finite), so a
    saturation fault does nothing until they are set.
    """
    low, high = max(float(low), -NO_LIMIT), min(float(high), NO_LIMIT)
    rate_unit = f'{unit}/s' if unit else '1/s'
    return (
        Param(f'{name}.fault', 'none', f'actuator fault of input {name}', kind='str',
              choices=ACTUATOR_FAULTS),
        Param(f'{name}.fault_low', float(low), f'saturation fault: lowest value of {name}',
              unit=unit),
        Param(f'{name}.fault_high', float(high), f'saturation fault: highest value of {name}',
              unit=unit),
        Param(f'{name}.fault_rate', 1.0, f'rate_limit fault: largest rate of change of {name}',
              unit=rate_unit, minimum=0.0),
        Param(f'{name}.fault_width', 0.0, f'deadband fault: half-width of the dead zone of '
              f'{name} about zero', unit=unit, minimum=0.0),
        Param(f'{name}.fault_effectiveness', 0.5, f'loss fault: fraction of {name} that acts',
              minimum=0.0, maximum=1.0),
    )


def fault_settings(name, values):
    """Return ``(kind, {key: value})`` of input ``name`` from node parameter ``values``."""
    return values[f'{name}.fault'], {k: values[f'{name}.fault_{k}'] for k in ACTUATOR_FAULT_KEYS}


def check_settings(name, kind, settings):
    """Raise ParameterError for settings that cannot work (``fault_low > fault_high``)."""
    if settings['low'] > settings['high']:
        raise ParameterError(f'{name}.fault_high', settings['high'],
                             f"a number >= {name}.fault_low ({settings['low']:g})")


class ActuatorFault:
    """
    The fault of one plant input.

    Parameters
    ----------
    name : str
        The input's name (for messages).

    Attributes
    ----------
    kind : str
        The fault in force (one of ``ACTUATOR_FAULTS``).
    since : float or None
        Time [s] it began (None for ``none``).

    """

    def __init__(self, name):
        self.name = name
        self.kind = 'none'
        self.since = None
        self.settings = {'low': -math.inf, 'high': math.inf, 'rate': 1.0, 'width': 0.0,
                         'effectiveness': 0.5}
        self._held = None        # stuck value / rate limiter state
        self._last = None        # (t, y) of the last call
        self.reset()

    def reset(self):
        """Forget the actuator's history (its value and time); the fault stays."""
        self._last = None
        self._held = None

    def start(self, kind, settings, t):
        """
        Put fault ``kind`` with ``settings`` in force from time ``t`` [s].

        A new kind starts from the actuator's value now; changing only the
        settings of the fault in force keeps its start time and state.
        """
        check_settings(self.name, kind, settings)
        self.settings = dict(settings)
        if kind == self.kind:
            return
        self.kind = kind
        self.since = None if kind == 'none' else float(t)
        self._held = None if self._last is None else self._last[1]

    @property
    def active(self):
        """Return whether a fault other than ``none`` is in force."""
        return self.kind != 'none'

    def describe(self):
        """Return e.g. ``stuck since t = 12.5 s``, or ``none``."""
        if not self.active:
            return 'none'
        s = self.settings
        detail = {'saturation': f" [{s['low']:g}, {s['high']:g}]",
                  'rate_limit': f" {s['rate']:g}/s", 'deadband': f" width {s['width']:g}",
                  'loss': f" effectiveness {s['effectiveness']:g}"}.get(self.kind, '')
        return f'{self.kind}{detail} since t = {self.since:.6g} s'

    def apply(self, u, t):
        """Return the value the model gets for received sample ``u`` at time ``t`` [s]."""
        u = float(u)
        s = self.settings
        kind = self.kind
        if kind == 'stuck':
            if self._held is None:
                self._held = u
            y = self._held
        elif kind == 'saturation':
            y = min(max(u, s['low']), s['high'])
        elif kind == 'rate_limit':
            if self._held is None:
                self._held = u
            dt = 0.0 if self._last is None else max(float(t) - self._last[0], 0.0)
            if self._last is not None and float(t) == self._last[0]:
                y = self._last[1]        # the same instant again: the same value
            else:
                step = s['rate'] * dt
                y = self._held + min(max(u - self._held, -step), step)
            self._held = y
        elif kind == 'deadband':
            w = s['width']
            y = 0.0 if abs(u) <= w else u - math.copysign(w, u)
        elif kind == 'loss':
            y = s['effectiveness'] * u
        else:
            y = u
        self.note(t, y)
        return y

    def note(self, t, y):
        """Note that the model got ``y`` at time ``t`` [s] (the history a fault starts from)."""
        self._last = (float(t), float(y))


class ActuatorFaults:
    """
    The faults of every input of a plant, as one callable.

    ``faults(u, t_ns)`` returns the input vector the model gets for the
    received vector ``u`` at clock time ``t_ns`` [ns].

    Parameters
    ----------
    names : sequence of str
        The inputs, in the model's order.

    """

    def __init__(self, names):
        self.faults = [ActuatorFault(name) for name in names]
        self._active = False
        # With no fault in force the samples pass as received, and only the last call
        # (t_ns, u) is kept: each actuator's value when a fault starts.
        self._passed = None

    def configure(self, values, t):
        """
        Put the faults of node parameter ``values`` in force from time ``t`` [s].

        Returns
        -------
        list of (ActuatorFault, str)
            The faults whose kind changed, with their previous kind.

        """
        self._hand_over()
        changed = []
        for fault in self.faults:
            before = fault.kind
            fault.start(*fault_settings(fault.name, values), t)
            if fault.kind != before:
                changed.append((fault, before))
        self._active = any(f.active for f in self.faults)
        return changed

    def _hand_over(self):
        """Give each actuator the last samples that passed unchanged (its history)."""
        if self._passed is not None:
            t_ns, u = self._passed
            for fault, v in zip(self.faults, u):
                fault.note(t_ns * 1e-9, v)
            self._passed = None

    def check(self, values):
        """Raise ParameterError for fault settings in ``values`` that cannot work."""
        for fault in self.faults:
            check_settings(fault.name, *fault_settings(fault.name, values))

    def active(self):
        """Return the faults in force."""
        return [f for f in self.faults if f.active]

    def reset(self):
        """Forget every actuator's history (the faults stay)."""
        self._passed = None
        for fault in self.faults:
            fault.reset()

    def __call__(self, u, t_ns):
        """Return what the model gets for the received samples ``u`` at ``t_ns`` [ns]."""
        if not self._active:
            self._passed = (t_ns, u)
            return u
        t = t_ns * 1e-9
        return np.array([f.apply(v, t) for f, v in zip(self.faults, u)], dtype=float)
