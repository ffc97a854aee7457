"""
The table of a campaign: one row per run, and what it says (ROS-free).

Columns, in order: ``run``; each varied key as written in the file
(:attr:`~dynsim_ros.campaign.spec.Campaign.columns`: the drawn value, the
factor of a ``scale``); ``metric.<name>`` of each metric of the runs'
``loop`` records (NaN where it could not be measured or the run failed);
``requirement.<key>`` of each requirement (true/false); ``passed`` (every
requirement met) and ``healthy`` (the run ran and judged without a
problem).  A table is a ``dict`` of column name -> ``numpy.ndarray``
(``pandas.DataFrame(table)`` makes a frame of it).  :func:`pass_rate` with
:func:`wilson` and :func:`worst_runs` make the summary; :func:`write_csv`
and :func:`write_parquet` the files of ``campaign --out``.
"""

import csv
import math
import pathlib

from dynsim_ros.loop.judging.evaluation import COMMAND_RANGE, METRIC_REQUIREMENTS
import numpy as np

#: Prefixes of the metric and requirement columns.
METRIC, REQUIREMENT = 'metric.', 'requirement.'

#: Standard normal quantile of a two-sided 95 % interval.
Z95 = 1.959963984540054


def _names(records, key):
    """Return the keys of ``record[key]`` over the records, in order of first appearance."""
    names = {}
    for record in records:
        names.update(dict.fromkeys(record.get(key) or {}))
    return list(names)


def _number(value):
    """Return a metric value as a float (None, a failed run's missing value: NaN)."""
    return math.nan if value is None else float(value)


def build(campaign, results):
    """
    Return the table of ``results``, rows in run order.

    ``results`` holds one :class:`~dynsim_ros.campaign.runner.RunResult` per
    run, in any order.
    """
    results = sorted(results, key=lambda r: r.index)
    records = [r.record for r in results]
    table = {'run': np.array([r.index for r in results], dtype=np.int64)}
    values = [campaign.values(r.index) for r in results]
    for column in campaign.columns:
        column_values = [v[column] for v in values]
        table[column] = np.array(column_values, dtype=_dtype(column_values))
    for name in _names(records, 'metrics'):
        table[METRIC + name] = np.array(
            [_number((r.get('metrics') or {}).get(name)) for r in records], dtype=float)
    for name in _names(records, 'requirements'):
        table[REQUIREMENT + name] = np.array(
            [bool((r.get('requirements') or {}).get(name, False)) for r in records],
            dtype=bool)
    table['passed'] = np.array([bool(r.get('passed')) for r in records], dtype=bool)
    table['healthy'] = np.array([bool(r.get('healthy')) for r in records], dtype=bool)
    return table


def _dtype(values):
    """Return the column type of a varied key's values."""
    if all(isinstance(v, bool) for v in values):
        return bool
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return np.int64
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return float
    return object


def rows(table):
    """Return the number of rows of a table."""
    return len(table['run'])


def successes(table):
    """Return the runs that pass: healthy and every requirement met (a bool array)."""
    return table['passed'] & table['healthy']


def wilson(k, n, z=Z95):
    """
    Return the Wilson score interval ``(low, high)`` of ``k`` successes in ``n`` trials.

    ``(nan, nan)`` for ``n = 0``.
    """
    if n == 0:
        return math.nan, math.nan
    p = k / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


def pass_rate(table):
    """Return ``(passed, runs, rate, (low, high))``, the 95 % Wilson interval of the rate."""
    n = rows(table)
    k = int(np.sum(successes(table)))
    return k, n, (k / n if n else math.nan), wilson(k, n)


def severity(table, spec):
    """
    Return ``{requirement key: badness per run}``; larger is worse, above 1 fails.

    A requirement on a metric's upper bound: ``value / limit`` (``value - limit
    + 1`` for a limit <= 0); on a lower bound ``limit / value``; the command
    range: 1 plus the largest excursion beyond it over the range's width.  A
    value that could not be measured is ``inf``.
    """
    out = {}
    for key, metric, _, upper, _ in METRIC_REQUIREMENTS:
        column = METRIC + metric
        if key not in spec or column not in table:
            continue
        value, limit = table[column], spec[key]
        with np.errstate(all='ignore'):
            if upper:
                bad = value / limit if limit > 0 else value - limit + 1.0
            else:
                bad = np.where(value > 0, limit / value, np.inf)
        out[key] = np.where(np.isfinite(value), bad, np.inf)
    if 'command_min' in spec or 'command_max' in spec:
        low, high = spec.get('command_min', -math.inf), spec.get('command_max', math.inf)
        lo = table.get(METRIC + 'command_min', np.full(rows(table), np.nan))
        hi = table.get(METRIC + 'command_max', np.full(rows(table), np.nan))
        finite = [b for b in (low, high) if math.isfinite(b)]
        width = (high - low) if len(finite) == 2 else max(abs(finite[0]), 1.0)
        with np.errstate(all='ignore'):
            excursion = np.maximum(hi - high, low - lo)
        bad = 1.0 + excursion / max(width, 1e-12)
        out[COMMAND_RANGE] = np.where(np.isfinite(lo) & np.isfinite(hi), bad, np.inf)
    return out


def worst_runs(table, spec):
    """
    Return ``{requirement key: row}`` of the worst run of each requirement.

    The first of equally bad runs; see :func:`severity`.
    """
    return {key: int(np.argmax(bad)) for key, bad in severity(table, spec).items()
            if len(bad)}


def worst_overall(table, spec):
    """Return the row of the run whose worst requirement is furthest beyond (None: none)."""
    bad = severity(table, spec)
    if not bad or not rows(table):
        return None
    return int(np.argmax(np.max(np.vstack(list(bad.values())), axis=0)))


def _text(value):
    """Return a cell as text that reads back to the same value."""
    if isinstance(value, (bool, np.bool_)):
        return 'true' if value else 'false'
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return str(value)


def write_csv(path, table):
    """Write the table as CSV: a header, then one row per run (floats as ``repr``)."""
    names = list(table)
    with open(path, 'w', newline='') as handle:
        writer = csv.writer(handle, lineterminator='\n')
        writer.writerow(names)
        for i in range(rows(table)):
            writer.writerow([_text(table[name][i]) for name in names])


def write_parquet(path, table):
    """Write the table as a Parquet file (needs pyarrow)."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    columns = {}
    for name, column in table.items():
        columns[name] = pa.array(column.tolist() if column.dtype == object else column)
    pq.write_table(pa.table(columns), str(path))


def write(directory, table):
    """Write ``DIR/runs.csv`` and ``DIR/runs.parquet``; return their paths."""
    directory = pathlib.Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = directory / 'runs.csv', directory / 'runs.parquet'
    write_csv(paths[0], table)
    write_parquet(paths[1], table)
    return paths
