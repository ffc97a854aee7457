"""
``loop_host``: our nodes of a loop in one process, on one executor.

    loop_host EXECUTABLE [EXECUTABLE ...] [--ros-args ...]

Each ``EXECUTABLE`` (a plant's ``<plant>_plant``, ``sensor``, ``controller``,
``signal``) starts the node that executable would, under its default name;
the ROS arguments after ``--ros-args`` apply to every node as they would to
each process (``-r __ns:=...`` puts them all in one namespace; a remap for
one node is ``-r NODE:FROM:=TO``).  ``loop --clock lockstep`` runs its nodes
so (``dynsim_ros/loop/online/runner.py``): the ticks go from node to node inside
one process instead of between processes.  With every node in lockstep
they spin on rclpy's events executor.  A refused spec or parameter is one
``loop_host: error:`` line and exit status 2; Ctrl-C or SIGTERM stop every
node with exit status 0.
"""

import sys

from dynsim_ros.models import MODELS
from dynsim_ros.nodes.common import run_nodes, StartupError
from dynsim_ros.settings.plant import executable

PROG = 'loop_host'
USAGE = f'usage: {PROG} EXECUTABLE [EXECUTABLE ...] [--ros-args ...]'


def _factories():
    """Return ``{executable: node class or factory}`` of every node the host can run."""
    from dynsim_ros.nodes.controller_node import ControllerNode
    from dynsim_ros.nodes.plant_node import PlantNode
    from dynsim_ros.nodes.sensor_node import SensorNode
    from dynsim_ros.nodes.signal_node import SignalNode
    out = {executable(plant): (lambda plant=plant: PlantNode(plant)) for plant in MODELS}
    out.update(sensor=SensorNode, controller=ControllerNode, signal=SignalNode)
    return out


def parse_names(args, known):
    """
    Return the executables named before ``--ros-args``.

    Raises
    ------
    ValueError
        For none, an unknown one or one given twice.

    """
    names = []
    for name in args:
        if name == '--ros-args':
            break
        if name not in known:
            raise ValueError(f"unknown executable '{name}'; allowed: {', '.join(known)}")
        if name in names:
            raise ValueError(f"'{name}' is given twice")
        names.append(name)
    if not names:
        raise ValueError(f'no EXECUTABLE given ({USAGE})')
    return names


def main(args=None):
    """Run the loop host; return the exit status."""
    argv = list(sys.argv if args is None else args)
    factories = _factories()
    try:
        names = parse_names(argv[1:], factories)
    except ValueError as err:
        print(f'{PROG}: error: {err}', file=sys.stderr)
        return 2

    def build(made):
        for name in names:
            try:
                made.append(factories[name]())
            except (StartupError, ValueError) as err:
                raise StartupError(f'{name}: {err}') from None
    return run_nodes(build, args)


__all__ = ['main', 'parse_names']
