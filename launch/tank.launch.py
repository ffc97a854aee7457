"""
Launch the closed-loop scenario 'tank': level control of the lab-scale tank.

Starts the plant, sensor and controller nodes in the namespace ``/tank`` with
``config/scenario_tank.yaml``: the plant's ``inflow`` input listens to
``/tank/command``, the sensor measures ``/tank/level`` and the controller
steps its setpoint from 0 to 0.2 m five seconds after it starts.  The
``loop tank`` command starts the same nodes and judges the run.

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

SCENARIO = 'tank'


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
