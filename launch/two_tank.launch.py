"""
Launch the closed-loop scenario 'two_tank': level control of tank 2 of two tanks.

Starts the plant, sensor and controller nodes in the namespace ``/two_tank``
with ``config/scenario_two_tank.yaml``: the plant's ``inflow1`` input (tank 1)
listens to ``/two_tank/command``, the sensor measures ``/two_tank/level2``
and the controller steps the tank-2 level setpoint from 0 to 0.1 m five
seconds after it starts.  The ``loop two_tank`` command starts the same
nodes and judges the run.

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

SCENARIO = 'two_tank'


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
