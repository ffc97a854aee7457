"""
Faults scheduled by a scenario, and what they did to the loop, ROS-free.

The ``dynsim_loop`` block of a scenario file lists its faults under
``faults.<label>`` (nested mappings, which ROS parameter files allow; a list
of mappings they do not), each with:

``node``
    ``plant`` (an actuator fault, :mod:`dynsim_ros.faults.actuator`) or
    ``sensor`` (:mod:`dynsim_ros.faults.sensor`).
``input``
    For a plant fault, the faulted input (default: the scenario's
    ``command_input``).
``fault``
    The fault kind.
``params``
    Optional mapping of the fault's own parameters by their sensor name
    (``fault_offset``, ``fault_drift_rate``, ...) or, for a plant fault,
    the name after ``<input>.`` (``fault_low``, ``fault_rate``, ...).
``start``, ``end``
    Seconds after the step when it begins and (optionally) ends; without
    ``end`` it lasts to the end of the run.

Online the runner sets these parameters on the running node at those
times; offline the loop applies them at the first frame at or after them,
so both runs see the same schedule (online some tens of milliseconds later,
the time a parameter set takes).  :func:`effects` measures each fault's
effect on the controlled output.
"""

from dataclasses import dataclass, field
import math

from dynsim_ros.faults.actuator import ACTUATOR_FAULT_KEYS, ACTUATOR_FAULTS, actuator_parameters
from dynsim_ros.faults.sensor import SENSOR_FAULT_PARAMETERS, SENSOR_FAULTS
from dynsim_ros.params.spec import ParameterError
from dynsim_ros.runtime.diagnostics import PLANT, SENSOR
import numpy as np

#: Keys of one scheduled fault.
FAULT_KEYS = ('node', 'input', 'fault', 'params', 'start', 'end')

#: The nodes a scheduled fault may act on.
FAULT_NODES = (PLANT, SENSOR)


@dataclass(frozen=True)
class ScheduledFault:
    """
    One fault of a scenario's schedule.

    Attributes
    ----------
    label : str
        Its name in the scenario file.
    node : str
        ``plant`` or ``sensor``.
    kind : str
        The fault.
    start, end : float
        Seconds after the step; ``end`` is None for "to the end".
    parameters : dict
        The node parameters to set when it begins (the kind included).
    cleared : dict
        The node parameters to set when it ends.
    input_name : str
        The faulted plant input ('' for a sensor fault).

    """

    label: str
    node: str
    kind: str
    start: float
    end: float = None
    parameters: dict = field(default_factory=dict)
    cleared: dict = field(default_factory=dict)
    input_name: str = ''

    def describe(self, unit_of=lambda name: ''):
        """Return e.g. ``plant elevator_cmd stuck from 1 s to 3 s after the step``."""
        where = f'plant {self.input_name}' if self.node == PLANT else SENSOR
        until = f'to {self.end:g} s' if self.end is not None else 'to the end'
        return f'{where} {self.kind} from {self.start:g} s {until} after the step'


def _error(label, key, value, allowed):
    """Return the ParameterError for one key of a scheduled fault."""
    return ParameterError(f'dynsim_loop.faults.{label}.{key}', value, allowed)


def _time(label, key, value):
    """Return a time >= 0 [s] or raise."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value < 0.0:
        raise _error(label, key, value, 'a finite number >= 0 [s after the step]')
    return float(value)


def parse(settings, inputs, command_input):
    """
    Return the scheduled faults of a ``dynsim_loop`` block, in start order.

    Parameters
    ----------
    settings : dict
        The block's flat parameters (``faults.<label>.<key>`` among them).
    inputs : sequence of str
        The plant's inputs.
    command_input : str
        The default faulted input of a plant fault.

    Raises
    ------
    dynsim_ros.params.spec.ParameterError
        For an unknown key, node, input, fault or parameter, or a bad value.

    """
    raw = {}
    for key, value in settings.items():
        if not key.startswith('faults.'):
            continue
        parts = key.split('.', 3)
        if len(parts) < 3:
            raise ParameterError(f'dynsim_loop.{key}', value,
                                 'faults.<label>.<key> with key one of ' + ', '.join(FAULT_KEYS))
        label, sub = parts[1], parts[2]
        if sub not in FAULT_KEYS or (sub == 'params') != (len(parts) == 4):
            raise _error(label, '.'.join(parts[2:]), value,
                         'one of ' + ', '.join(FAULT_KEYS[:3]) + ', params.<name>, '
                         + ', '.join(FAULT_KEYS[4:]))
        entry = raw.setdefault(label, {'params': {}})
        if sub == 'params':
            entry['params'][parts[3]] = value
        else:
            entry[sub] = value
    faults = [_one(label, entry, tuple(inputs), command_input)
              for label, entry in raw.items()]
    return tuple(sorted(faults, key=lambda f: (f.start, f.label)))


def _one(label, entry, inputs, command_input):
    """Return one :class:`ScheduledFault` from its keys."""
    node = entry.get('node')
    if node not in FAULT_NODES:
        raise _error(label, 'node', node, 'one of ' + ', '.join(FAULT_NODES))
    if 'fault' not in entry:
        raise _error(label, 'fault', None, 'a fault kind (the key is missing)')
    if 'start' not in entry:
        raise _error(label, 'start', None, 'a time [s after the step] (the key is missing)')
    start = _time(label, 'start', entry['start'])
    end = None if entry.get('end') is None else _time(label, 'end', entry['end'])
    if end is not None and end <= start:
        raise _error(label, 'end', end, f'a time after start ({start:g} s)')
    kind = entry['fault']
    params = entry['params']
    if node == SENSOR:
        if 'input' in entry:
            raise _error(label, 'input', entry['input'], 'no input for a sensor fault')
        specs = {p.name: p for p in SENSOR_FAULT_PARAMETERS}
        if kind not in SENSOR_FAULTS or kind == 'none':
            raise _error(label, 'fault', kind, 'one of ' + ', '.join(SENSOR_FAULTS[1:]))
        values = {'fault': kind}
        for name, value in params.items():
            if name not in specs or name == 'fault':
                raise _error(label, f'params.{name}', value, 'one of ' + ', '.join(
                    p for p in specs if p != 'fault'))
            values[name] = specs[name].validate(value)
        return ScheduledFault(label, node, kind, start, end, values, {'fault': 'none'})
    name = entry.get('input', command_input)
    if name not in inputs:
        raise _error(label, 'input', name, 'an input of the plant: ' + ', '.join(inputs))
    if kind not in ACTUATOR_FAULTS or kind == 'none':
        raise _error(label, 'fault', kind, 'one of ' + ', '.join(ACTUATOR_FAULTS[1:]))
    specs = {p.name: p for p in actuator_parameters(name, '', -math.inf, math.inf)}
    values = {f'{name}.fault': kind}
    allowed = [f'fault_{k}' for k in ACTUATOR_FAULT_KEYS]
    for key, value in params.items():
        if key not in allowed:
            raise _error(label, f'params.{key}', value, 'one of ' + ', '.join(allowed))
        values[f'{name}.{key}'] = specs[f'{name}.{key}'].validate(value)
    return ScheduledFault(label, node, kind, start, end, values, {f'{name}.fault': 'none'},
                          name)


@dataclass(frozen=True)
class Effect:
    """
    What one fault did to the controlled output.

    Attributes
    ----------
    fault : ScheduledFault
        The fault.
    max_deviation : float
        Largest ``|output - setpoint|`` while it was active (NaN: no sample).
    recovery_time : float or None
        Seconds from its end until the output was back in the settling band
        for good (0 if it never left; NaN if it did not return; None if the
        fault lasted to the end).
    requirements_held : bool
        Whether every requirement of the run (with the fault) was met.

    """

    fault: ScheduledFault
    max_deviation: float
    recovery_time: float
    requirements_held: bool


def effects(faults, trace, t_step, band, passed):
    """
    Return the :class:`Effect` of each fault on a run.

    Parameters
    ----------
    faults : sequence of ScheduledFault
        The schedule.
    trace : dynsim_ros.loop.judging.traces.Trace
        The run (output and setpoint series).
    t_step : float
        Time of the step on the trace's axis [s].
    band : float
        Half-width of the settling band [units of the output].
    passed : bool
        Whether the run met its requirements.

    """
    t = np.asarray(trace.output.t, float)
    sp_v = np.asarray(trace.setpoint.v, float)
    if len(sp_v):
        k = np.clip(np.searchsorted(trace.setpoint.t, t, side='right') - 1, 0, None)
        error = np.abs(np.asarray(trace.output.v, float) - sp_v[k])
    else:
        error = np.full(len(t), math.nan)
    result = []
    for f in faults:
        start = t_step + f.start
        end = t_step + f.end if f.end is not None else math.inf
        active = error[(t >= start - 1e-12) & (t < end - 1e-12)]
        deviation = float(np.max(active)) if len(active) else math.nan
        recovery = None
        if f.end is not None:
            after = [(ti, e) for ti, e in zip(t, error) if ti >= end - 1e-12]
            outside = [ti for ti, e in after if e > band]
            if not after:
                recovery = math.nan
            elif not outside:
                recovery = 0.0
            elif outside[-1] >= after[-1][0]:
                recovery = math.nan
            else:
                back = next(ti for ti, _ in after if ti > outside[-1])
                recovery = back - end
        result.append(Effect(f, float(deviation), recovery, passed))
    return result
