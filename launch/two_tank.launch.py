"""
Launch the closed-loop scenario 'two_tank': level control of tank 2 of two tanks.

Starts the plant, sensor and controller nodes in the namespace ``/two_tank``
with ``config/scenario_two_tank.yaml``: the plant's ``inflow1`` input (tank 1)
listens to ``/two_tank/command``, the sensor measures ``/two_tank/level2``
and the controller steps the tank-2 level setpoint from 0 to 0.1 m five
seconds after it starts.  The ``loop two_tank`` command starts the same
nodes and judges the run.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description():
    """Return the two-tank scenario's nodes with their namespace, parameters and remaps."""
    config = os.path.join(get_package_share_directory('dynsim_ros'), 'config',
                          'scenario_two_tank.yaml')
    return LaunchDescription([
        Node(package='dynsim_ros', executable='two_tank_plant', name='two_tank',
             namespace='/two_tank', parameters=[config],
             remappings=[('inflow1', 'command')], output='screen'),
        Node(package='dynsim_ros', executable='sensor', name='sensor',
             namespace='/two_tank', parameters=[config],
             remappings=[('input', 'level2')], output='screen'),
        Node(package='dynsim_ros', executable='controller', name='controller',
             namespace='/two_tank', parameters=[config], output='screen'),
    ])
