"""
``campaign``: run a scenario over a distribution of plants, sensors and faults.

Usage::

    campaign FILE [--workers N | --scheduler ADDRESS] [--out DIR] [--plot FILE]
    campaign FILE --run INDEX [--plot FILE]

``FILE`` is a campaign file (``doc/campaign.md``).  Its runs go to a Dask
cluster: a local one of ``--workers`` processes (default: the cores), or the
existing one at ``--scheduler``; a progress bar shows the runs done, the
pass rate so far and the time left.  The summary gives the pass rate with
its 95 % (Wilson) interval and the worst run of each requirement with its
values and the command that reruns it: ``--run INDEX`` runs that one run
in this process and prints its full ``loop`` report.  ``--out DIR`` writes
``DIR/runs.csv`` and ``DIR/runs.parquet``; ``--plot FILE`` the response
envelope and each metric against each varied key.

Exit status
    0  every run healthy (pass or fail is in the summary and the table);
    2  a usage or campaign file error (one ``campaign: error:`` line), or a
       missing Python package;
    3  a run was not healthy, or the cluster could not be reached;
    130 after Ctrl-C or SIGTERM.
    With ``--run``: ``loop``'s status of that run.
"""

import os
import pathlib
import sys

from dynsim_ros.campaign import report, run
from dynsim_ros.campaign.execution import INSTALL, missing, REQUIREMENTS
from dynsim_ros.campaign.spec import CampaignError, load_campaign, write_overrides
from dynsim_ros.cli.common import one_line, OneLineParser

OK, CONFIG_ERROR, UNHEALTHY, INTERRUPTED = 0, 2, 3, 130


def parser():
    """Return the command-line parser."""
    p = OneLineParser(
        prog='campaign', description='Run a closed-loop scenario over a distribution of '
        'plants, sensors and faults, in parallel on this machine or a Dask cluster, and '
        'report the pass rate and the worst runs.',
        epilog='exit status: 0 every run healthy, 2 usage or campaign file error, 3 a run '
        "not healthy or no cluster; with --run: loop's status")
    p.add_argument('file', metavar='FILE', help='the campaign file (doc/campaign.md)')
    p.add_argument('--workers', type=int, metavar='N',
                   help=f'local worker processes (default: the cores, {os.cpu_count()})')
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='run on the Dask cluster of this scheduler, e.g. '
                   'tcp://scheduler-host:8786')
    p.add_argument('--out', metavar='DIR', help='write DIR/runs.csv and DIR/runs.parquet')
    p.add_argument('--run', type=int, metavar='INDEX',
                   help='run only run INDEX, here, and print its full loop report')
    p.add_argument('--plot', metavar='FILE',
                   help='draw the response envelope and each metric against each varied '
                   'key into FILE (.png, .svg, .pdf); with --run: that run, as loop --plot')
    return p


def _error(message, status=CONFIG_ERROR):
    """Print one error line; return ``status``."""
    print(f'campaign: error: {one_line(message)}', file=sys.stderr, flush=True)
    return status


def _loop_argv(campaign, index, params):
    """Return the ``loop`` arguments that run run ``index`` with its parameters file."""
    from dynsim_ros.campaign.runner import scenario_argument
    argv = [scenario_argument(campaign, pathlib.Path(params).parent), '--params-file', params]
    if campaign.duration is not None:
        argv += ['--duration', repr(campaign.duration)]
    if campaign.mode == 'offline':
        return argv + ['--offline']
    argv += ['--clock', 'lockstep']
    command = campaign.controller_command_of(index)
    return argv + (['--controller-command', command] if command else [])


def rerun(campaign, index, plot=None):
    """Run run ``index`` in this process as ``loop`` and print its report; return its status."""
    import tempfile
    from dynsim_ros.cli import loop
    draw, point = divmod(index, campaign.grid_size)
    print(f'campaign {campaign.name}: run {index} of {campaign.total} (draw {draw}'
          + (f', grid point {point}' if campaign.grid_size > 1 else '')
          + f', seed {campaign.seed})', flush=True)
    for column, value in campaign.values(index).items():
        kind = campaign.vary.get(column)
        note = " (factor on the scenario's value)" if kind is not None \
            and kind.kind == 'scale' else ''
        print(f'  {column} = {value!r}{note}', flush=True)
    lock = None
    with tempfile.TemporaryDirectory(prefix='dynsim_campaign_') as tmp:
        params = write_overrides(campaign, index, tmp)
        argv = _loop_argv(campaign, index, params)
        if campaign.mode == 'lockstep':
            from dynsim_ros.loop.online.domains import allocate, NoFreeDomain
            try:
                domain, lock = allocate()
            except NoFreeDomain as err:
                return _error(str(err), UNHEALTHY)
            os.environ['ROS_DOMAIN_ID'] = str(domain)
        try:
            return loop.main(argv + (['--plot', plot] if plot else []))
        finally:
            if lock is not None:
                lock.close()


def _bar(total):
    """Return ``(progress callback, bar)``: runs done, pass rate so far, time left."""
    from tqdm import tqdm
    bar = tqdm(total=total, unit='run', file=sys.stderr, mininterval=0.5, smoothing=0.1,
               dynamic_ncols=True)
    counts = {'done': 0, 'passed': 0}

    def progress(batch):
        """Count a finished chunk of runs."""
        counts['done'] += len(batch)
        counts['passed'] += sum(bool(r.record.get('passed')) and bool(r.record.get('healthy'))
                                for r in batch)
        bar.set_postfix_str(f"pass {100 * counts['passed'] / counts['done']:.1f} %",
                            refresh=False)
        bar.update(len(batch))
    return progress, bar


def _check_options(args, p):
    """Exit 2 for options that do not go together or values out of range."""
    if args.workers is not None and args.workers < 1:
        p.error(f'--workers {args.workers}: a whole number of processes >= 1')
    if args.workers is not None and args.scheduler:
        p.error("--workers is the local cluster's size; with --scheduler the cluster's "
                'workers run the runs (drop one of them)')
    if args.run is not None and (args.workers is not None or args.scheduler or args.out):
        p.error('--run INDEX runs one run here: it takes neither --workers, --scheduler nor '
                '--out')
    if args.plot:
        from dynsim_ros.loop.output.plots import plot_format, PlotError
        try:
            plot_format(args.plot)
        except PlotError as err:
            p.error(str(err))
        parent = pathlib.Path(args.plot).resolve().parent
        if not parent.is_dir():
            p.error(f"--plot {args.plot!r}: the directory '{parent}' does not exist")
    if args.out and not pathlib.Path(args.out).resolve().parent.is_dir():
        p.error(f'--out {args.out!r}: its parent directory does not exist')


def main(argv=None):
    """Run the ``campaign`` command; return the exit status."""
    p = parser()
    args = p.parse_args(argv)
    _check_options(args, p)
    try:
        campaign = load_campaign(args.file)
    except CampaignError as err:
        return _error(f'{args.file}: {err}')
    if args.run is not None:
        if not 0 <= args.run < campaign.total:
            return _error(f'--run {args.run}: a run of the campaign, 0 .. {campaign.total - 1}')
        try:
            return rerun(campaign, args.run, args.plot)
        except KeyboardInterrupt:
            return _error('interrupted', INTERRUPTED)
    needed = list(REQUIREMENTS) + (['pyarrow'] if args.out else [])
    absent = missing(needed)
    if absent:
        return _error(f"running a campaign needs the Python packages {', '.join(absent)} "
                      f'(not installed): {INSTALL}; --run INDEX needs none of them')
    import signal
    from dynsim_ros.campaign.execution import ClusterError, default_workers
    signal.signal(signal.SIGTERM, _terminate)
    progress, bar = _bar(campaign.total)
    where = args.scheduler or f'{args.workers or default_workers()} local workers'
    try:
        outcome = run(campaign, workers=args.workers, scheduler=args.scheduler, out=args.out,
                      response=bool(args.plot), progress=progress)
    except ClusterError as err:
        bar.close()
        return _error(str(err), UNHEALTHY)
    except KeyboardInterrupt:
        bar.close()
        return _error('interrupted', INTERRUPTED)
    bar.close()
    records = [r.record for r in outcome.results]
    print('\n'.join(report.summary(campaign, outcome.table, records, outcome.elapsed, where)),
          flush=True)
    if args.out:
        print(f'table written to {pathlib.Path(args.out) / "runs.csv"} and '
              f'{pathlib.Path(args.out) / "runs.parquet"}', flush=True)
    if args.plot:
        from dynsim_ros.campaign.plots import plot_campaign
        from dynsim_ros.loop.output.plots import PlotError
        try:
            plot_campaign(args.plot, campaign, outcome)
        except PlotError as err:
            return _error(str(err))
        print(f'plot written to {args.plot}', flush=True)
    return OK if outcome.table['healthy'].all() else UNHEALTHY


def _terminate(signum, frame):
    """Turn SIGTERM into KeyboardInterrupt."""
    raise KeyboardInterrupt


if __name__ == '__main__':
    sys.exit(main())
