"""``loop`` under the clock node: lockstep determinism, paced runs, external controllers."""

import pathlib
import subprocess
import sys

from conftest import installed
from dynsim_ros.loop import offline
from dynsim_ros.loop.judging.evaluation import evaluate
from dynsim_ros.loop.online import runner as online
from dynsim_ros.loop.scenario import load_scenario, SCENARIO_NAMES
import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

HERE = pathlib.Path(__file__).resolve().parent
SIGNALS = ('output', 'setpoint', 'measurement', 'command')


def judged(trace, scenario):
    """Return each judged signal of a trace up to the end of the window, as (t, v) arrays."""
    end = trace.step_time(scenario.step) + scenario.duration + 1e-9
    return {name: getattr(trace, name).between(-1.0, end) for name in SIGNALS}


def busy_core():
    """Start a process that keeps one core busy."""
    return subprocess.Popen([sys.executable, '-c', 'while True: pass'])


def test_lockstep_is_bit_identical_under_load_and_equals_offline_sample():
    scenario = load_scenario('aircraft_pitch', duration=0.5)
    first, health = online.run(scenario, clock='lockstep')
    assert health.healthy, health.problems
    hog = busy_core()
    try:
        second, health2 = online.run(scenario, clock='lockstep')
    finally:
        hog.kill()
        hog.wait()
    assert health2.healthy, health2.problems
    reference = offline.run(scenario, transport='sample')
    a, b, ref = (judged(t, scenario) for t in (first, second, reference))
    for name in SIGNALS:
        assert np.array_equal(a[name].t, b[name].t) and np.array_equal(a[name].v, b[name].v), \
            f'{name}: two lockstep runs differ'
        assert a[name].t.size == ref[name].t.size > 20, name
        assert np.max(np.abs(a[name].t - ref[name].t)) <= 1e-9, name
        assert np.max(np.abs(a[name].v - ref[name].v)) <= 1e-9, name
    # The step happens in the window: the command moves.
    assert np.ptp(a['command'].v) > 0.05
    metrics = [{k: repr(v) for k, v in evaluate(scenario, t).metrics.items()}
               for t in (first, second)]
    assert metrics[0] == metrics[1]
    assert health.clock == 'lockstep' and health.sim_time > 5.5 and health.wall_time > 0


@pytest.mark.parametrize('name', [n for n in SCENARIO_NAMES if n != 'aircraft_pitch'])
def test_every_shipped_scenario_in_lockstep_equals_offline_sample(name):
    """Also a plant with an input nobody drives (two_tank's inflow2) and a disturbance."""
    scenario = load_scenario(name, duration=0.5)
    trace, health = online.run(scenario, clock='lockstep')
    assert health.healthy, health.problems
    a, ref = judged(trace, scenario), judged(offline.run(scenario, transport='sample'),
                                             scenario)
    for signal in SIGNALS:
        assert a[signal].t.size == ref[signal].t.size > 5, signal
        assert np.max(np.abs(a[signal].v - ref[signal].v)) <= 1e-9, signal


#: Event triggers with sample times that match their inputs (aircraft: a frame every 10 ms;
#: with dropouts, at which the controller does not compute), and with the default ones
#: (0.02 s: a mismatch, reported; the numbers still agree).
EVENT_BLOCKS = {
    'matched': {'sensor': {'trigger': 'event', 'sample_time': 0.01,
                           'dropout_probability': 0.1},
                'controller': {'trigger': 'event', 'sample_time': 0.01}},
    'default sample times': {'sensor': {'trigger': 'event'},
                             'controller': {'trigger': 'event'}},
}


@pytest.mark.parametrize('which', list(EVENT_BLOCKS))
def test_an_event_triggered_scenario_in_lockstep_equals_offline_sample(which, tmp_path):
    """In lockstep an event-triggered node acts at each input sample, as offline."""
    path = tmp_path / 'event.yaml'
    path.write_text(''.join(
        f'/**/{role}:\n  ros__parameters:\n'
        + ''.join(f'    {k}: {v}\n' for k, v in values.items())
        for role, values in EVENT_BLOCKS[which].items()))
    scenario = load_scenario('aircraft_pitch', params_files=[str(path)], duration=0.5)
    trace, health = online.run(scenario, clock='lockstep')
    if which == 'matched':
        assert health.healthy, health.problems
    else:
        roles = [p.split(':')[0] for p in health.problems[:2]]
        assert roles == ['the sensor', 'the controller'], health.problems
    a, ref = judged(trace, scenario), judged(offline.run(scenario, transport='sample'),
                                             scenario)
    assert 'controller triggered by each measurement' in offline.run(scenario).note
    for signal in SIGNALS:
        assert a[signal].t.size == ref[signal].t.size > 20, signal
        assert np.max(np.abs(a[signal].t - ref[signal].t)) <= 1e-9, signal
        assert np.max(np.abs(a[signal].v - ref[signal].v)) <= 1e-9, signal
    # A command at each measurement's instant, on that measurement (no sample of delay);
    # none at a dropped one.
    assert np.array_equal(a['command'].t, a['measurement'].t)
    if which == 'matched':
        assert a['measurement'].t.size < 0.95 * a['output'].t.size
    assert np.ptp(a['command'].v) > 0.05


def run_loop(*args, timeout=240):
    """Run the installed ``loop``; return ``(status, output)``."""
    proc = subprocess.run([installed('loop'), *args], capture_output=True, text=True,
                          timeout=timeout)
    return proc.returncode, proc.stdout + proc.stderr


def test_paced_run_reports_wall_time_and_achieved_rate():
    status, out = run_loop('aircraft_pitch', '--clock', 'paced', '--real-time-factor', '2',
                           '--duration', '1')
    assert status in (0, 1), out
    line = next(ln for ln in out.splitlines() if ln.strip().startswith('clock '))
    words = line.split()
    assert words[1] == 'paced:'
    achieved = float(words[-1])
    # The run spans connecting and starting too; a bound that holds on a loaded machine.
    assert 1.2 < achieved < 2.1, line
    assert 'run HEALTHY' in out


def test_external_controller_command_in_lockstep():
    status, out = run_loop('aircraft_pitch', '--clock', 'lockstep', '--duration', '2',
                           '--controller-command',
                           f'{sys.executable} {HERE / "external_pid.py"}')
    assert status in (0, 1), out
    assert 'external controller: /aircraft_pitch/user_pid' in out
    assert 'run HEALTHY' in out
    assert 'PASS  overshoot < 10 %' in out


def test_external_controller_that_never_comes_is_one_clear_error():
    scenario = load_scenario('aircraft_pitch', duration=0.5)
    with pytest.raises(online.OnlineError) as err:
        online.run(scenario, controller='external', clock='lockstep', external_timeout=2.0)
    assert str(err.value).startswith(
        'no external controller within 2 s: waited for a node that subscribes '
        '/aircraft_pitch/measurement and /aircraft_pitch/setpoint and publishes '
        '/aircraft_pitch/command')


def test_external_controller_that_cannot_match_is_one_clear_error():
    # Its command publisher is best effort: our reliable subscriptions never take it.
    scenario = load_scenario('aircraft_pitch', duration=0.5)
    command = (f'{sys.executable} {HERE / "external_pid.py"} --ros-args '
               '-p command_best_effort:=true')
    with pytest.raises(online.OnlineError) as err:
        online.run(scenario, clock='lockstep', controller_command=command,
                   external_timeout=8.0)
    text = str(err.value)
    # Which of the loop's command subscriptions is named first (the clock's, the plant's,
    # the runner's) depends on discovery order; each refuses the best-effort publisher.
    assert text.startswith('the external controller did not connect within 8 s: waited for '
                           'the subscription of /'), text
    assert "on /aircraft_pitch/command to accept its publisher's QoS" in text, text
    assert text.endswith('(topics /aircraft_pitch/measurement, /aircraft_pitch/setpoint, '
                         '/aircraft_pitch/command)'), text


@pytest.mark.parametrize('args, text', [
    (['--offline', '--clock', 'lockstep'], 'it takes neither --clock'),
    (['--clock', 'paced', '--real-time-factor', '0'], '--real-time-factor 0.0: a number'),
    (['--controller-command', ' '], '--controller-command is empty'),
    (['--clock', 'fast'], "argument --clock: invalid choice: 'fast'"),
])
def test_usage_errors_exit_2(args, text):
    status, out = run_loop('aircraft_pitch', *args, timeout=30)
    assert status == 2 and text in out, out


def test_external_controller_in_lockstep_gives_the_same_numbers_every_run():
    """Lockstep runs with the plain-rclpy external PID give bit-identical signals, loaded too."""
    scenario = load_scenario('aircraft_pitch', duration=1.0)
    command = f'{sys.executable} {HERE / "external_pid.py"}'
    runs = [online.run(scenario, clock='lockstep', controller_command=command)]
    hog = busy_core()
    try:
        runs.append(online.run(scenario, clock='lockstep', controller_command=command))
    finally:
        hog.kill()
        hog.wait()
    for _, health in runs:
        assert health.healthy, health.problems
    a, b = (judged(trace, scenario) for trace, _ in runs)
    for name in SIGNALS:
        assert a[name].t.size > 20, name
        assert np.array_equal(a[name].t, b[name].t) and np.array_equal(a[name].v, b[name].v), \
            f'{name}: two lockstep runs with the external controller differ'
