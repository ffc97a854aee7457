"""
Launch the closed-loop scenario 'aircraft_pitch': pitch attitude hold.

Starts the plant, sensor and controller nodes in the namespace
``/aircraft_pitch`` with ``config/scenario_aircraft_pitch.yaml``: the plant's
``elevator_cmd`` input listens to ``/aircraft_pitch/command``, the sensor
measures ``/aircraft_pitch/pitch`` and the controller steps the pitch command
by 0.2 rad five seconds after it starts.  The ``loop aircraft_pitch``
command starts the same nodes and judges the run.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description():
    """Return the aircraft pitch scenario's nodes with namespace, parameters and remaps."""
    config = os.path.join(get_package_share_directory('dynsim_ros'), 'config',
                          'scenario_aircraft_pitch.yaml')
    return LaunchDescription([
        Node(package='dynsim_ros', executable='aircraft_pitch_plant', name='aircraft_pitch',
             namespace='/aircraft_pitch', parameters=[config],
             remappings=[('elevator_cmd', 'command')], output='screen'),
        Node(package='dynsim_ros', executable='sensor', name='sensor',
             namespace='/aircraft_pitch', parameters=[config],
             remappings=[('input', 'pitch')], output='screen'),
        Node(package='dynsim_ros', executable='controller', name='controller',
             namespace='/aircraft_pitch', parameters=[config], output='screen'),
    ])
