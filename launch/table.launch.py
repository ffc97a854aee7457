"""
Launch the closed-loop scenario 'table': active isolation of the table suspension.

Starts the plant, sensor, controller and signal nodes in the namespace
``/table`` with ``config/scenario_table.yaml``: the plant's ``force`` input
listens to ``/table/command``, the signal node publishes the 12 lbf step
force on ``/table/disturbance`` five seconds after it starts, and the
sensor measures ``/table/position``.  The ``loop table`` command starts the
same nodes and judges the run.

Arguments: ``doc/scenario.md`` (section "Launch files").
"""

from dynsim_ros.loop.online.launching import launch_description


def generate_launch_description():
    """Return the launch arguments and the nodes of the scenario 'table'."""
    return launch_description('table')
