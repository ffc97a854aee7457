"""
Launch the closed-loop scenario 'aircraft_pitch': pitch attitude hold.

Starts the plant, sensor and controller nodes in the namespace
``/aircraft_pitch`` with ``config/scenario_aircraft_pitch.yaml``: the plant's
``elevator_cmd`` input listens to ``/aircraft_pitch/command``, the sensor
measures ``/aircraft_pitch/pitch`` and the controller steps the pitch command
by 0.2 rad five seconds after it starts.  The ``loop aircraft_pitch``
command starts the same nodes and judges the run.

Arguments: ``doc/scenario.md`` (section "Launch files").
"""

from dynsim_ros.loop.online.launching import launch_description


def generate_launch_description():
    """Return the launch arguments and the nodes of the scenario 'aircraft_pitch'."""
    return launch_description('aircraft_pitch')
