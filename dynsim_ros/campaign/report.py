"""The text summary of a campaign: pass rate, worst run per requirement, reruns (ROS-free)."""

import math

from dynsim_ros.campaign import table as tables
from dynsim_ros.loop.judging.evaluation import COMMAND_RANGE, METRIC_REQUIREMENTS

#: Problems of runs that were not healthy listed in the summary, at most.
PROBLEMS_SHOWN = 5


def _num(value, unit=''):
    """Return a value with 4 significant digits (``n/a`` if not finite)."""
    if isinstance(value, (bool,)) or not isinstance(value, (int, float)):
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return 'n/a'
    text = f'{value:.4g}' if isinstance(value, float) else str(value)
    return f'{text} {unit}'.rstrip()


def rerun(campaign, index):
    """Return the command that reruns run ``index``."""
    return f'campaign {campaign.path} --run {index}'


def texts(records):
    """Return ``{requirement key: text}`` from the runs' verdicts (``overshoot < 10 %``)."""
    out = {}
    for record in records:
        for verdict in record.get('verdicts') or ():
            out.setdefault(verdict['key'], verdict['text'])
    return out


def _measured(table, row, key):
    """Return what a requirement measured in one row, as text."""
    if key == COMMAND_RANGE:
        lo = table.get(tables.METRIC + 'command_min')
        hi = table.get(tables.METRIC + 'command_max')
        if lo is None or hi is None:
            return 'n/a'
        return f'command [{_num(float(lo[row]))}, {_num(float(hi[row]))}]'
    for spec_key, metric, _, _, unit in METRIC_REQUIREMENTS:
        if spec_key == key:
            column = table.get(tables.METRIC + metric)
            value = float(column[row]) if column is not None else math.nan
            return f'{metric.replace("_", " ")} {_num(value, unit)}'
    return 'n/a'


def values_line(campaign, table, row):
    """Return the varied values of one row: ``key = value, ...``."""
    return ', '.join(f'{column} = {_num(table[column][row].item())}'
                     for column in campaign.columns) or '(nothing varied)'


def summary(campaign, table, records, elapsed, where):
    """
    Return the lines of a campaign's summary.

    Parameters
    ----------
    campaign : dynsim_ros.campaign.spec.Campaign
        The campaign.
    table : dict
        Its table (:func:`dynsim_ros.campaign.table.build`).
    records : list of dict
        The runs' ``loop`` records, in run order.
    elapsed : float
        Wall seconds the runs took.
    where : str
        Where they ran (``2 local workers``, ``tcp://host:8786``).

    """
    k, n, rate, (low, high) = tables.pass_rate(table)
    lines = [f'campaign {campaign.name}: {n} runs of {_scenario(campaign)} ({campaign.mode}), '
             f'seed {campaign.seed}, on {where}, {elapsed:.1f} s',
             f'pass rate: {100 * rate:.1f} % ({k} of {n} runs healthy and met every '
             f'requirement); 95 % interval {100 * low:.1f} % .. {100 * high:.1f} % (Wilson)']
    sick = [i for i in range(n) if not table['healthy'][i]]
    if sick:
        lines.append(f'not healthy: {len(sick)} runs (counted as failed)')
        for row in sick[:PROBLEMS_SHOWN]:
            problems = records[row].get('problems') or ['(no problem recorded)']
            lines.append(f"  run {table['run'][row]}: {problems[0]}")
            lines.append(f"    rerun: {rerun(campaign, table['run'][row])}")
        if len(sick) > PROBLEMS_SHOWN:
            lines.append(f'  ... and {len(sick) - PROBLEMS_SHOWN} more (healthy = false in '
                         'the table)')
    words = texts(records)
    worst = tables.worst_runs(table, campaign.spec)
    if worst:
        lines.append('worst run per requirement:')
    for key, row in worst.items():
        column = table.get(tables.REQUIREMENT + key)
        verdict = 'PASS' if column is not None and column[row] else 'FAIL'
        failed = int(n - sum(column)) if column is not None else n
        index = int(table['run'][row])
        lines.append(f'  {words.get(key, key)}: failed in {failed} of {n} runs; worst run '
                     f'{index}: {_measured(table, row, key)} ({verdict})')
        lines.append(f'    {values_line(campaign, table, row)}')
        lines.append(f'    rerun: {rerun(campaign, index)}')
    return lines


def _scenario(campaign):
    """Return the scenario's name or file as the campaign file gave it."""
    return campaign.scenario if campaign.scenario_text is None else \
        f"'{campaign.scenario}'"
