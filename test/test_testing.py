"""
The pytest harness ``dynsim_ros.testing``: ``run_loop`` and the ``dynsim_loop`` fixture.

``run_loop`` runs the installed ``loop`` (nodes as processes, real DDS) on
a user's scenario file with a short step, and its result is checked against
the physics of that loop and against its own trace, by hand.  The plugin is
checked from a test file in a directory without a conftest, in a pytest of
its own.
"""

import os
import pathlib
import subprocess
import sys
import time

from dynsim_ros.loop.scenario import ScenarioError
from dynsim_ros.testing import loop_argv, LoopError, run_loop
import numpy as np
import pytest

#: A first-order lag dx/dt = -x + u under PI control, its step 2 s after the start.
LTI = """
/quick/lti:
  ros__parameters:
    a: [-1.0]
    b: [1.0]
    c: [1.0]
    state_names: [x]
    input_names: [u]
    output_names: ['y']
    step_size: 0.01
    diagnostics_period: 0.2
    # A loaded machine makes the plant late, not slip: the run stays judged.
    max_catch_up_frames: 1000
/quick/sensor:
  ros__parameters:
    sample_time: 0.02
/quick/controller:
  ros__parameters:
    type: pid
    sample_time: 0.02
    kp: 2.0
    ki: 2.0
    setpoint_profile: 'step:0.0,1.0,2.0'
dynsim_loop:
  ros__parameters:
    plant: lti
    command_input: u
    controlled_output: x
    duration: 3.0
    spec:
      overshoot_max: 10.0
      command_max: 2.5
"""


@pytest.fixture
def quick(tmp_path):
    """Return the path of the quick LTI scenario file."""
    path = tmp_path / 'quick.yaml'
    path.write_text(LTI)
    return str(path)


def test_arguments_are_the_loop_options():
    """Each keyword maps onto the loop option it names."""
    assert loop_argv('tank', clock='wall') == ['tank']
    assert loop_argv('x.yaml', clock='wall', duration=2, params_files=['a.yaml', 'b.yaml']) \
        == ['x.yaml', '--duration', '2.0', '--params-file', 'a.yaml', '--params-file',
            'b.yaml']
    assert loop_argv('tank', clock='wall', controller='external') == \
        ['tank', '--controller', 'external']
    assert loop_argv('tank', clock='wall', controller_command='python3 c.py -x') == \
        ['tank', '--controller', 'external', '--controller-command', 'python3 c.py -x']


@pytest.mark.parametrize('kwargs, message', [
    ({'clock': 'sundial'}, "clock 'sundial' is not allowed"),
    ({'clock': 'wall', 'controller': 'mine'}, "controller 'mine' is not allowed"),
    ({'clock': 'wall', 'real_time_factor': 0.0}, 'real_time_factor 0.0 is not allowed'),
])
def test_bad_arguments_are_refused(kwargs, message):
    """A clock, controller or rate that is not allowed is a ValueError naming it."""
    with pytest.raises(ValueError, match=message):
        run_loop('tank', **kwargs)


def test_a_bad_scenario_fails_before_anything_starts(tmp_path):
    """An unknown scenario or a malformed file raises ScenarioError, no process is run."""
    with pytest.raises(ScenarioError, match="unknown scenario 'submarine'"):
        run_loop('submarine', clock='wall')
    bad = tmp_path / 'bad.yaml'
    bad.write_text(LTI.replace('/quick/', '/bad/').replace('plant: lti', 'plant: boat'))
    with pytest.raises(ScenarioError, match='dynsim_loop.plant'):
        run_loop(str(bad), clock='wall')


@pytest.mark.ros
def test_run_loop_gives_metrics_requirements_health_and_trace(quick, tmp_path):
    """A lockstep run (the default) of the quick loop: judged, healthy, its trace agrees."""
    result = run_loop(quick, directory=tmp_path / 'run0')
    assert result.healthy, result.summary()
    assert result.status == 0 and result.scenario == 'quick'
    assert result.requirements == {'overshoot_max': True, 'command_range': True}
    assert result.passed
    for key in ('rise_time', 'overshoot', 'settling_time', 'steady_state_error',
                'peak_command'):
        assert isinstance(result.metrics[key], float), key
    trace = result.trace
    assert list(trace) == ['t', 'setpoint', 'measurement', 'command', 'output']
    t, x = trace['t'], trace['output']
    # One row per plant frame, every frame: simulated time 0.01 s apart from 0.
    assert np.allclose(np.diff(t), 0.01, rtol=0, atol=1e-9) and t[0] == 0.0
    # The closed loop's DC gain is 1 (integral action): x ends at the setpoint.
    assert x[-1] == pytest.approx(1.0, abs=0.03)
    # The overshoot from the trace by hand: peak after the step over the unit step.
    t_step = result.record['step']['time']
    after = (t >= t_step) & (t <= t_step + 3.0)
    by_hand = max(0.0, (x[after].max() - 1.0) * 100.0)
    assert result.metrics['overshoot'] == pytest.approx(by_hand, abs=1e-9)
    # The largest command after the step, by hand, from the held command column.
    commands = trace['command'][after]
    assert result.metrics['peak_command'] >= np.nanmax(np.abs(commands)) - 1e-12
    assert (tmp_path / 'run0' / 'result.json').is_file()
    assert 'run HEALTHY' in result.output or not result.healthy


PLUGIN_TEST = """
import pytest
from dynsim_ros.loop.scenario import ScenarioError


def test_fixture_is_there(dynsim_loop):
    with pytest.raises(ScenarioError, match="unknown scenario 'nowhere'"):
        dynsim_loop('nowhere', clock='wall')
"""


def test_the_fixture_needs_no_conftest(tmp_path):
    """A test file alone, in a directory of its own, gets ``dynsim_loop`` from the plugin."""
    (tmp_path / 'test_user.py').write_text(PLUGIN_TEST)
    res = subprocess.run([sys.executable, '-m', 'pytest', '-p', 'no:cacheprovider', '-q',
                          '--rootdir', str(tmp_path), str(tmp_path / 'test_user.py')],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path,
                         # The outer run's PYTEST_ADDOPTS (a second -q) would hide the count.
                         env={k: v for k, v in os.environ.items() if k != 'PYTEST_ADDOPTS'})
    assert res.returncode == 0, res.stdout + res.stderr
    assert '1 passed' in res.stdout


def _running(marker):
    """Return the command lines of running processes that contain ``marker``."""
    out = []
    for cmdline in pathlib.Path('/proc').glob('[0-9]*/cmdline'):
        try:
            text = cmdline.read_bytes().replace(b'\0', b' ').decode(errors='replace')
        except OSError:
            continue
        if marker in text:
            out.append(text)
    return out


@pytest.mark.ros
def test_a_run_past_its_timeout_is_stopped_and_reported(quick, tmp_path):
    """``timeout`` stops loop (and so its nodes) with SIGINT and raises a LoopError."""
    with pytest.raises(LoopError, match='did not finish within 2 s'):
        run_loop(quick, clock='wall', timeout=2.0, directory=tmp_path)
    deadline = time.monotonic() + 15.0
    while _running(str(tmp_path)) or _running('__ns:=/quick'):
        assert time.monotonic() < deadline, _running('__ns:=/quick')
        time.sleep(0.2)
