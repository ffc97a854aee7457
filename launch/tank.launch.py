"""
Launch the closed-loop scenario 'tank': level control of the lab-scale tank.

Starts the plant, sensor and controller nodes in the namespace ``/tank`` with
``config/scenario_tank.yaml``: the plant's ``inflow`` input listens to
``/tank/command``, the sensor measures ``/tank/level`` and the controller
steps its setpoint from 0 to 0.2 m five seconds after it starts.  The
``loop tank`` command starts the same nodes and judges the run.

Arguments: ``doc/scenario.md`` (section "Launch files").
"""

from dynsim_ros.loop.online.launching import launch_description


def generate_launch_description():
    """Return the launch arguments and the nodes of the scenario 'tank'."""
    return launch_description('tank')
