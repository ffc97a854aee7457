"""
``plant_host``: several plant nodes in one process, on one executor.

    plant_host PLANT:NAMESPACE [PLANT:NAMESPACE ...] [--ros-args ...]

Each ``PLANT:NAMESPACE`` starts the node its own executable
(``<plant>_plant``) would, named after the plant, in ``NAMESPACE`` (a leading
``/`` is added when missing): the same parameters, topics, services,
diagnostics and timing.  The ROS arguments after ``--ros-args`` apply to
every node, as they would to each process: a parameters file block keyed
``/<namespace>/<plant>`` configures one node, ``/**/<plant>`` every node of
that plant, ``/**`` all of them, and a bare ``<plant>:`` key each node of that
plant (as the plant executable applies it in any namespace); a ``-p`` rule
sets the parameter on every node.  The namespaces come from the specs, so
``-r __ns:=...`` and ``-r __node:=...`` are refused.

A malformed spec, an unknown plant, a repeated node or a parameter a node
refuses is one ``plant_host: error:`` line and exit status 2 (no node keeps
running).  Ctrl-C or SIGTERM stop every node with exit status 0.

The nodes share one process and one executor: rclpy's events executor,
whose timers are kept in C++, so that one process serves many plants at
100 Hz; with ``use_sim_time`` (whose nodes need guard conditions) rclpy's
single-threaded executor.
"""

import re
import sys

from dynsim_ros.models import MODELS
from dynsim_ros.nodes.common import run_nodes, StartupError
from dynsim_ros.nodes.plant_node import PlantNode
from rclpy.executors import SingleThreadedExecutor

PROG = 'plant_host'
USAGE = f'usage: {PROG} PLANT:NAMESPACE [PLANT:NAMESPACE ...] [--ros-args ...]'
#: A ROS namespace: ``/``-separated names of letters, digits and ``_``.
_NAMESPACE = re.compile(r'(/[A-Za-z_][A-Za-z0-9_]*)+\Z|/\Z')


def parse_specs(args):
    """
    Return ``[(plant, namespace), ...]`` from the arguments before ``--ros-args``.

    Raises
    ------
    ValueError
        For no spec, a malformed one, an unknown plant, a bad namespace or
        the same node twice; the message names the spec and what is allowed.

    """
    specs, seen = [], set()
    for text in args:
        if text == '--ros-args':
            break
        plant, sep, namespace = text.partition(':')
        if not sep or not plant:
            raise ValueError(f"'{text}' is not PLANT:NAMESPACE (e.g. table:/cell1); "
                             f'plants: {", ".join(MODELS)}')
        if plant not in MODELS:
            raise ValueError(f"unknown plant '{plant}' in '{text}'; valid plants: "
                             f'{", ".join(MODELS)}')
        namespace = '/' + namespace.strip('/') if namespace.strip('/') else '/'
        if not _NAMESPACE.match(namespace):
            raise ValueError(f"namespace '{namespace}' in '{text}' is not a ROS namespace: "
                             "names of letters, digits and '_' (not starting with a digit) "
                             "separated by '/'")
        if (plant, namespace) in seen:
            raise ValueError(f"'{text}': node {namespace.rstrip('/')}/{plant} is given twice")
        seen.add((plant, namespace))
        specs.append((plant, namespace))
    if not specs:
        raise ValueError(f'no PLANT:NAMESPACE given ({USAGE})')
    return specs


def _refuse_global_renames(args):
    """Raise ValueError for a ``__ns`` or ``__node`` remap among the ROS arguments."""
    ros = False
    for i, arg in enumerate(args):
        if arg == '--ros-args':
            ros = True
        elif arg == '--':
            ros = False
        elif ros and arg in ('-r', '--remap') and i + 1 < len(args):
            rule = args[i + 1]
            if rule.split(':=')[0].split(':')[-1] in ('__ns', '__node', '__name'):
                raise ValueError(f"'-r {rule}' would rename every node of the host; the "
                                 'namespaces come from PLANT:NAMESPACE')


def _executor(nodes):
    """
    Return the executor of the host's nodes.

    rclpy's events executor keeps the timers in C++ and has no per-wake-up
    wait set to build, so one process serves many plants; it has no guard
    conditions, which a node under ``use_sim_time`` needs, so then the
    single-threaded executor serves them.
    """
    if any(node.wakes_on_clock for node in nodes):
        return SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor
    return EventsExecutor()


def main(args=None):
    """Run the plant host; return the exit status."""
    argv = list(sys.argv if args is None else args)
    try:
        specs = parse_specs(argv[1:])
        _refuse_global_renames(argv)
    except ValueError as err:
        print(f'{PROG}: error: {err}', file=sys.stderr)
        return 2

    def build(made):
        for plant, namespace in specs:
            try:
                made.append(PlantNode(plant, namespace=namespace))
            except (StartupError, ValueError) as err:
                raise StartupError(f'{namespace.rstrip("/")}/{plant}: {err}') from None
    return run_nodes(build, args, executor_class=_executor)


__all__ = ['main', 'parse_specs']
