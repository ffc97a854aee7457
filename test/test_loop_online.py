"""
The closed-loop scenarios in real time over real topics, against the offline loop.

Each scenario's nodes run as processes (the installed executables) and are
recorded over DDS by the runner's monitor.  Its step metrics must lie within
the envelope of the two offline transport models, widened by a tolerance:

- The offline ``none`` model has no delay between the nodes, ``sample`` one
  sample per hop; online, each hop waits for its receiver's next tick, a
  delay between those two (the nodes' timers have random relative phases).
- What neither models: DDS latency (well under 1 ms per hop on one host,
  a tenth of a plant frame), wake-up jitter (a few ms on a loaded machine),
  and the sensor noise seen at other moments (same seed, slightly different
  signal).  The metrics are taken from the 100 Hz plant frames.

Tolerances beyond the envelope: rise time 0.05 s (five frames: the
interpolated 10 % and 90 % crossings move by about a frame with the jitter);
overshoot 0.5 percentage points and steady-state error 0.3 points (the
envelopes themselves span about 0.2 points; noise of 0.1 % of the step and
jitter add less than that); settling time 0.5 s (the response enters the 2 %
band on a slow tail, where a change of 0.1 % of the step moves the crossing
by about 0.15 s); the table's reduction factor 0.3 (about 1.5 mm of the
25 mm peak, a delay change of about 2 ms at the peak's rate of rise).
The default tunings must also meet the specs online.

The envelope holds while the online hops stay within the offline ``sample``
model; a node timer that fires late on a busy machine (other test runs on
the two cores) adds delay beyond it, which the runner measures and counts
(``Health.beyond_model``).  A run with more than 1 % of its latency samples
beyond the model, or with a plant slip after the step, was disturbed by the
machine rather than by the loop: it is run once more, and the test fails if
the second run is disturbed too.

The durations are shortened (tank 8 s, aircraft 10 s, table 2 s after the
step) so that all runs take well under two minutes.
"""

import re
import subprocess

from conftest import installed
from dynsim_ros.loop import offline, online
from dynsim_ros.loop.evaluation import evaluate
from dynsim_ros.loop.processes import OnlineError
from dynsim_ros.loop.scenario import load_scenario
import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

TOLERANCE = {'rise_time': 0.05, 'overshoot': 0.5, 'settling_time': 0.5,
             'steady_state_error': 0.3}


def _envelope(scenario, passive=None):
    """Return the offline metrics of both transport models."""
    return [evaluate(scenario, offline.run(scenario, transport=t), passive).metrics
            for t in ('none', 'sample')]


def _assert_within(key, value, envelope, tol):
    """Assert that ``value`` lies within the offline envelope widened by ``tol``."""
    low = min(m[key] for m in envelope) - tol
    high = max(m[key] for m in envelope) + tol
    assert low <= value <= high, f'{key} online {value:.4g} outside [{low:.4g}, {high:.4g}]'


def _disturbed(health):
    """Return why a run was disturbed by the machine's load, or '' if it was not."""
    if health.window.get('slips'):
        return f'plant slipped after the step: {health.problems}'
    if health.beyond_model > 0.01 * health.latency_samples:
        return (f'{health.beyond_model} of {health.latency_samples} latency samples beyond '
                'the offline transport model')
    return ''


def _run(scenario, attempts=2):
    """Run the scenario online; once more if the machine disturbed the first run."""
    reasons = []
    for _ in range(attempts):
        trace, health = online.run(scenario)
        reason = _disturbed(health)
        if not reason:
            return trace, health
        reasons.append(reason)
    pytest.fail(f'every run was disturbed: {reasons}')


def _assert_healthy(health, scenario):
    """Assert a healthy run whose nodes all exited 0."""
    assert health.healthy, health.problems
    assert set(health.exit_codes) == {n.name for n in scenario.nodes()}
    assert all(code == 0 for code in health.exit_codes.values())
    assert health.window.get('slips') == 0
    assert health.frames_received >= 0.95 * scenario.duration / scenario.publish_period


@pytest.mark.parametrize('name, duration, spec', [
    ('tank', 8.0, {'overshoot': 5.0}),
    ('aircraft_pitch', 10.0, {'overshoot': 10.0, 'rise_time': 2.0, 'settling_time': 10.0,
                              'steady_state_error': 2.0}),
])
def test_setpoint_scenario_online_matches_offline(name, duration, spec):
    """The online step metrics meet the spec and match the offline loop."""
    scenario = load_scenario(name, duration=duration)
    trace, health = _run(scenario)
    _assert_healthy(health, scenario)
    metrics = evaluate(scenario, trace).metrics
    for key, limit in spec.items():
        assert metrics[key] < limit, (key, metrics[key])
    envelope = _envelope(scenario)
    for key, tol in TOLERANCE.items():
        _assert_within(key, metrics[key], envelope, tol)
    if name == 'tank':
        assert np.all(trace.command.v >= 0.0) and np.all(trace.command.v <= 1e-3)
    # The recorded signals are complete: one measurement and command per sample time.
    t0 = trace.step_time(scenario.step)
    for series, role in ((trace.measurement, 'sensor'), (trace.command, 'controller')):
        count = len(series.between(t0, t0 + duration))
        assert count >= 0.95 * duration / scenario.sample_time(role)
    # Latencies are measured and bounded by the hops' sample times (plus slack for jitter).
    lat = health.latency
    assert max(lat['command_plant']) < scenario.step_size + 0.03
    assert np.median(lat['sensor_command']) < scenario.sample_time('controller')


def test_table_online_cuts_the_peak_as_offline():
    """The table's peak reduction online meets the spec and matches the offline loop."""
    scenario = load_scenario('table', duration=2.0)
    passive = offline.passive_peak(scenario)[0]
    trace, health = _run(scenario)
    _assert_healthy(health, scenario)
    metrics = evaluate(scenario, trace, passive).metrics
    assert metrics['peak_reduction'] >= 3.0
    _assert_within('peak_reduction', metrics['peak_reduction'],
                   _envelope(scenario, passive), 0.3)


def test_console_script_runs_a_scenario_in_real_time():
    """``loop table`` starts the nodes, reports health and verdicts and exits 0."""
    for attempt in range(2):
        res = subprocess.run([installed('loop'), 'table', '--duration', '1'],
                             capture_output=True, text=True, timeout=120)
        if res.returncode != 3 or 'slipped' not in res.stdout + res.stderr:
            break
    assert res.returncode == 0, res.stdout + res.stderr
    assert 'run HEALTHY' in res.stdout and 'PASS  peak reduction >= 3x' in res.stdout
    factor = float(re.search(r'reduction factor\s+([0-9.]+) x', res.stdout).group(1))
    assert factor >= 3.0
    for line in ('plant frame -> measurement', 'measurement -> command',
                 'command -> plant frame', 'real-time factor', 'slips'):
        assert line in res.stdout


def test_a_node_that_fails_to_start_is_reported(tmp_path):
    """A node that refuses its parameters ends the run at once with its error line."""
    scenario = load_scenario('tank', duration=1.0)
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/tank/tank:\n  ros__parameters:\n    area: -1.0\n')
    # Past the loader's own checks: only the plant node gets to refuse the file.
    scenario.files = scenario.files + (str(bad),)
    with pytest.raises(OnlineError) as err:
        online.run(scenario)
    message = str(err.value)
    assert 'node tank (tank_plant) exited with status 2' in message
    assert "parameter 'area' = -1.0 is not allowed" in message


def test_cli_refuses_bad_parameters_before_starting_nodes(tmp_path):
    """The console script checks the nodes' parameters first: one error line, status 2."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/tank/controller:\n  ros__parameters:\n    output_min: 1.0\n')
    res = subprocess.run([installed('loop'), 'tank', '--params-file', str(bad)],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert "parameter 'output_max'" in res.stderr and 'Traceback' not in res.stderr
    assert 'starting' not in res.stdout
