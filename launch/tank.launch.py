"""
Launch the closed-loop scenario 'tank': level control of the lab-scale tank.

Starts the plant, sensor and controller nodes in the namespace ``/tank`` with
``config/scenario_tank.yaml``: the plant's ``inflow`` input listens to
``/tank/command``, the sensor measures ``/tank/level`` and the controller
steps its setpoint from 0 to 0.2 m five seconds after it starts.  The
``loop tank`` command starts the same nodes and judges the run.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description():
    """Return the tank scenario's nodes with their namespace, parameters and remaps."""
    config = os.path.join(get_package_share_directory('dynsim_ros'), 'config',
                          'scenario_tank.yaml')
    return LaunchDescription([
        Node(package='dynsim_ros', executable='tank_plant', name='tank',
             namespace='/tank', parameters=[config],
             remappings=[('inflow', 'command')], output='screen'),
        Node(package='dynsim_ros', executable='sensor', name='sensor',
             namespace='/tank', parameters=[config],
             remappings=[('input', 'level')], output='screen'),
        Node(package='dynsim_ros', executable='controller', name='controller',
             namespace='/tank', parameters=[config], output='screen'),
    ])
