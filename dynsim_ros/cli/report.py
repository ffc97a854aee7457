"""
``report``: the loop report of a run recorded in a bag, and its plot.

Usage::

    report DIR [--scenario NAME|FILE] [--params-file FILE] [--duration SECONDS]
           [--plot FILE] [--strict]

Exit status as ``loop``: 0 healthy, 1 a requirement failed (``--strict``),
2 a bad argument or a bag that cannot be read, 3 a run that was not healthy
or cannot be judged.  Manual: ``doc/recording.md``.
"""

import sys

from dynsim_ros.cli.common import one_line, OneLineParser
from dynsim_ros.cli.loop import CONFIG_ERROR, OK, plot, SPEC_FAILED, UNHEALTHY
from dynsim_ros.loop import offline
from dynsim_ros.loop.judging.evaluation import evaluate, EvaluationError
from dynsim_ros.loop.output.report import format_report
from dynsim_ros.optional import MissingLibrary, require
from dynsim_ros.params.spec import ParameterError

PROG = 'report'


def build_parser():
    """Return the argument parser of ``report``."""
    p = OneLineParser(
        prog=PROG, description='Recompute the loop report (metrics, verdicts, real-time '
        'health) of a run recorded in a rosbag2 MCAP bag, and plot it.',
        epilog='exit status: 0 healthy, 1 requirement failed (--strict), 2 bad argument or '
        'unreadable bag, 3 run not healthy or not judged')
    p.add_argument('bag', metavar='DIR', help='the bag directory (or its .mcap file)')
    p.add_argument('--scenario', metavar='NAME|FILE',
                   help='the scenario (default: the one recorded in the bag)')
    p.add_argument('--params-file', action='append', default=[], metavar='FILE',
                   help='extra ROS 2 parameters file, with --scenario (repeatable)')
    p.add_argument('--duration', type=float, metavar='SECONDS',
                   help='seconds judged after the step (default: as recorded)')
    p.add_argument('--plot', metavar='FILE', help='draw the run (.png, .svg or .pdf)')
    p.add_argument('--strict', action='store_true',
                   help='exit with status 1 when a requirement fails')
    return p


def _error(text):
    """Print one error line."""
    print(f'{PROG}: error: {one_line(text)}', file=sys.stderr, flush=True)


def main(argv=None):
    """Run ``report``; return the exit status."""
    p = build_parser()
    args = p.parse_args(argv)
    if args.duration is not None and not args.duration > 0.0:
        p.error(f'--duration {args.duration!r}: a number of seconds > 0')
    if args.params_file and not args.scenario:
        p.error('--params-file needs --scenario (a recorded run brings its own files)')
    try:
        require('mcap', 'report (reading a bag)')
        if args.plot:
            require('matplotlib', 'report --plot')
    except MissingLibrary as err:
        p.error(str(err))
    from dynsim_ros.loop.output.plots import plot_format, PlotError
    if args.plot:
        try:
            plot_format(args.plot)
        except PlotError as err:
            p.error(str(err))
    from dynsim_ros.loop.online.replay import read_run, ReplayError, scenario_from_bag
    from dynsim_ros.loop.scenario import ScenarioError
    from dynsim_ros.recording.bag import BagError, read_bag
    from dynsim_ros.recording.run_record import RUN_END_RECORD
    try:
        messages, metadata, complete = read_bag(args.bag)
        scenario = scenario_from_bag(metadata, args.scenario, args.params_file, args.duration)
        setup = offline.check(scenario)
        passive = offline.passive_peak(scenario)[0] if scenario.disturbance_input else None
    except (BagError, ReplayError, ScenarioError, ParameterError, ValueError) as err:
        _error(err)
        return CONFIG_ERROR
    if not complete:
        print(f'{PROG}: warning: {args.bag} was not finished (the recorder was killed); '
              'read up to its last complete chunk', file=sys.stderr, flush=True)
    try:
        trace, health = read_run(args.bag, scenario, messages, metadata)
        evaluation = evaluate(scenario, trace, passive)
    except (ReplayError, EvaluationError) as err:
        _error(f'the run cannot be judged: {err}')
        return UNHEALTHY
    lines = format_report(scenario, trace, evaluation, health, setup)
    if RUN_END_RECORD not in metadata:
        lines.append("  (the nodes' exit statuses are not in this recording)")
    print('\n'.join(lines), flush=True)
    if args.plot:
        try:
            plot(args.plot, scenario, trace, evaluation, health)
        except PlotError as err:
            _error(err)
            return CONFIG_ERROR
        print(f'plot written to {args.plot}', flush=True)
    if not health.healthy:
        return UNHEALTHY
    if not evaluation.passed and args.strict:
        return SPEC_FAILED
    return OK


if __name__ == '__main__':
    sys.exit(main())
