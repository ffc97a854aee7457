"""
Launch the closed-loop scenario 'two_tank': level control of tank 2 of two tanks.

Starts the plant, sensor and controller nodes in the namespace ``/two_tank``
with ``config/scenario_two_tank.yaml``: the plant's ``inflow1`` input (tank 1)
listens to ``/two_tank/command``, the sensor measures ``/two_tank/level2``
and the controller steps the tank-2 level setpoint from 0 to 0.1 m five
seconds after it starts.  The ``loop two_tank`` command starts the same
nodes and judges the run.

Arguments: ``doc/scenario.md`` (section "Launch files").
"""

from dynsim_ros.loop.online.launching import launch_description


def generate_launch_description():
    """Return the launch arguments and the nodes of the scenario 'two_tank'."""
    return launch_description('two_tank')
