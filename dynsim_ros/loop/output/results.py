"""
Machine-readable results of ``loop`` runs: the ``--csv`` trace and the ``--json`` document.

:func:`trace_table` puts a run's judged signals on one time axis, one row
per published plant frame, each signal held at its latest sample;
:func:`write_csv` writes it.  :func:`run_record` is one run's verdict
(metrics, requirements, health, problems) as plain JSON values and
:func:`write_json` the document of a whole ``loop`` command.  Formats:
``doc/scenario.md`` (section "Results for machines").
"""

import json
import math
import pathlib

from dynsim_ros.loop.judging.traces import TIME_TOLERANCE
import numpy as np

#: Columns of the ``--csv`` trace, in order (``disturbance`` only where there is one).
TRACE_COLUMNS = ('t', 'setpoint', 'measurement', 'command', 'output', 'disturbance')

#: Version of the ``--json`` document's layout.
JSON_FORMAT = 'dynsim_ros.loop/1'


def _held(series, t):
    """Return ``series`` at times ``t``: its latest sample at or before each, NaN before."""
    out = np.full(t.size, np.nan)
    if series is None or not len(series):
        return out
    order = np.argsort(series.t, kind='stable')
    times, values = series.t[order], series.v[order]
    idx = np.searchsorted(times, t + TIME_TOLERANCE, side='right') - 1
    ok = idx >= 0
    out[ok] = values[idx[ok]]
    return out


def trace_table(scenario, trace, step_time=None):
    """
    Return the judged signals of a run, one row per published plant frame.

    Parameters
    ----------
    scenario : dynsim_ros.loop.scenario.Scenario
        The scenario (whether there is a disturbance, the duration).
    trace : dynsim_ros.loop.judging.traces.Trace
        The run's signals.
    step_time : float, optional
        When the judged step happened; the rows end with the judged window
        (``step_time + duration``).  Without it they end with the recording.

    Returns
    -------
    dict of str to numpy.ndarray
        By :data:`TRACE_COLUMNS` name: ``t`` the plant output's sample times
        on the trace's time axis [s], ``output`` the controlled output there,
        and every other signal held at its latest sample at or before the
        row (NaN before its first sample).  ``disturbance`` only for a
        disturbance scenario.  Rows stop, too, at the last sample of the
        signal recorded least far: later rows could still change (a sample
        of theirs may have been on its way), so every row is final.

    """
    order = np.argsort(trace.output.t, kind='stable')
    t, output = trace.output.t[order], trace.output.v[order]
    keep = np.concatenate(([True], np.diff(t) > 0.0)) if t.size else np.zeros(0, bool)
    t, output = t[keep], output[keep]
    held = {'setpoint': trace.setpoint, 'measurement': trace.measurement,
            'command': trace.command}
    if scenario.disturbance_input:
        held['disturbance'] = trace.disturbance
    ends = [float(np.max(series.t)) for series in held.values()
            if series is not None and len(series)]
    if step_time is not None:
        ends.append(step_time + scenario.duration)
    if ends and t.size:
        inside = t <= min(ends) + TIME_TOLERANCE
        t, output = t[inside], output[inside]
    table = {name: _held(series, t) for name, series in held.items()}
    table.update(t=t, output=output)
    return {name: table[name] for name in TRACE_COLUMNS if name in table}


def _text(value):
    """Return a float as text that reads back to the same float."""
    return repr(float(value))


def write_csv(path, table):
    """Write a :func:`trace_table` as CSV: a header row, then one row per frame."""
    names = list(table)
    rows = [','.join(names)]
    columns = [table[name] for name in names]
    for i in range(columns[0].size if columns else 0):
        rows.append(','.join(_text(column[i]) for column in columns))
    pathlib.Path(path).write_text('\n'.join(rows) + '\n')


def read_csv(path):
    """Return the columns of a ``--csv`` file as float arrays, by name."""
    lines = pathlib.Path(path).read_text().splitlines()
    names = lines[0].split(',')
    data = np.array([[float(x) for x in line.split(',')] for line in lines[1:] if line],
                    dtype=float).reshape(-1, len(names))
    return {name: data[:, i].copy() for i, name in enumerate(names)}


def plain(value):
    """Return ``value`` with non-finite floats as None and tuples as lists (for JSON)."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, (bool, str)) or value is None:
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return str(value)


def signal_names(scenario):
    """Return what each trace column is: the topic or plant signal and its SI unit."""
    output, command = scenario.controlled_output, scenario.command_input
    names = {'t': {'name': 'time', 'unit': 's'},
             'setpoint': {'name': 'setpoint', 'unit': scenario.unit(output)},
             'measurement': {'name': 'measurement', 'unit': scenario.unit(output)},
             'command': {'name': command, 'unit': scenario.unit(command)},
             'output': {'name': output, 'unit': scenario.unit(output)}}
    if scenario.disturbance_input:
        names['disturbance'] = {'name': scenario.disturbance_input,
                                'unit': scenario.unit(scenario.disturbance_input)}
    return names


def run_record(scenario, trace, evaluation, health=None, **extra):
    """
    Return one run's result as JSON values.

    Parameters
    ----------
    scenario : dynsim_ros.loop.scenario.Scenario
        The scenario.
    trace : dynsim_ros.loop.judging.traces.Trace
        The run's signals (its mode and note).
    evaluation : dynsim_ros.loop.judging.evaluation.Evaluation
        Metrics and verdicts.
    health : dynsim_ros.loop.judging.health.Health, optional
        An online run's health; an offline run has none and counts as healthy.
    **extra
        More entries (e.g. ``status``, ``wall_time``, ``csv``).

    """
    step = scenario.step
    problems = list(health.problems) if health is not None else []
    record = {
        'scenario': scenario.name, 'file': scenario.files[0],
        'params_files': list(scenario.files[1:]), 'description': scenario.description,
        'mode': trace.mode, 'note': trace.note,
        'warnings': list(trace.extra.get('warnings', ())),
        'step': {'kind': step.kind, 'topic': step.topic, 'initial': step.initial,
                 'final': step.final, 'time': evaluation.step_time},
        'duration': scenario.duration, 'signals': signal_names(scenario),
        'metrics': dict(evaluation.metrics),
        'requirements': {v.key: v.passed for v in evaluation.verdicts},
        'verdicts': [{'key': v.key, 'text': v.text, 'value': v.value, 'passed': v.passed,
                      'unit': v.unit} for v in evaluation.verdicts],
        'passed': evaluation.passed, 'healthy': not problems, 'problems': problems,
        'error': None,
    }
    if trace.mode == 'offline':
        record['transport'] = trace.extra.get('transport')
    record.update(extra)
    return plain(record)


def error_record(name, message, **extra):
    """Return the result of a run that ended in an error (nothing judged)."""
    record = {'scenario': name, 'metrics': {}, 'requirements': {}, 'verdicts': [],
              'passed': False, 'healthy': False, 'problems': [message], 'error': message}
    record.update(extra)
    return plain(record)


def write_json(path, runs, status):
    """Write the ``--json`` document: the format, the exit status and every run."""
    document = {'format': JSON_FORMAT, 'status': int(status), 'runs': list(runs)}
    pathlib.Path(path).write_text(json.dumps(document, indent=2, allow_nan=False) + '\n')
