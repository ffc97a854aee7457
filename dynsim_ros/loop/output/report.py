"""
The text report of a closed-loop run: metrics, verdicts and real-time health.

:func:`format_report` turns a scenario, its :class:`Evaluation` and (online)
the health summary of :mod:`dynsim_ros.loop.judging.health` into lines for a
terminal; :func:`format_summary` gives one line per scenario for ``loop all``.
Signal values (the step, peaks, final value, setpoint, commands) carry the
plant model's SI unit of their signal (:meth:`Scenario.unit`); times are in
seconds, the overshoot and the steady-state error in percent of the step.
"""

import math

from dynsim_ros.numerics.integrators.stability import format_eigenvalue
from dynsim_ros.runtime.diagnostics import CONTROLLER, NOT_AVAILABLE, PlantKeys, SENSOR


def _num(value, unit='', digits=4):
    """Return a number with ``digits`` significant digits and a unit, or ``n/a``."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return 'n/a'
    text = f'{value:.{digits}g}'
    return f'{text} {unit}'.rstrip() if unit else text


def _stats(values, unit='ms', scale=1e3):
    """Return ``median / p95 / max`` of a list of seconds, in ``unit``."""
    if not values:
        return 'n/a (no samples)'
    values = sorted(values)
    n = len(values)

    def pick(q):
        """Return the nearest-rank ``q`` quantile."""
        return values[min(n - 1, max(0, int(math.ceil(q * n)) - 1))]
    return (f'{pick(0.5) * scale:.2f} / {pick(0.95) * scale:.2f} / '
            f'{values[-1] * scale:.2f} {unit} (n = {n})')


def metric_lines(scenario, evaluation):
    """Return the lines of the step metrics, signal values in the plant's SI units."""
    m = evaluation.metrics
    step = scenario.step
    unit = scenario.unit(scenario.controlled_output)
    command = scenario.unit(scenario.command_input)
    lines = []
    if step.kind == 'setpoint':
        band = f'{scenario.settling_threshold * 100:g} %'
        lines += [
            f'  rise time (10-90 %)     {_num(m.get("rise_time"), "s")}',
            f'  overshoot               {_num(m.get("overshoot"), "%")}',
            f'  settling time ({band:>4})    {_num(m.get("settling_time"), "s")}',
            f'  steady-state error      {_num(m.get("steady_state_error"), "%")} '
            f'(final {scenario.controlled_output} {_num(m.get("final_value"), unit)} vs '
            f'setpoint {_with(f"{step.final:g}", unit)})',
            f'  peak {scenario.controlled_output:<18} {_num(m.get("peak"), unit)} at '
            f'{_num(m.get("peak_time"), "s")}',
        ]
    else:
        label = f'peak |{scenario.controlled_output}|'
        lines += [
            f'  {label:<23} {_num(m.get("peak"), unit)} at {_num(m.get("peak_time"), "s")} '
            'after the step',
            f'  passive peak            {_num(m.get("passive_peak"), unit)} (same plant and '
            'disturbance, controller off, offline)',
            f'  reduction factor        {_num(m.get("peak_reduction"), "x", 3)}',
        ]
    lines.append(f'  peak |command|          {_num(m.get("peak_command"), command)} '
                 f'({scenario.command_input}); whole run ' + _with(
                     f'[{_num(m.get("command_min"))}, {_num(m.get("command_max"))}]',
                     command))
    return lines


def _with(text, unit):
    """Return ``text`` followed by ``unit``, or ``text`` alone without a unit."""
    return f'{text} {unit}' if unit else text


def verdict_lines(evaluation, command_unit=''):
    """Return one line per requirement, PASS or FAIL; a command range in ``command_unit``."""
    lines = []
    for v in evaluation.verdicts:
        if isinstance(v.value, tuple):
            measured = _with(f'[{_num(v.value[0])}, {_num(v.value[1])}]', command_unit)
        else:
            measured = _num(v.value, v.unit)
        lines.append(f"  {'PASS' if v.passed else 'FAIL'}  {v.text:<30} measured {measured}")
    if not lines:
        lines.append('  (no requirements stated)')
    return lines


def fault_lines(scenario, evaluation):
    """Return two lines per scheduled fault: what it was and what it did."""
    unit = scenario.unit(scenario.controlled_output)
    band = f'{scenario.settling_threshold * 100:g} %'
    lines = []
    for e in evaluation.faults:
        if e.recovery_time is None:
            back = 'lasted to the end of the run'
        elif math.isnan(e.recovery_time):
            back = f'not back within the {band} band by the end of the run'
        else:
            back = f'back within the {band} band {_num(e.recovery_time, "s")} after it ended'
        lines += [f'  {e.fault.label}: {e.fault.describe()}',
                  f'    largest |{scenario.controlled_output} - setpoint| while active '
                  f'{_num(e.max_deviation, unit)}; {back}; requirements '
                  + ('still held' if e.requirements_held else 'did not hold')]
    return lines


def health_lines(health):
    """Return the lines of an online run's real-time health (a loop.health.Health)."""
    d, k = health.plant, PlantKeys
    w, b = health.window, health.before_step
    na = NOT_AVAILABLE
    # Under the clock node (paced, lockstep): the wall time the run took, and its rate.
    lines = [
        f'  clock                   {health.clock}: {_fixed(health.sim_time)} simulated s in '
        f'{_fixed(health.wall_time)} wall s, real-time factor achieved '
        f'{_fixed(health.real_time_factor)}'] if health.clock != 'wall' else []
    lines += [
        f'  plant frames            {d.get(k.FRAMES_RUN, na)} run; after the step: '
        f'{w.get(k.LATE_CALLBACKS, na)} late wake-ups (> half a frame), '
        f'{w.get(k.CATCH_UP_FRAMES, na)} caught up, {w.get(k.SLIPS, na)} slips '
        f'({w.get(k.SLIPPED_FRAMES, na)} frames slipped)',
        f'  before the step         {b.get(k.LATE_CALLBACKS, na)} late wake-ups, '
        f'{b.get(k.SLIPS, na)} slips ({b.get(k.SLIPPED_FRAMES, na)} frames; the loop '
        'is at rest and not judged then)',
        f'  plant lateness          p50 {_ms(d.get(k.LATENESS_P50))}, '
        f'p99 {_ms(d.get(k.LATENESS_P99))}, max {_ms(d.get(k.LATENESS_MAX))}; '
        f'compute mean {_ms(d.get(k.COMPUTE_MEAN))}, max {_ms(d.get(k.COMPUTE_MAX))}',
        f'  real-time factor        {_fixed(health.rtf_min)} (lowest plant window), '
        f'{_fixed(health.rtf_stamps)} (frame stamps vs arrival, judged window)',
        f'  state messages          {health.frames_received} received, '
        f'{health.frames_missing} frames missing in the judged window',
        '  latency (median / p95 / max), measured at the monitor:',
        f'    plant frame -> measurement   {_stats(health.latency.get("plant_sensor", []))}',
        f'    measurement -> command       {_stats(health.latency.get("sensor_command", []))}',
        f'    command -> plant frame       {_stats(health.latency.get("command_plant", []))}',
        f'    measurement -> plant frame   {_stats(health.latency.get("loop", []))}',
        f'  beyond the offline model {health.beyond_model} of {health.latency_samples} '
        'latency samples (one frame plant -> measurement, one controller period + one '
        'frame measurement -> plant frame)',
    ]
    for name, status in sorted(health.exit_codes.items()):
        if status != 0:
            lines.append(f'  node {name} exited with status {status}')
    for problem in health.problems:
        lines.append(f'  problem: {problem}')
    return lines


def _fixed(value):
    """Return a real-time factor with four decimals, or ``n/a``."""
    return 'n/a' if value is None else f'{value:.4f}'


def _ms(seconds):
    """Return seconds as milliseconds text, or ``n/a``."""
    try:
        return f'{float(seconds) * 1e3:.2f} ms'
    except (TypeError, ValueError):
        return 'n/a'


def accuracy_line(setup):
    """Return the line of the plant's method, step and characteristic-root error."""
    accuracy = setup.accuracy
    text = (f'  plant integrator        {setup.integrator.name}, input policy '
            f'{setup.policy.name}, step {setup.step_size:g} s: root error ')
    if accuracy.worst is None:
        return text + 'n/a (no nonzero eigenvalue)'
    mode = format_eigenvalue(accuracy.worst.eigenvalue)
    return text + f'|e_lambda| {accuracy.root_error:.3g} (worst mode {mode} 1/s)'


def format_report(scenario, trace, evaluation, health=None, setup=None):
    """
    Return the report of one run as a list of lines.

    Parameters
    ----------
    scenario : dynsim_ros.loop.scenario.Scenario
        The scenario.
    trace : dynsim_ros.loop.judging.traces.Trace
        The run's signals (for its mode and note).
    evaluation : dynsim_ros.loop.judging.evaluation.Evaluation
        Metrics and verdicts.
    health : dynsim_ros.loop.judging.health.Health, optional
        An online run's health.
    setup : dynsim_ros.settings.plant_setup.PlantSetup, optional
        The plant's setup: adds its characteristic-root error at the step.

    """
    step = scenario.step
    what = 'setpoint' if step.kind == 'setpoint' else f'disturbance ({step.topic})'
    unit = scenario.unit(scenario.controlled_output if step.kind == 'setpoint' else step.topic)
    lines = [
        f'== {scenario.name}: {scenario.description}'.rstrip(': '),
        f'  {trace.note}',
        *(f'  WARNING {warning}' for warning in trace.extra.get('warnings', ())),
        f'  step: {what} {step.initial:g} -> {_with(f"{step.final:g}", unit)}; judged for '
        f'{scenario.duration:g} s after it',
        '  sample times: plant {:g} s, sensor {:g} s, controller {:g} s'.format(
            scenario.step_size, scenario.sample_time(SENSOR),
            scenario.sample_time(CONTROLLER)),
    ]
    if setup is not None:
        lines.append(accuracy_line(setup))
    lines.append('metrics:')
    lines += metric_lines(scenario, evaluation)
    lines.append('requirements:')
    lines += verdict_lines(evaluation, scenario.unit(scenario.command_input))
    if evaluation.faults:
        lines.append('faults:')
        lines += fault_lines(scenario, evaluation)
    if health is not None:
        lines.append('real-time health:')
        lines += health_lines(health)
        lines.append(f"  run {'HEALTHY' if health.healthy else 'NOT HEALTHY'}")
    return lines


def format_summary(rows):
    """
    Return the closing summary of several scenarios.

    Parameters
    ----------
    rows : sequence of (str, str, str)
        Scenario name, health (``healthy``, ``not healthy``, ``error``) and
        requirements (``PASS``, ``FAIL``, ``-``).

    """
    lines = ['== summary']
    width = max([16] + [len(name) for name, _, _ in rows])
    for name, health, spec in rows:
        lines.append(f'  {name:<{width}} run {health:<12} requirements {spec}')
    return lines
