"""
``loop``: run closed-loop scenarios and report step metrics, requirements and health.

Usage::

    loop SCENARIO [SCENARIO ...] [--duration SECONDS] [--params-file FILE]
         [--offline [--transport sample|none]] [--strict] [--record DIR] [--plot FILE]
         [--clock wall|paced|lockstep [--real-time-factor R]]
         [--controller builtin|external] [--controller-command 'CMD ...']

``SCENARIO`` is ``tank``, ``table``, ``aircraft_pitch`` or ``all`` (every
one, in that order).  Without ``--offline`` each scenario runs in real time:
its plant, sensor and controller (and signal) nodes are started as
processes in the namespace ``/<scenario>`` and recorded over their topics
(:mod:`dynsim_ros.loop.online`).  With ``--offline`` the same loop runs
without ROS, as fast as it can (:mod:`dynsim_ros.loop.offline`).  Manual:
``doc/loop.md``.

``--duration`` sets the seconds judged after the step; ``--params-file``
(repeatable) adds ROS 2 parameters files applied after the scenario's own,
keyed ``/<scenario>/<node>`` or ``/**/<node>`` (and ``dynsim_loop`` for the
runner's settings), e.g. to retune the controller.

``--clock`` picks the time online runs follow: ``wall`` (the system clock,
the default), ``paced`` (the ``clock`` node at ``--real-time-factor``) or
``lockstep`` (the ``clock`` node waits for every node: the same numbers
every run, equal to ``--offline --transport sample``).  ``--controller
external`` leaves our controller out: the runner publishes the setpoint
profile and waits for the user's node that subscribes ``measurement`` and
``setpoint`` and publishes ``command`` in the scenario's namespace;
``--controller-command`` starts that node itself.  Manual: ``doc/clock.md``.

``--record DIR`` (online) records the run into a rosbag2 MCAP bag that
``report DIR`` judges again; ``--plot FILE`` draws it.  With several
scenarios: ``DIR/<scenario>`` and ``FILE_<scenario>.EXT``.  Manual:
``doc/recording.md``.

Exit status
    0  every run healthy (requirements are printed PASS/FAIL; a FAIL alone
       does not change the status unless ``--strict``);
    1  with ``--strict``: a requirement failed in a healthy run;
    2  a usage or configuration error (unknown scenario, bad file or value);
    3  a run that was not healthy: a node failed to start or exited with an
       error, did not connect, the plant slipped or faulted, or the step
       could not be judged.
    With several scenarios the status is the largest.  130 after Ctrl-C or
    SIGTERM (the nodes are stopped, a recording is finished).
"""

import pathlib
import signal
import sys

from dynsim_ros.cli.common import OneLineParser
from dynsim_ros.loop import clocked, offline
from dynsim_ros.loop.evaluation import evaluate, EvaluationError
from dynsim_ros.loop.report import format_report, format_summary
from dynsim_ros.loop.scenario import (
    FAULT_SCENARIO_NAMES, load_scenario, SCENARIO_NAMES, ScenarioError)
from dynsim_ros.settings.clock import RTF_MAX, RTF_MIN
from dynsim_ros.settings.params import ParameterError

OK, SPEC_FAILED, CONFIG_ERROR, UNHEALTHY, INTERRUPTED = 0, 1, 2, 3, 130


def parser():
    """Return the command-line parser."""
    p = OneLineParser(
        prog='loop', description='Run closed-loop scenarios (plant, sensor, controller) in '
        'real time over ROS 2 topics, or offline, and report step metrics, requirement '
        'verdicts and real-time health.',
        epilog='exit status: 0 healthy, 1 requirement failed (--strict), 2 usage or '
        'configuration error, 3 run not healthy')
    p.add_argument('scenarios', nargs='+', metavar='SCENARIO',
                   help=f"{', '.join(SCENARIO_NAMES + FAULT_SCENARIO_NAMES)} or all "
                   f"(all = {', '.join(SCENARIO_NAMES)})")
    p.add_argument('--duration', type=float, metavar='SECONDS',
                   help='seconds judged after the step (default: the scenario file)')
    p.add_argument('--params-file', action='append', default=[], metavar='FILE',
                   help='extra ROS 2 parameters file applied after the scenario file '
                   '(repeatable)')
    p.add_argument('--offline', action='store_true',
                   help='run the same loop without ROS, as fast as possible')
    p.add_argument('--transport', choices=offline.TRANSPORTS, default='sample',
                   help='offline transport between the nodes: sample = one sample of '
                   'delay per hop, the online worst case (default); none = no delay')
    p.add_argument('--strict', action='store_true',
                   help='exit with status 1 when a requirement fails')
    p.add_argument('--record', metavar='DIR',
                   help="record the run's topics into a rosbag2 MCAP bag at DIR (online; "
                   'DIR/<scenario> with several scenarios)')
    p.add_argument('--plot', metavar='FILE',
                   help='draw the run into FILE (.png, .svg or .pdf; FILE_<scenario>.EXT '
                   'with several scenarios)')
    p.add_argument('--clock', choices=clocked.CLOCKS, default='wall',
                   help='time of an online run: wall = the system clock (default); paced = '
                   'the clock node at --real-time-factor; lockstep = the clock node waits '
                   'for every node (deterministic)')
    p.add_argument('--real-time-factor', type=float, default=1.0, metavar='R',
                   help='simulated seconds per wall second of --clock paced (default 1)')
    p.add_argument('--controller', choices=clocked.CONTROLLERS, default='builtin',
                   help="builtin = our controller node (default); external = the user's "
                   'controller node, which the runner waits for')
    p.add_argument('--controller-command', metavar="'CMD ...'",
                   help="command that starts the user's controller node (implies "
                   '--controller external); the runner adds the namespace, use_sim_time '
                   'when clocked, and stops it with SIGINT')
    return p


def _names(args, p):
    """Return the scenario names to run, expanding ``all``; exit 2 for unknown ones."""
    names = []
    for name in args.scenarios:
        names += list(SCENARIO_NAMES) if name == 'all' else [name]
    unknown = [n for n in names if n not in SCENARIO_NAMES + FAULT_SCENARIO_NAMES]
    if unknown:
        p.error(f"unknown scenario '{unknown[0]}'; scenarios: "
                f"{', '.join(SCENARIO_NAMES + FAULT_SCENARIO_NAMES)}, all")
    return list(dict.fromkeys(names))


def _print(lines):
    """Print lines and flush (the report may be read while later runs go on)."""
    print('\n'.join(lines), flush=True)


def _per_scenario(path, name, several):
    """Return ``path`` for one scenario of several (``DIR/<name>``, ``FILE_<name>.EXT``)."""
    if path is None or not several:
        return path
    path = pathlib.Path(path)
    return str(path / name) if not path.suffix else str(path.with_name(
        f'{path.stem}_{name}{path.suffix}'))


def plot(path, scenario, trace, evaluation, health=None):
    """Draw a run into ``path`` (with the passive response of a disturbance scenario)."""
    from dynsim_ros.loop.plots import plot_run
    passive = None
    if scenario.disturbance_input:
        passive = offline.run(scenario, transport='none', controller_on=False)
    plot_run(path, scenario, trace, evaluation, health, passive)


def _run_one(name, args, several=False):
    """Run and report one scenario; return ``(status, health word, spec word)``."""
    try:
        scenario = load_scenario(name, args.params_file, args.duration)
        setup = offline.check(scenario)
        passive = None
        if scenario.disturbance_input:
            passive = offline.passive_peak(scenario)[0]
    except (ScenarioError, ParameterError, ValueError) as err:
        print(f'loop: error: {name}: {err}', file=sys.stderr, flush=True)
        return CONFIG_ERROR, 'error', '-'
    health = None
    record = _per_scenario(args.record, name, several)
    try:
        if args.offline:
            trace = offline.run(scenario, transport=args.transport)
        else:
            from dynsim_ros.loop import online
            from dynsim_ros.loop.processes import OnlineError
            from dynsim_ros.recording.bag import BagError, BagWriter
            try:
                writer = BagWriter(record) if record else None
            except BagError as err:
                print(f'loop: error: {name}: --record: {err}', file=sys.stderr, flush=True)
                return CONFIG_ERROR, 'error', '-'
            try:
                trace, health = online.run(
                    scenario, log=lambda text: print(f'[{name}] {text}', flush=True),
                    writer=writer, clock=args.clock, real_time_factor=args.real_time_factor,
                    controller=args.controller, controller_command=args.controller_command)
            except OnlineError as err:
                print(f'loop: error: {name}: {err}', file=sys.stderr, flush=True)
                return UNHEALTHY, 'error', '-'
            finally:
                if writer is not None:
                    print(f'[{name}] recorded {sum(writer.counts().values())} messages on '
                          f'{len(writer.counts())} topics into {writer.directory}', flush=True)
        evaluation = evaluate(scenario, trace, passive)
    except EvaluationError as err:
        print(f'loop: error: {name}: the run cannot be judged: {err}', file=sys.stderr,
              flush=True)
        return UNHEALTHY, 'error', '-'
    except ValueError as err:
        print(f'loop: error: {name}: {err}', file=sys.stderr, flush=True)
        return CONFIG_ERROR, 'error', '-'
    _print(format_report(scenario, trace, evaluation, health, setup))
    if args.plot:
        from dynsim_ros.loop.plots import PlotError
        path = _per_scenario(args.plot, name, several)
        try:
            plot(path, scenario, trace, evaluation, health)
        except PlotError as err:
            print(f'loop: error: {name}: {err}', file=sys.stderr, flush=True)
            return CONFIG_ERROR, 'error', '-'
        print(f'[{name}] plot written to {path}', flush=True)
    spec = 'PASS' if evaluation.passed else 'FAIL'
    if health is not None and not health.healthy:
        return UNHEALTHY, 'not healthy', spec
    word = 'healthy' if health is not None else 'offline'
    if not evaluation.passed and args.strict:
        return SPEC_FAILED, word, spec
    return OK, word, spec


def _terminate(signum, frame):
    """Turn SIGTERM into KeyboardInterrupt."""
    raise KeyboardInterrupt


def main(argv=None):
    """Run the ``loop`` command; return the exit status."""
    p = parser()
    args = p.parse_args(argv)
    if args.duration is not None and not args.duration > 0.0:
        p.error(f'--duration {args.duration!r}: a number of seconds > 0')
    if not RTF_MIN <= args.real_time_factor <= RTF_MAX:
        p.error(f'--real-time-factor {args.real_time_factor!r}: a number from {RTF_MIN:g} to '
                f'{RTF_MAX:g}')
    if args.offline and (args.clock != 'wall' or args.controller != 'builtin'
                         or args.controller_command):
        p.error('--offline runs our own nodes without ROS: it takes neither --clock nor '
                '--controller external nor --controller-command')
    if args.controller_command is not None and not args.controller_command.strip():
        p.error('--controller-command is empty: give the command that starts the controller')
    names = _names(args, p)
    if args.record and args.offline:
        p.error('--record records an online run over ROS 2 topics; drop --offline')
    if args.plot:
        from dynsim_ros.loop.plots import plot_format, PlotError
        try:
            plot_format(args.plot)
        except PlotError as err:
            p.error(str(err))
    several = len(names) > 1
    if args.record:
        from dynsim_ros.recording.bag import BagError, check_new_directory
        try:
            for name in names:
                check_new_directory(_per_scenario(args.record, name, several))
        except BagError as err:
            p.error(f'--record: {err}')
    status, rows = OK, []
    # SIGTERM ends a run as Ctrl-C does: the nodes are stopped and a recording finished.
    signal.signal(signal.SIGTERM, _terminate)
    try:
        for name in names:
            code, health, spec = _run_one(name, args, several)
            status = max(status, code)
            rows.append((name, health, spec))
    except KeyboardInterrupt:
        print('loop: interrupted', file=sys.stderr)
        return INTERRUPTED
    if len(names) > 1:
        _print(format_summary(rows))
    return status


if __name__ == '__main__':
    sys.exit(main())
