"""
Figures of a run, drawn with matplotlib's non-interactive backends (ROS-free).

:func:`plot_run` draws a closed-loop run (response with its marks and
requirement limits, command, and for an online run the timing panels);
:func:`plot_open_loop` an open-loop run, one axis per unit.  The extension
gives the format (``.png``, ``.svg``, ``.pdf``).  What is drawn:
``doc/recording.md``.
"""

import math
import pathlib

from dynsim_ros.loop.judging.traces import TIME_TOLERANCE
from dynsim_ros.metrics import crossing_time
import numpy as np

#: File formats by extension.
FORMATS = {'.png': 'png', '.svg': 'svg', '.pdf': 'pdf'}
#: Hops of the latency panel: (key of Health.latency, label).
HOPS = (('plant_sensor', 'plant frame -> measurement'),
        ('sensor_command', 'measurement -> command'),
        ('command_plant', 'command -> plant frame'),
        ('loop', 'measurement -> plant frame'))


class PlotError(ValueError):
    """A figure that cannot be written (unknown format, unwritable file)."""


def plot_format(path):
    """
    Return the format of a figure file from its extension.

    Raises
    ------
    PlotError
        For an extension other than ``.png``, ``.svg`` or ``.pdf``.

    """
    suffix = pathlib.Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise PlotError(f"plot file '{path}': the extension must be one of "
                        f"{', '.join(FORMATS)} (it gives the format)")
    return FORMATS[suffix]


def _figure(rows, heights):
    """Return a figure and its axes, one per row, sharing nothing."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=(10.0, 2.6 + 2.4 * rows), layout='constrained')
    axes = fig.subplots(rows, 1, squeeze=False, gridspec_kw={'height_ratios': heights})[:, 0]
    return fig, list(axes)


def _save(fig, path):
    """Write the figure; the format follows the extension."""
    fmt = plot_format(path)
    if fmt == 'png':
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        FigureCanvasAgg(fig)
    try:
        fig.savefig(path, format=fmt, dpi=110)
    except OSError as err:
        raise PlotError(f"cannot write the plot '{path}': {err.strerror or err}") from None


def _label(name, unit):
    """Return an axis label ``name [unit]`` (``[-]`` without a unit)."""
    return f'{name} [{unit or "-"}]'


def _verdict_text(evaluation):
    """Return the verdicts, one per line."""
    lines = []
    for v in evaluation.verdicts:
        if isinstance(v.value, tuple):
            measured = f'[{v.value[0]:.4g}, {v.value[1]:.4g}]'
        else:
            measured = 'n/a' if not math.isfinite(v.value) else f'{v.value:.4g} {v.unit}'
        lines.append(f"{'PASS' if v.passed else 'FAIL'}  {v.text}  ({measured.strip()})")
    return '\n'.join(lines) or '(no requirements stated)'


def _step_panel(ax, scenario, trace, evaluation):
    """Draw the controlled output of a setpoint step with its marks and limits."""
    step, spec, m = scenario.step, scenario.spec, evaluation.metrics
    t0 = evaluation.step_time
    end = scenario.duration
    out = trace.output.between(t0 - 0.1 * end, t0 + end)
    sp = trace.setpoint.between(t0 - 0.1 * end, t0 + end)
    name = scenario.controlled_output
    unit = scenario.unit(name)
    size = step.final - step.initial
    band = scenario.settling_threshold * abs(size)
    ax.axhspan(step.final - band, step.final + band, color='tab:green', alpha=0.15,
               label=f'settling band ±{scenario.settling_threshold * 100:g} %')
    if len(sp):
        ax.step(sp.t - t0, sp.v, where='post', color='black', lw=1.2, ls='--',
                label='setpoint')
    ax.plot(out.t - t0, out.v, color='tab:blue', lw=1.8, label=name)
    window = trace.output.between(t0, t0 + end + TIME_TOLERANCE)
    if len(window) >= 2:
        t10 = crossing_time(window.t, window.v, step.initial, step.final, 0.1)
        t90 = crossing_time(window.t, window.v, step.initial, step.final, 0.9)
        for when, frac in ((t10, 0.1), (t90, 0.9)):
            if math.isfinite(when):
                ax.plot([when], [step.initial + frac * size], 'o', color='tab:orange', ms=6)
        if math.isfinite(t10) and math.isfinite(t90):
            level = step.initial + 0.5 * size
            ax.annotate('', xy=(t90, level), xytext=(t10, level),
                        arrowprops={'arrowstyle': '<->', 'color': 'tab:orange'})
            ax.text(t90, level, f"  rise time {m['rise_time']:.3g} s", color='tab:orange',
                    va='center', fontsize=9)
            if 'rise_time_max' in spec:
                ax.axvline(t10 + spec['rise_time_max'], color='tab:orange', ls=':', lw=1.2,
                           label=f"rise-time limit {spec['rise_time_max']:g} s")
    peak, when = m.get('peak'), m.get('peak_time')
    if peak is not None and math.isfinite(peak):
        ax.plot([when], [peak], 'v', color='tab:red', ms=8,
                label=f"peak, overshoot {m.get('overshoot', math.nan):.3g} %")
    if 'overshoot_max' in spec:
        limit = step.final + math.copysign(spec['overshoot_max'] / 100.0 * abs(size), size)
        ax.axhline(limit, color='tab:red', ls=':', lw=1.2,
                   label=f"overshoot limit {spec['overshoot_max']:g} %")
    settle = m.get('settling_time', math.nan)
    if math.isfinite(settle):
        ax.axvline(settle, color='tab:green', lw=1.2,
                   label=f'settling time {settle:.3g} s')
    if 'settling_time_max' in spec:
        ax.axvline(spec['settling_time_max'], color='tab:green', ls=':', lw=1.2,
                   label=f"settling-time limit {spec['settling_time_max']:g} s")
    ax.set_ylabel(_label(name, unit))
    ax.set_title(f'{name}: setpoint step {step.initial:g} -> {step.final:g} {unit}'.rstrip())


def _disturbance_panel(ax, scenario, trace, evaluation, passive):
    """Draw the controlled and the passive response to the disturbance step."""
    t0 = evaluation.step_time
    end = scenario.duration
    name = scenario.controlled_output
    unit = scenario.unit(name)
    m = evaluation.metrics
    if passive is not None:
        p0 = passive.step_time(scenario.step)
        pas = passive.output.between(p0 - 0.1 * end, p0 + end)
        ax.plot(pas.t - p0, pas.v, color='tab:gray', lw=1.5, ls='--',
                label='passive (controller off, offline)')
    out = trace.output.between(t0 - 0.1 * end, t0 + end)
    ax.plot(out.t - t0, out.v, color='tab:blue', lw=1.8, label=f'{name}, controlled')
    ax.axhline(0.0, color='black', lw=0.8)
    peak = m.get('peak')
    if peak is not None and math.isfinite(peak):
        ax.axhline(peak, color='tab:red', ls=':', lw=1.0)
        ax.axhline(-peak, color='tab:red', ls=':', lw=1.0,
                   label=f'controlled peak |{name}| {peak:.3g} {unit}'.rstrip())
    step = scenario.step
    dunit = scenario.unit(step.topic)
    ax.set_ylabel(_label(name, unit))
    ax.set_title(f'{name}: disturbance step ({step.topic}) {step.initial:.4g} -> '
                 f'{step.final:.4g} {dunit}'.rstrip())


def _command_panel(ax, scenario, trace, evaluation):
    """Draw the command with its limits."""
    t0 = evaluation.step_time
    end = scenario.duration
    cmd = trace.command.between(t0 - 0.1 * end, t0 + end)
    name = scenario.command_input
    ax.step(cmd.t - t0, cmd.v, where='post', color='tab:purple', lw=1.5,
            label=f'command ({name})')
    for key, text in (('command_min', 'lower'), ('command_max', 'upper')):
        if key in scenario.spec:
            ax.axhline(scenario.spec[key], color='tab:red', ls=':', lw=1.2,
                       label=f'{text} limit {scenario.spec[key]:g}')
    ax.set_ylabel(_label(name, scenario.unit(name)))
    ax.set_title('command')


def _lateness(diagnostics, t0):
    """Return times and (p99, max) lateness [ms] of the plant's diagnostics windows."""
    rows = []
    for arrival, _, _, values in diagnostics:
        try:
            rows.append((arrival - t0, float(values.get('lateness_p99')) * 1e3,
                         float(values.get('lateness_max')) * 1e3))
        except (TypeError, ValueError):
            continue
    return np.array(rows).reshape(-1, 3)


def _timing_panels(ax_late, ax_hops, trace, evaluation, health, duration):
    """Draw the plant's lateness over time and each hop's latency."""
    late = _lateness(trace.extra.get('diagnostics') or [], evaluation.step_time)
    ax_late.axvspan(0.0, duration, color='tab:gray', alpha=0.12, label='judged window')
    if late.size:
        ax_late.plot(late[:, 0], late[:, 2], 'o-', color='tab:red', ms=3, label='max')
        ax_late.plot(late[:, 0], late[:, 1], 's-', color='tab:orange', ms=3, label='p99')
        ax_late.legend(loc='upper right', fontsize=8)
    else:
        ax_late.text(0.5, 0.5, 'no plant diagnostics recorded', ha='center',
                     transform=ax_late.transAxes)
    ax_late.set_xlabel('time from the step [s]')
    ax_late.set_ylabel('lateness [ms]')
    ax_late.set_title("plant frame lateness (each plant diagnostics message's window)")
    data, labels = [], []
    for key, label in HOPS:
        values = (health.latency or {}).get(key) or []
        if values:
            data.append(np.asarray(values) * 1e3)
            labels.append(f'{label}\n(n = {len(values)})')
    if data:
        ax_hops.boxplot(data, vert=False, whis=(0, 100), tick_labels=labels)
        ax_hops.invert_yaxis()
        ax_hops.tick_params(axis='y', labelsize=8)
    else:
        ax_hops.text(0.5, 0.5, 'no latency samples', ha='center',
                     transform=ax_hops.transAxes)
    ax_hops.set_xlabel('latency [ms] (box: quartiles, whiskers: min-max)')
    ax_hops.set_title('latency per hop, measured at the monitor')


def plot_run(path, scenario, trace, evaluation, health=None, passive=None):
    """
    Write the figure of a closed-loop run.

    Parameters
    ----------
    path : str or pathlib.Path
        Output file; ``.png``, ``.svg`` or ``.pdf``.
    scenario : dynsim_ros.loop.scenario.Scenario
        The scenario.
    trace : dynsim_ros.loop.judging.traces.Trace
        The run's signals.
    evaluation : dynsim_ros.loop.judging.evaluation.Evaluation
        Its metrics and verdicts.
    health : dynsim_ros.loop.judging.health.Health, optional
        An online run's health: adds the timing panels.
    passive : dynsim_ros.loop.judging.traces.Trace, optional
        The passive (controller off) run of a disturbance scenario.

    Raises
    ------
    PlotError
        For an unknown extension or a file that cannot be written.

    """
    plot_format(path)
    online = health is not None
    rows = 4 if online else 2
    fig, axes = _figure(rows, [3, 2, 1.6, 1.8][:rows])
    if scenario.step.kind == 'setpoint':
        _step_panel(axes[0], scenario, trace, evaluation)
    else:
        _disturbance_panel(axes[0], scenario, trace, evaluation, passive)
    _command_panel(axes[1], scenario, trace, evaluation)
    axes[0].text(0.99, 0.04, _verdict_text(evaluation), transform=axes[0].transAxes,
                 ha='right', va='bottom', multialignment='left', fontsize=8,
                 family='monospace',
                 bbox={'boxstyle': 'round', 'facecolor': 'white', 'alpha': 0.85})
    for ax in axes[:2]:
        ax.set_xlabel('time from the step [s]')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper right' if ax is axes[0] and scenario.step.kind != 'setpoint'
                  else 'center right', fontsize=8)
        ax.set_xlim(-0.1 * scenario.duration, scenario.duration)
    if online:
        _timing_panels(axes[2], axes[3], trace, evaluation, health, scenario.duration)
        axes[2].grid(True, alpha=0.3)
        axes[3].grid(True, axis='x', alpha=0.3)
    verdict = 'requirements met' if evaluation.passed else 'requirements NOT met'
    how = 'online' if online else trace.mode
    if online:
        how += ', healthy' if health.healthy else ', NOT healthy'
    fig.suptitle(f'{scenario.name} ({how}): {verdict}', fontsize=13, fontweight='bold')
    _save(fig, path)


def plot_open_loop(path, model, times, states, outputs, title=''):
    """
    Write the figure of an open-loop run: every state and output, one axis per unit.

    Parameters
    ----------
    path : str or pathlib.Path
        Output file; ``.png``, ``.svg`` or ``.pdf``.
    model : dynsim_ros.models.base.Model
        The plant (names and units).
    times : numpy.ndarray
        Frame times [s].
    states, outputs : numpy.ndarray
        One row per frame.
    title : str, optional
        Figure title (default: the model's name).

    Raises
    ------
    PlotError
        For an unknown extension or a file that cannot be written.

    """
    plot_format(path)
    series = [(name, 'state', states[:, i]) for i, name in enumerate(model.state_names)]
    series += [(name, 'output', outputs[:, i]) for i, name in enumerate(model.output_names)
               if name not in model.state_names]
    units = list(dict.fromkeys(model.unit(name) for name, _, _ in series))
    fig, axes = _figure(len(units), [1] * len(units))
    for ax, unit in zip(axes, units):
        names = []
        for name, kind, values in series:
            if model.unit(name) == unit:
                ax.plot(times, values, lw=1.6, label=f'{name} ({kind})')
                names.append(name)
        ax.set_ylabel(_label(', '.join(names), unit))
        ax.grid(True, alpha=0.3)
        ax.legend(loc='best', fontsize=9)
        ax.set_xlabel('time [s]')
    fig.suptitle(title or f'{model.name}: states and outputs', fontsize=13,
                 fontweight='bold')
    _save(fig, path)
