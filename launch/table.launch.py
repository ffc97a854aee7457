"""
Launch the closed-loop scenario 'table': active isolation of the table suspension.

Starts the plant, sensor, controller and signal nodes in the namespace
``/table`` with ``config/scenario_table.yaml``: the plant's ``force`` input
listens to ``/table/command``, the signal node publishes the 12 lbf step
force on ``/table/disturbance`` five seconds after it starts, and the
sensor measures ``/table/position``.  The ``loop table`` command starts the
same nodes and judges the run.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description():
    """Return the table scenario's nodes with their namespace, parameters and remaps."""
    config = os.path.join(get_package_share_directory('dynsim_ros'), 'config',
                          'scenario_table.yaml')
    return LaunchDescription([
        Node(package='dynsim_ros', executable='table_plant', name='table',
             namespace='/table', parameters=[config],
             remappings=[('force', 'command')], output='screen'),
        Node(package='dynsim_ros', executable='sensor', name='sensor',
             namespace='/table', parameters=[config],
             remappings=[('input', 'position')], output='screen'),
        Node(package='dynsim_ros', executable='controller', name='controller',
             namespace='/table', parameters=[config], output='screen'),
        Node(package='dynsim_ros', executable='signal', name='signal',
             namespace='/table', parameters=[config],
             remappings=[('signal', 'disturbance')], output='screen'),
    ])
