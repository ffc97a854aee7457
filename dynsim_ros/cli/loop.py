"""
``loop``: run closed-loop scenarios and report step metrics, requirements and health.

Usage::

    loop SCENARIO [SCENARIO ...] [--duration SECONDS] [--params-file FILE]
         [--offline [--transport sample|none]] [--strict]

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

Exit status
    0  every run healthy (requirements are printed PASS/FAIL; a FAIL alone
       does not change the status unless ``--strict``);
    1  with ``--strict``: a requirement failed in a healthy run;
    2  a usage or configuration error (unknown scenario, bad file or value);
    3  a run that was not healthy: a node failed to start or exited with an
       error, did not connect, the plant slipped or faulted, or the step
       could not be judged.
    With several scenarios the status is the largest.  130 after Ctrl-C.
"""

import argparse
import sys

from dynsim_ros.loop import offline
from dynsim_ros.loop.evaluation import evaluate, EvaluationError
from dynsim_ros.loop.report import format_report, format_summary
from dynsim_ros.loop.scenario import load_scenario, SCENARIO_NAMES, ScenarioError
from dynsim_ros.settings.params import ParameterError

OK, SPEC_FAILED, CONFIG_ERROR, UNHEALTHY, INTERRUPTED = 0, 1, 2, 3, 130


def parser():
    """Return the command-line parser."""
    p = argparse.ArgumentParser(
        prog='loop', description='Run closed-loop scenarios (plant, sensor, controller) in '
        'real time over ROS 2 topics, or offline, and report step metrics, requirement '
        'verdicts and real-time health.',
        epilog='exit status: 0 healthy, 1 requirement failed (--strict), 2 usage or '
        'configuration error, 3 run not healthy')
    p.add_argument('scenarios', nargs='+', metavar='SCENARIO',
                   help=f"{', '.join(SCENARIO_NAMES)} or all")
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
    return p


def _names(args, p):
    """Return the scenario names to run, expanding ``all``; exit 2 for unknown ones."""
    names = []
    for name in args.scenarios:
        names += list(SCENARIO_NAMES) if name == 'all' else [name]
    unknown = [n for n in names if n not in SCENARIO_NAMES]
    if unknown:
        p.error(f"unknown scenario '{unknown[0]}'; scenarios: {', '.join(SCENARIO_NAMES)}, all")
    return list(dict.fromkeys(names))


def _print(lines):
    """Print lines and flush (the report may be read while later runs go on)."""
    print('\n'.join(lines), flush=True)


def _run_one(name, args):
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
    try:
        if args.offline:
            trace = offline.run(scenario, transport=args.transport)
        else:
            from dynsim_ros.loop import online
            from dynsim_ros.loop.processes import OnlineError
            try:
                trace, health = online.run(
                    scenario, log=lambda text: print(f'[{name}] {text}', flush=True))
            except OnlineError as err:
                print(f'loop: error: {name}: {err}', file=sys.stderr, flush=True)
                return UNHEALTHY, 'error', '-'
        evaluation = evaluate(scenario, trace, passive)
    except EvaluationError as err:
        print(f'loop: error: {name}: the run cannot be judged: {err}', file=sys.stderr,
              flush=True)
        return UNHEALTHY, 'error', '-'
    except ValueError as err:
        print(f'loop: error: {name}: {err}', file=sys.stderr, flush=True)
        return CONFIG_ERROR, 'error', '-'
    _print(format_report(scenario, trace, evaluation, health, setup))
    spec = 'PASS' if evaluation.passed else 'FAIL'
    if health is not None and not health.healthy:
        return UNHEALTHY, 'not healthy', spec
    word = 'healthy' if health is not None else 'offline'
    if not evaluation.passed and args.strict:
        return SPEC_FAILED, word, spec
    return OK, word, spec


def main(argv=None):
    """Run the ``loop`` command; return the exit status."""
    p = parser()
    args = p.parse_args(argv)
    if args.duration is not None and not args.duration > 0.0:
        p.error(f'--duration {args.duration!r}: a number of seconds > 0')
    names = _names(args, p)
    status, rows = OK, []
    try:
        for name in names:
            code, health, spec = _run_one(name, args)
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
