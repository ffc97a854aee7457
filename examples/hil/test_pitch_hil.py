"""
Hardware-in-the-loop style test: our own pitch controller in the aircraft-pitch loop.

The ``dynsim_loop`` fixture comes from the dynsim_ros pytest plugin (no
conftest needed).  It runs ``loop aircraft_pitch --clock lockstep
--controller-command '...'``: the plant, the attitude sensor and a clock
node in lockstep, with our controller node (``pitch_controller.py``, plain
rclpy) started by the runner in place of the package's controller, then
judges the step against the scenario's requirements.
"""

import pathlib
import shlex
import sys

import numpy as np
import pytest

CONTROLLER = pathlib.Path(__file__).resolve().parent / 'pitch_controller.py'
COMMAND = f'{shlex.quote(sys.executable)} {shlex.quote(str(CONTROLLER))}'


@pytest.mark.ros
@pytest.mark.slow
def test_pitch_controller_meets_the_requirements_in_lockstep(dynsim_loop):
    """Overshoot, rise time, settling time and steady-state error within the spec."""
    result = dynsim_loop('aircraft_pitch', clock='lockstep', controller_command=COMMAND,
                         duration=12.0)
    assert result.healthy, result.summary()
    assert result.requirements == {'overshoot_max': True, 'rise_time_max': True,
                                   'settling_time_max': True,
                                   'steady_state_error_max': True}, result.summary()
    assert result.passed
    # The elevator never went past its +-0.35 rad travel.
    assert np.nanmax(np.abs(result.trace['command'])) <= 0.35
    # The pitch ends at the 0.2 rad setpoint.
    assert abs(result.trace['output'][-1] - 0.2) < 0.004
