"""
``loop``: run closed-loop scenarios and report step metrics, requirements and health.

Usage::

    loop SCENARIO [SCENARIO ...] [--duration SECONDS] [--params-file FILE]
         [--offline [--transport sample|none]] [--strict] [--record DIR] [--plot FILE]
         [--clock wall|paced|lockstep [--real-time-factor R]]
         [--controller builtin|external] [--controller-command 'CMD ...']
         [--csv FILE] [--json FILE]

``SCENARIO`` is a shipped scenario's name, ``all`` (every one, in order) or
the path of a scenario file (``doc/scenario.md``).  Without ``--offline``
each scenario runs in real time: its plant, sensor and controller (and
signal) nodes are started as processes in the namespace ``/<scenario>`` and
recorded over their topics (:mod:`dynsim_ros.loop.online.runner`).  With
``--offline`` the same loop runs without ROS, as fast as it can
(:mod:`dynsim_ros.loop.offline`).  Manual:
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
``doc/recording.md``.  ``--csv FILE`` writes the judged signals, ``--json
FILE`` the result for machines (``FILE_<scenario>.EXT`` for the CSV of
several scenarios; formats in ``doc/scenario.md``).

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
import time

from dynsim_ros.cli.common import OneLineParser
from dynsim_ros.loop import offline
from dynsim_ros.loop.judging.evaluation import evaluate, EvaluationError
from dynsim_ros.loop.output import results
from dynsim_ros.loop.output.report import format_report, format_summary
from dynsim_ros.loop.scenario import clocked
from dynsim_ros.loop.scenario import (
    FAULT_SCENARIO_NAMES, is_scenario_file, load, scenario_name, SCENARIO_NAMES, ScenarioError)
from dynsim_ros.nodes import stop as stop_signals
from dynsim_ros.optional import MissingLibrary, require
from dynsim_ros.params.spec import ParameterError
from dynsim_ros.settings.clock import RTF_MAX, RTF_MIN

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
                   help=f"{', '.join(SCENARIO_NAMES + FAULT_SCENARIO_NAMES)}, all "
                   f"(all = {', '.join(SCENARIO_NAMES)}), or the path of a scenario file (.yaml)")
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
    p.add_argument('--csv', metavar='FILE',
                   help='write the judged signals, one row per plant frame '
                   '(FILE_<scenario>.EXT with several scenarios)')
    p.add_argument('--json', metavar='FILE',
                   help='write metrics, requirements, health and problems of every run')
    return p


def _names(args, p):
    """Return the scenario names to run, expanding ``all``; exit 2 for unknown ones."""
    names = []
    for name in args.scenarios:
        names += list(SCENARIO_NAMES) if name == 'all' else [name]
    known = SCENARIO_NAMES + FAULT_SCENARIO_NAMES
    unknown = [n for n in names if n not in known and not is_scenario_file(n)]
    if unknown:
        p.error(f"unknown scenario '{unknown[0]}'; scenarios: {', '.join(known)}, all, or the "
                'path of a scenario file (.yaml)')
    return list(dict.fromkeys(names))


def _label(name):
    """Return the scenario name of a ``loop`` argument (a file's from its file name)."""
    return scenario_name(name) if is_scenario_file(name) else name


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
    from dynsim_ros.loop.output.plots import plot_run
    passive = None
    if scenario.disturbance_input:
        passive = offline.run(scenario, transport='none', controller_on=False)
    plot_run(path, scenario, trace, evaluation, health, passive)


def _fail(name, status, message):
    """Print an error line; return the ``_run_one`` answer of a run that ended in it."""
    print(f'loop: error: {name}: {message}', file=sys.stderr, flush=True)
    return status, 'error', '-', results.error_record(_label(name), message, status=status)


def _run_one(name, args, several=False):
    """Run and report one scenario; return ``(status, health word, spec word, record)``."""
    try:
        scenario = load(name, args.params_file, args.duration)
        setup = offline.check(scenario)
        passive = None
        if scenario.disturbance_input:
            passive = offline.passive_peak(scenario)[0]
    except (ScenarioError, ParameterError, ValueError) as err:
        return _fail(name, CONFIG_ERROR, str(err))
    health = None
    label = scenario.name
    record = _per_scenario(args.record, label, several)
    csv_path = _per_scenario(args.csv, label, several)
    started = time.monotonic()
    try:
        if args.offline:
            trace = offline.run(scenario, transport=args.transport)
        else:
            from dynsim_ros.loop.online import runner as online
            from dynsim_ros.loop.online.processes import OnlineError
            writer = None
            if record:
                from dynsim_ros.recording.bag import BagError, BagWriter
                try:
                    writer = BagWriter(record)
                except BagError as err:
                    return _fail(name, CONFIG_ERROR, f'--record: {err}')
            try:
                trace, health = online.run(
                    scenario, log=lambda text: print(f'[{label}] {text}', flush=True),
                    writer=writer, clock=args.clock, real_time_factor=args.real_time_factor,
                    controller=args.controller, controller_command=args.controller_command)
            except OnlineError as err:
                return _fail(name, UNHEALTHY, str(err))
            finally:
                if writer is not None:
                    print(f'[{label}] recorded {sum(writer.counts().values())} messages on '
                          f'{len(writer.counts())} topics into {writer.directory}', flush=True)
        wall_time = time.monotonic() - started
        evaluation = evaluate(scenario, trace, passive)
    except EvaluationError as err:
        return _fail(name, UNHEALTHY, f'the run cannot be judged: {err}')
    except ValueError as err:
        return _fail(name, CONFIG_ERROR, str(err))
    _print(format_report(scenario, trace, evaluation, health, setup))
    if args.plot:
        from dynsim_ros.loop.output.plots import PlotError
        path = _per_scenario(args.plot, label, several)
        try:
            plot(path, scenario, trace, evaluation, health)
        except PlotError as err:
            return _fail(name, CONFIG_ERROR, str(err))
        print(f'[{label}] plot written to {path}', flush=True)
    if csv_path:
        results.write_csv(csv_path, results.trace_table(scenario, trace,
                                                        evaluation.step_time))
    spec = 'PASS' if evaluation.passed else 'FAIL'
    if health is not None and not health.healthy:
        status, word = UNHEALTHY, 'not healthy'
    else:
        word = 'healthy' if health is not None else 'offline'
        status = SPEC_FAILED if not evaluation.passed and args.strict else OK
    run = results.run_record(scenario, trace, evaluation, health, status=status,
                             wall_time=wall_time, csv=csv_path)
    return status, word, spec, run


def _writable(path, option, p):
    """Exit 2 unless ``path``'s directory exists (before any run, not after)."""
    if path is not None and not pathlib.Path(path).resolve().parent.is_dir():
        p.error(f"{option} {path!r}: the directory '{pathlib.Path(path).parent}' does not "
                'exist')


def _interrupt(signum, frame):
    """
    SIGINT or SIGTERM: raise KeyboardInterrupt once.

    Further stop signals do nothing from then on, so that none interrupts
    the stop of the nodes and the end of a recording.
    """
    for sig in stop_signals.SIGNALS:
        signal.signal(sig, _ignore)
    raise KeyboardInterrupt


def _ignore(signum, frame):
    """Handle a stop signal while the run is being stopped: nothing to do."""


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
    if args.controller_command is not None:
        from dynsim_ros.loop.online.processes import command_argv
        try:
            command_argv(args.controller_command)
        except ValueError as err:
            p.error(str(err))
    names = _names(args, p)
    _writable(args.csv, '--csv', p)
    _writable(args.json, '--json', p)
    if args.record and args.offline:
        p.error('--record records an online run over ROS 2 topics; drop --offline')
    try:
        if args.plot:
            require('matplotlib', 'loop --plot')
        if args.record:
            require('mcap', 'loop --record')
    except MissingLibrary as err:
        p.error(str(err))
    if args.plot:
        from dynsim_ros.loop.output.plots import plot_format, PlotError
        try:
            plot_format(args.plot)
        except PlotError as err:
            p.error(str(err))
    several = len(names) > 1
    if args.record:
        from dynsim_ros.recording.bag import BagError, check_new_directory
        try:
            for name in names:
                check_new_directory(_per_scenario(args.record, _label(name), several))
        except BagError as err:
            p.error(f'--record: {err}')
    status, rows, runs = OK, [], []
    # SIGTERM ends a run as Ctrl-C does: the nodes are stopped and a recording finished;
    # a second signal does not interrupt that, and once interrupted the process ignores both.
    previous = {sig: signal.signal(sig, _interrupt) for sig in stop_signals.SIGNALS}
    try:
        for name in names:
            code, health, spec, run = _run_one(name, args, several)
            status = max(status, code)
            rows.append((name, health, spec))
            runs.append(run)
    except KeyboardInterrupt:
        stop_signals.ignore()
        print('loop: interrupted', file=sys.stderr)
        return INTERRUPTED
    for sig, handler in previous.items():
        signal.signal(sig, handler)
    if len(names) > 1:
        _print(format_summary(rows))
    if args.json:
        results.write_json(args.json, runs, status)
    return status


if __name__ == '__main__':
    sys.exit(main())
