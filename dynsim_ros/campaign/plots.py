"""
The figure of a campaign (matplotlib, Agg; ROS-free).

Top: the response envelope of the controlled output after the step, every
healthy run resampled onto one time grid: the median, the 5-95 % band and
the worst run (:func:`dynsim_ros.campaign.table.worst_overall`).  Below: a
grid of scatter plots, each metric (row) against each varied key (column),
runs that passed in one colour and the others in another.
"""

from dynsim_ros.campaign import table as tables
from dynsim_ros.loop.output.plots import _label, _save, plot_format
import numpy as np

#: Points of the envelope's time grid.
GRID_POINTS = 600

#: Size of one scatter plot [in].
CELL = 2.3


def envelope(results, duration):
    """
    Return ``(t, median, p5, p95)`` of the runs' responses on one time grid.

    Each response (time after the step [s], output) is interpolated onto
    ``GRID_POINTS`` times from the earliest sample to ``duration``; runs
    without one are left out.
    """
    starts = [r.response[0][0] for r in results if r.response is not None
              and len(r.response[0])]
    t = np.linspace(min(starts, default=0.0), duration, GRID_POINTS)
    curves = [np.interp(t, r.response[0], r.response[1]) for r in results
              if r.response is not None and len(r.response[0])]
    if not curves:
        return t, None, None, None
    stack = np.vstack(curves)
    p5, median, p95 = np.percentile(stack, [5.0, 50.0, 95.0], axis=0)
    return t, median, p5, p95


def _varied(table, columns):
    """Return the varied columns with numbers that vary."""
    out = []
    for column in columns:
        values = table[column]
        if values.dtype.kind in 'if' and len(np.unique(values)) > 1:
            out.append(column)
    return out


def plot_campaign(path, campaign, outcome):
    """
    Draw the campaign's figure into ``path`` (``.png``, ``.svg`` or ``.pdf``).

    Raises
    ------
    dynsim_ros.loop.output.plots.PlotError
        For an unknown extension or a file that cannot be written.

    """
    from matplotlib.figure import Figure
    plot_format(path)
    table, results = outcome.table, outcome.results
    metrics = [c for c in table if c.startswith(tables.METRIC)
               and np.isfinite(table[c]).any() and np.nanstd(table[c]) > 0]
    params = _varied(table, campaign.columns)
    cols = max(1, len(params))
    fig = Figure(figsize=(max(10.0, CELL * cols), 3.6 + CELL * len(metrics)),
                 layout='constrained')
    grid = fig.add_gridspec(1 + len(metrics), cols,
                            height_ratios=[1.6] + [1.0] * len(metrics))
    ax = fig.add_subplot(grid[0, :])
    duration = max((r.response[0][-1] for r in results
                    if r.response is not None and len(r.response[0])), default=1.0)
    t, median, p5, p95 = envelope(results, duration)
    if median is not None:
        ax.fill_between(t, p5, p95, color='tab:blue', alpha=0.25, label='5-95 % of the runs')
        ax.plot(t, median, color='tab:blue', label='median')
    worst = tables.worst_overall(table, campaign.spec)
    if worst is not None and results[worst].response is not None:
        r = results[worst]
        ax.plot(r.response[0], r.response[1], color='tab:red', linewidth=1.0,
                label=f'worst run {r.index}')
    k, n, rate, (low, high) = tables.pass_rate(table)
    ax.set_title(f'campaign {campaign.name}: {n} runs, pass rate {100 * rate:.1f} % '
                 f'(95 % interval {100 * low:.1f} .. {100 * high:.1f} %)')
    ax.set_xlabel('time after the step [s]')
    ax.set_ylabel(_label(*campaign.output))
    ax.grid(True, alpha=0.3)
    ax.legend(loc='lower right')
    passed = tables.successes(table)
    for i, metric in enumerate(metrics):
        for j, param in enumerate(params):
            cell = fig.add_subplot(grid[1 + i, j])
            x, y = table[param], table[metric]
            cell.scatter(x[passed], y[passed], s=4, color='tab:green', label='passed')
            cell.scatter(x[~passed], y[~passed], s=4, color='tab:red', label='failed')
            if i == len(metrics) - 1:
                cell.set_xlabel(param, fontsize=7)
            if j == 0:
                cell.set_ylabel(metric[len(tables.METRIC):], fontsize=7)
            cell.tick_params(labelsize=6)
            cell.grid(True, alpha=0.3)
    _save(fig, path)
