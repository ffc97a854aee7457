"""
Console-script entry points of our node executables (and ``record``).

``main_<executable>`` is the ``main`` of the node's module.  Looking it up
(what the console script does first) installs the stop handlers
(:func:`dynsim_ros.nodes.stop.install`) and only then imports that module,
so a SIGINT or SIGTERM that comes while the executable is still importing
rclpy, numpy or a model is a clean stop (exit status 0) as well.
"""

from importlib import import_module

from dynsim_ros.nodes import stop

#: Executable -> module whose ``main`` it runs; every ``<plant>_plant`` runs
#: ``plant_node.main_<plant>`` (:func:`dynsim_ros.settings.plant.executable`).
MAINS = {
    'sensor': 'dynsim_ros.nodes.sensor_node',
    'controller': 'dynsim_ros.nodes.controller_node',
    'signal': 'dynsim_ros.nodes.signal_node',
    'clock': 'dynsim_ros.nodes.clock_node',
    'plant_host': 'dynsim_ros.nodes.plant_host',
    'record': 'dynsim_ros.cli.record',
}

_PLANT_SUFFIX = '_plant'


def __getattr__(name):
    """Return ``main_<executable>``, with the stop handlers installed first."""
    executable = name[len('main_'):] if name.startswith('main_') else None
    if executable in MAINS:
        stop.install()
        return import_module(MAINS[executable]).main
    if executable and executable.endswith(_PLANT_SUFFIX):
        stop.install()
        plant = executable[:-len(_PLANT_SUFFIX)]
        return getattr(import_module('dynsim_ros.nodes.plant_node'), f'main_{plant}')
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
