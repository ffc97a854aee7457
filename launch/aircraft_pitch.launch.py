"""
Launch the closed-loop scenario 'aircraft_pitch': pitch attitude hold.

Starts the plant, sensor and controller nodes in the namespace
``/aircraft_pitch`` with ``config/scenario_aircraft_pitch.yaml``: the plant's
``elevator_cmd`` input listens to ``/aircraft_pitch/command``, the sensor
measures ``/aircraft_pitch/pitch`` and the controller steps the pitch command
by 0.2 rad five seconds after it starts.  The ``loop aircraft_pitch``
command starts the same nodes and judges the run.

Arguments (``dynsim_ros.loop.launching.LAUNCH_ARGUMENTS``, ``doc/scenario.md``):
``use_sim_time:=true``, ``controller:=builtin|external``,
``clock:=none|paced|lockstep``, ``real_time_factor:=R`` and an extra
``params_file:=FILE``, e.g. ``controller:=external clock:=lockstep`` to put
a controller of yours in the loop.
"""

from dynsim_ros.loop.launching import LAUNCH_ARGUMENTS, launch_nodes
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

SCENARIO = 'aircraft_pitch'


def _nodes(context):
    """Return the nodes for the launch arguments' values."""
    values = {arg: LaunchConfiguration(arg).perform(context) for arg, _, _ in LAUNCH_ARGUMENTS}
    return [Node(**kwargs) for kwargs in launch_nodes(SCENARIO, **values)]


def generate_launch_description():
    """Return the launch arguments and the scenario's nodes."""
    return LaunchDescription(
        [DeclareLaunchArgument(arg, default_value=default, description=meaning)
         for arg, default, meaning in LAUNCH_ARGUMENTS]
        + [OpaqueFunction(function=_nodes)])
