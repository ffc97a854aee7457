"""
Console-script entry points of our node executables (and ``record``).

``main_<executable>`` is the ``main`` of the node's module.  Looking it up
(what the console script does first) installs the stop handlers
(:func:`dynsim_ros.nodes.stop.install`) and only then imports that module,
so a SIGINT or SIGTERM that comes while the executable is still importing
rclpy, numpy or a model is a clean stop (exit status 0) as well.

Once ``main`` has returned (its nodes destroyed, rclpy shut down), the
process ends at once (:func:`os._exit`, after the ``atexit`` functions and a
flush of every stream): the interpreter's own finalisation (a full garbage
collection, the teardown of every module) takes seconds on a loaded
machine, longer than the 5 s launch waits after SIGINT before it sends
SIGTERM.
"""

import atexit
import ctypes
from importlib import import_module
import os
import sys

from dynsim_ros.nodes import stop

#: Executable -> module whose ``main`` it runs; every ``<plant>_plant`` runs
#: ``plant_node.main_<plant>`` (:func:`dynsim_ros.settings.plant.executable`).
MAINS = {
    'sensor': 'dynsim_ros.nodes.sensor_node',
    'controller': 'dynsim_ros.nodes.controller_node',
    'signal': 'dynsim_ros.nodes.signal_node',
    'clock': 'dynsim_ros.nodes.clock_node',
    'plant_host': 'dynsim_ros.nodes.plant_host',
    'loop_host': 'dynsim_ros.nodes.loop_host',
    'record': 'dynsim_ros.cli.record',
}

_PLANT_SUFFIX = '_plant'


def __getattr__(name):
    """Return ``main_<executable>``, with the stop handlers installed first."""
    executable = name[len('main_'):] if name.startswith('main_') else None
    if executable in MAINS:
        stop.install()
        return _ending(import_module(MAINS[executable]).main)
    if executable and executable.endswith(_PLANT_SUFFIX):
        stop.install()
        plant = executable[:-len(_PLANT_SUFFIX)]
        return _ending(getattr(import_module('dynsim_ros.nodes.plant_node'), f'main_{plant}'))
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')


def _ending(main):
    """Return ``main`` that ends the process as soon as it returns its status."""
    def run(*args, **kwargs):
        status = main(*args, **kwargs)
        atexit._run_exitfuncs()
        sys.stdout.flush()
        sys.stderr.flush()
        ctypes.CDLL(None).fflush(None)  # C streams too (rcutils' console output)
        os._exit(status if isinstance(status, int) else 1)
    run.__doc__ = main.__doc__
    return run
