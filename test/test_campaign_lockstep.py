"""
A lockstep campaign with the example HIL controller (examples/hil/pitch_controller.py).

Two runs, each a ``loop --clock lockstep`` process in a ROS domain of its own
on a local cluster of two workers; the user's controller gets the drawn
``controller.kp`` as a ROS parameter.  Lockstep numbers do not depend on the
machine's load, so ``campaign FILE --run 1`` must print exactly its row's.
"""

import pathlib
import shlex
import sys

from conftest import run_installed
from dynsim_ros.testing import run_campaign
import numpy as np
import pytest

CONTROLLER = pathlib.Path(__file__).resolve().parent.parent / 'examples' / 'hil' / \
    'pitch_controller.py'


@pytest.mark.ros
@pytest.mark.slow
def test_lockstep_campaign_with_the_hil_controller(tmp_path):
    command = f'{shlex.quote(sys.executable)} {shlex.quote(str(CONTROLLER))}'
    path = tmp_path / 'hil.yaml'
    path.write_text(f"""\
scenario: aircraft_pitch
mode: lockstep
controller_command: {command!r}
runs: 2
seed: 3
duration: 3
vary:
  plant.actuator_time_constant: {{uniform: [0.04, 0.06]}}
  controller.kp: {{list: [3.0, 6.0]}}
""")
    table = run_campaign(path, workers=2, out=tmp_path / 'out')
    assert table['healthy'].all(), table
    np.testing.assert_array_equal(table['controller.kp'], [3.0, 6.0])
    # The user's node ran with each drawn gain: the higher one rises faster.
    assert table['metric.peak_command'][1] > table['metric.peak_command'][0]
    rerun = run_installed('campaign', str(path), '--run', '1', timeout=240)
    assert 'run 1 of 2' in rerun.stdout and 'controller.kp = 6.0' in rerun.stdout
    assert 'run HEALTHY' in rerun.stdout
    assert f'starting the controller: {command} --ros-args -p kp:=6.0' in rerun.stdout
    lines = rerun.stdout.splitlines()
    for label, metric, unit in (('overshoot', 'overshoot', '%'),
                                ('peak |command|', 'peak_command', 'rad'),
                                ('steady-state error', 'steady_state_error', '%')):
        line = next(x for x in lines if x.strip().startswith(label))
        assert f'{table[f"metric.{metric}"][1]:.4g} {unit}' in line, line
