"""
Judge a run: step metrics of a :class:`Trace` and the scenario's requirements.

The judged window starts at the step (the first sample of the setpoint or
disturbance at its final value, :meth:`Trace.step_time`) and lasts the
scenario's ``duration``; times are measured from the step.

- A setpoint scenario gets :func:`dynsim_ros.metrics.step_info` of the
  controlled output with ``y0`` and ``yfinal`` the setpoint before and after
  the step (so the overshoot and the steady-state error are relative to the
  setpoint), and the largest ``|command|`` in the window.
- A disturbance scenario gets the peak ``|output|`` in the window
  (:func:`dynsim_ros.metrics.peak_abs`) and the reduction factor
  ``passive peak / controlled peak``; the passive peak comes from the same
  plant, offline, with the controller off (the caller passes it).
- The command range (``command_min``/``command_max``) is checked on every
  command of the run, before the step too.
- Each scheduled fault gets its :class:`dynsim_ros.loop.scenario.fault_schedule.Effect`:
  the settling band is ``settling_threshold`` times the step (setpoint) or
  the passive peak (disturbance).
"""

from dataclasses import dataclass, field
import math

from dynsim_ros.loop.judging.traces import TIME_TOLERANCE
from dynsim_ros.loop.scenario import fault_schedule
from dynsim_ros.metrics import peak_abs, step_info
import numpy as np


class EvaluationError(ValueError):
    """A trace that cannot be judged (no step, too few samples); the message says why."""


@dataclass(frozen=True)
class Verdict:
    """
    One requirement and how the run did.

    Attributes
    ----------
    key : str
        The ``spec.*`` name.
    text : str
        The requirement in words, e.g. ``overshoot < 10 %``.
    value : float or (float, float)
        The measured value (the lowest and highest command for the range).
    passed : bool
        Whether it is met.
    unit : str
        Unit of the value.

    """

    key: str
    text: str
    value: object
    passed: bool
    unit: str = ''


@dataclass
class Evaluation:
    """
    Metrics and verdicts of one run.

    Attributes
    ----------
    step_time : float
        When the step happened, on the trace's time axis [s].
    metrics : dict
        ``step_info`` keys (setpoint scenario) or ``peak``, ``peak_time``,
        ``passive_peak``, ``peak_reduction`` (disturbance scenario); plus
        ``peak_command``, ``command_min``, ``command_max``.
    verdicts : list of Verdict
        One per requirement of the scenario.
    faults : list of dynsim_ros.loop.scenario.fault_schedule.Effect
        One per scheduled fault.

    """

    step_time: float
    metrics: dict = field(default_factory=dict)
    verdicts: list = field(default_factory=list)
    faults: list = field(default_factory=list)

    @property
    def passed(self):
        """Return whether every requirement is met."""
        return all(v.passed for v in self.verdicts)


#: Requirements on one metric: ``(spec key, metric, text, upper bound?, unit)``; the
#: command range (``command_min``/``command_max``) is judged as one, ``command_range``.
METRIC_REQUIREMENTS = (
    ('overshoot_max', 'overshoot', 'overshoot < {:g} %', True, '%'),
    ('rise_time_max', 'rise_time', 'rise time < {:g} s', True, 's'),
    ('settling_time_max', 'settling_time', 'settling time < {:g} s', True, 's'),
    ('steady_state_error_max', 'steady_state_error', 'steady-state error < {:g} %', True,
     '%'),
    ('peak_reduction_min', 'peak_reduction', 'peak reduction >= {:g}x', False, 'x'),
)

#: Key of the command range requirement's verdict.
COMMAND_RANGE = 'command_range'


def _within(value, limit, upper):
    """Return whether a finite ``value`` is below (``upper``) or above ``limit``."""
    if value is None or not math.isfinite(value):
        return False
    return value < limit if upper else value >= limit


def verdicts(spec, metrics):
    """
    Return the :class:`Verdict` of each requirement in ``spec`` for ``metrics``.

    A metric that could not be measured (NaN: the response never rose or
    settled within the window) fails its requirement.
    """
    out = []
    for key, metric, text, upper, unit in METRIC_REQUIREMENTS:
        if key in spec:
            value = metrics.get(metric, math.nan)
            out.append(Verdict(key, text.format(spec[key]), value,
                               _within(value, spec[key], upper), unit))
    if 'command_min' in spec or 'command_max' in spec:
        low = spec.get('command_min', -math.inf)
        high = spec.get('command_max', math.inf)
        lo, hi = metrics.get('command_min', math.nan), metrics.get('command_max', math.nan)
        ok = math.isfinite(lo) and math.isfinite(hi) and lo >= low - _tol(low) \
            and hi <= high + _tol(high)
        out.append(Verdict(COMMAND_RANGE, f'command within [{low:g}, {high:g}]',
                           (lo, hi), ok))
    return out


def _tol(limit):
    """Return the rounding tolerance of a command limit check."""
    return 1e-12 * max(1.0, abs(limit)) if math.isfinite(limit) else 0.0


def evaluate(scenario, trace, passive_peak=None):
    """
    Return the :class:`Evaluation` of ``trace`` for ``scenario``.

    Parameters
    ----------
    scenario : dynsim_ros.loop.scenario.Scenario
        Gives the step, the window, the settling band and the requirements.
    trace : dynsim_ros.loop.judging.traces.Trace
        The recorded run.
    passive_peak : float, optional
        Peak ``|output|`` of the passive plant, for a disturbance scenario.

    Raises
    ------
    EvaluationError
        When the trace has no step or too few output samples in the window.

    """
    step = scenario.step
    t0 = trace.step_time(step)
    if t0 is None:
        raise EvaluationError(
            f"no {step.kind} step to {step.final:g} was recorded on '{step.topic}'")
    end = t0 + scenario.duration
    window = trace.output.between(t0, end + TIME_TOLERANCE)
    if len(window) < 2 or window.t[-1] < end - 2.5 * scenario.publish_period:
        last = f'{window.t[-1] - t0:.3f} s' if len(window) else 'none'
        raise EvaluationError(
            f"too few samples of '{scenario.controlled_output}' after the step: the last is "
            f'at {last} after it, {scenario.duration:g} s were to be judged')
    t = window.t - t0
    metrics = {}
    if step.kind == 'setpoint':
        metrics.update(step_info(t, window.v, y0=step.initial, yfinal=step.final,
                                 settling_threshold=scenario.settling_threshold))
    else:
        peak, when = peak_abs(t, window.v)
        metrics.update(peak=peak, peak_time=when)
        if passive_peak is not None:
            metrics['passive_peak'] = float(passive_peak)
            metrics['peak_reduction'] = float(passive_peak) / peak if peak > 0.0 else math.inf
    commands = trace.command.between(t0, end + TIME_TOLERANCE)
    metrics['peak_command'] = float(np.max(np.abs(commands.v))) if len(commands) else math.nan
    if len(trace.command):
        metrics['command_min'] = float(np.min(trace.command.v))
        metrics['command_max'] = float(np.max(trace.command.v))
    else:
        metrics['command_min'] = metrics['command_max'] = math.nan
    result = Evaluation(step_time=t0, metrics=metrics, verdicts=verdicts(scenario.spec, metrics))
    if scenario.faults:
        size = abs(step.final - step.initial) if step.kind == 'setpoint' \
            else metrics.get('passive_peak', math.nan)
        result.faults = fault_schedule.effects(
            scenario.faults, trace, t0, scenario.settling_threshold * size, result.passed)
    return result
