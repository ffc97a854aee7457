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
model.  Each run is made once; to hold on a loaded machine (other test runs
on the two cores) the plant gets ``max_catch_up_frames`` of 300 (3 s of
catch-up instead of a tenth), so a late wake-up of the plant is caught up
rather than slipped; a slip then means the plant was starved for 3 s and
fails the test.  Latency is checked against the transport model
the offline envelope assumes: at most 10 % of the samples may exceed it (a
late timer on a busy core), where one more sample of delay on a hop would
put nearly all of them beyond it.

The durations are shortened (tank 8 s, aircraft 10 s, table 2 s after the
step) so that all runs take well under two minutes.
"""

import re
import subprocess

from conftest import installed, LOADED_CATCH_UP
from dynsim_ros.loop import offline
from dynsim_ros.loop.judging.evaluation import evaluate
from dynsim_ros.loop.online import runner as online
from dynsim_ros.loop.online.processes import OnlineError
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


#: Largest distance of the online output from the offline envelope, a share of the scale.
TRACE_BAND = 0.05


def _assert_trace_within(scenario, trace, scale):
    """
    Assert the online output follows the offline outputs, sample by sample (no metrics).

    Each online output sample after the step lies between the two offline runs'
    outputs (transport ``none`` and ``sample``, interpolated to its time, from their
    own steps) widened by ``TRACE_BAND * scale``: a check of the raw signals that does
    not go through :func:`evaluate`, so that a wrong metric cannot hide a wrong run.
    """
    step = scenario.step
    t0 = trace.step_time(step)
    online_window = trace.output.between(t0, t0 + scenario.duration)
    t = online_window.t - t0
    runs = []
    for transport in ('none', 'sample'):
        off = offline.run(scenario, transport=transport)
        s0 = off.step_time(step)
        w = off.output.between(s0, s0 + scenario.duration)
        runs.append(np.interp(t, w.t - s0, w.v))
    low, high = np.minimum(*runs), np.maximum(*runs)
    gap = np.maximum(low - online_window.v, online_window.v - high).max()
    assert len(t) > 10 and gap <= TRACE_BAND * scale, (
        f'online output {gap:.3g} outside the offline envelope (allowed '
        f'{TRACE_BAND * scale:.3g})')


def _assert_within(key, value, envelope, tol):
    """Assert that ``value`` lies within the offline envelope widened by ``tol``."""
    low = min(m[key] for m in envelope) - tol
    high = max(m[key] for m in envelope) + tol
    assert low <= value <= high, f'{key} online {value:.4g} outside [{low:.4g}, {high:.4g}]'


#: Plant frames one late wake-up may catch up before it slips, in these tests.
CATCH_UP = LOADED_CATCH_UP

#: Largest share of latency samples beyond the offline ``sample`` model.
BEYOND_MODEL_SHARE = 0.10


def _load(name, tmp_path, duration, extra=()):
    """Load a scenario with the plant's catch-up budget for a loaded machine."""
    budget = tmp_path / 'catch_up.yaml'
    budget.write_text(f'/{name}/{name}:\n  ros__parameters:\n'
                      f'    max_catch_up_frames: {CATCH_UP}\n')
    return load_scenario(name, params_files=(str(budget), *extra), duration=duration)


def _assert_latency_within_model(health):
    """Assert that the hops' latencies stay within the offline transport model."""
    assert health.latency_samples > 0
    share = health.beyond_model / health.latency_samples
    assert share <= BEYOND_MODEL_SHARE, (
        f'{health.beyond_model} of {health.latency_samples} latency samples beyond the '
        'offline sample model')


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
def test_setpoint_scenario_online_matches_offline(name, duration, spec, tmp_path):
    """The online step metrics meet the spec and match the offline loop."""
    scenario = _load(name, tmp_path, duration)
    trace, health = online.run(scenario)
    _assert_healthy(health, scenario)
    # The envelope below assumes the hops stayed within the transport model: check it first.
    _assert_latency_within_model(health)
    metrics = evaluate(scenario, trace).metrics
    for key, limit in spec.items():
        assert metrics[key] < limit, (key, metrics[key])
    envelope = _envelope(scenario)
    for key, tol in TOLERANCE.items():
        _assert_within(key, metrics[key], envelope, tol)
    _assert_trace_within(scenario, trace, abs(scenario.step.final - scenario.step.initial))
    if name == 'tank':
        assert np.all(trace.command.v >= 0.0) and np.all(trace.command.v <= 1e-3)
    # The recorded signals are complete: one measurement and command per sample time.
    t0 = trace.step_time(scenario.step)
    for series, role in ((trace.measurement, 'sensor'), (trace.command, 'controller')):
        count = len(series.between(t0, t0 + duration))
        assert count >= 0.95 * duration / scenario.sample_time(role)


def test_table_online_cuts_the_peak_as_offline(tmp_path):
    """The table's peak reduction online meets the spec and matches the offline loop."""
    scenario = _load('table', tmp_path, 2.0)
    passive = offline.passive_peak(scenario)[0]
    trace, health = online.run(scenario)
    _assert_healthy(health, scenario)
    _assert_latency_within_model(health)
    metrics = evaluate(scenario, trace, passive).metrics
    assert metrics['peak_reduction'] >= 3.0
    _assert_within('peak_reduction', metrics['peak_reduction'],
                   _envelope(scenario, passive), 0.3)
    _assert_trace_within(scenario, trace, passive)


def _loop(*args):
    """Run the ``loop`` console script; return the finished process."""
    return subprocess.run([installed('loop'), *args], capture_output=True, text=True,
                          timeout=180)


def test_console_script_runs_a_scenario_in_real_time(tmp_path):
    """``loop table`` starts the nodes, reports health and verdicts and exits 0."""
    budget = tmp_path / 'catch_up.yaml'
    budget.write_text(f'/table/table:\n  ros__parameters:\n'
                      f'    max_catch_up_frames: {CATCH_UP}\n')
    res = _loop('table', '--duration', '1', '--params-file', str(budget))
    assert res.returncode == 0, res.stdout + res.stderr
    assert 'run HEALTHY' in res.stdout
    # The verdict is reported; in wall time it may go either way on a heavily loaded
    # machine (the exact 3x verdict is the lockstep tests'), the controller still cuts
    # the peak well below the passive one.
    assert re.search(r'(PASS|FAIL)  peak reduction >= 3x', res.stdout)
    factor = float(re.search(r'reduction factor\s+([0-9.]+) x', res.stdout).group(1))
    assert factor >= 2.0
    for line in ('plant frame -> measurement', 'measurement -> command',
                 'command -> plant frame', 'real-time factor', 'slips'):
        assert line in res.stdout


def test_console_script_exits_3_for_an_unhealthy_run(tmp_path):
    """
    A run that is not healthy exits 3 and says why.

    The sensor samples every 5 s while the controller's measurement_timeout is
    0.5 s: the measurement is stale for most of the run.
    """
    slow = tmp_path / 'slow_sensor.yaml'
    slow.write_text('/table/sensor:\n  ros__parameters:\n    sample_time: 5.0\n')
    res = _loop('table', '--duration', '1', '--params-file', str(slow))
    assert res.returncode == 3, res.stdout + res.stderr
    assert 'run NOT HEALTHY' in res.stdout
    assert 'problem: the controller had a stale measurement' in res.stdout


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
    res = _loop('tank', '--params-file', str(bad))
    assert res.returncode == 2
    assert "parameter 'output_max'" in res.stderr and 'Traceback' not in res.stderr
    assert 'starting' not in res.stdout
