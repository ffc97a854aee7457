"""
The closed-loop scenarios offline: default tunings meet the specs; loader and CLI.

The requirements are the issue's (tank overshoot < 5 % with the valve in
[0, 1 L/s]; table peak cut at least 3x against the passive table; aircraft
overshoot < 10 %, rise < 2 s, settling < 10 s, steady-state error < 2 %),
written here, not read from the scenario files.  The passive table's peak is
the analytic step response of example 2.2, not the runner's.
"""

import math
import subprocess

from conftest import installed, share
from dynsim_ros.loop import offline
from dynsim_ros.loop.judging.evaluation import evaluate
from dynsim_ros.loop.scenario import load_scenario, SCENARIO_NAMES, ScenarioError
from dynsim_ros.metrics import step_info
import numpy as np
import pytest

TRANSPORTS = ('none', 'sample')

# Example 2.2 in SI (book rounding) and the 12 lbf step.
MASS, STIFFNESS, DAMPING, FORCE = 18.12907, 656.7256, 58.37561, 53.37866


def _passive_table(t):
    """Return the analytic displacement of the passive table after the step at t = 0."""
    wn = math.sqrt(STIFFNESS / MASS)
    zeta = DAMPING / (2 * math.sqrt(STIFFNESS * MASS))
    wd = wn * math.sqrt(1 - zeta ** 2)
    t = np.asarray(t, dtype=float)
    return FORCE / STIFFNESS * (1 - np.exp(-zeta * wn * t) * (
        np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t)))


def _passive_peak():
    """Return the analytic peak of the passive table: F/k (1 + exp(-pi zeta / sqrt(1-zeta^2)))."""
    zeta = DAMPING / (2 * math.sqrt(STIFFNESS * MASS))
    return FORCE / STIFFNESS * (1 + math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)))


def _scenario(name, *files, **kwargs):
    """Load a scenario from the installed share directory."""
    return load_scenario(name, files, **kwargs)


def _window(scenario, trace):
    """Return ``(t from the step, output)`` over the judged window."""
    t0 = trace.step_time(scenario.step)
    w = trace.output.between(t0, t0 + scenario.duration + 1e-9)
    return w.t - t0, w.v


@pytest.mark.parametrize('transport', TRANSPORTS)
def test_tank_meets_its_spec(transport):
    """The level step overshoots < 5 % and every valve command is in [0, 1e-3] m^3/s."""
    sc = _scenario('tank')
    trace = offline.run(sc, transport=transport)
    t, y = _window(sc, trace)
    info = step_info(t, y, y0=0.0, yfinal=0.2)
    assert info['overshoot'] < 5.0
    assert info['steady_state_error'] < 2.0
    assert np.all(trace.command.v >= 0.0) and np.all(trace.command.v <= 1e-3)
    # The valve really works at its limit while filling (the range is not trivially met).
    assert np.max(trace.command.v) == pytest.approx(1e-3)


@pytest.mark.parametrize('transport', TRANSPORTS)
def test_table_cuts_the_passive_peak_at_least_threefold(transport):
    """The controlled peak displacement is at most a third of the analytic passive one."""
    sc = _scenario('table')
    trace = offline.run(sc, transport=transport)
    t, y = _window(sc, trace)
    factor = _passive_peak() / np.max(np.abs(y))
    assert factor >= 3.0
    ev = evaluate(sc, trace, offline.passive_peak(sc)[0])
    assert ev.metrics['peak_reduction'] == pytest.approx(factor, rel=2e-3)
    assert ev.passed


def test_passive_table_is_the_analytic_response():
    """With the controller off the offline loop gives example 2.2's step response."""
    sc = _scenario('table')
    trace = offline.run(sc, transport='none', controller_on=False)
    t, y = _window(sc, trace)
    assert np.max(np.abs(y - _passive_table(t))) < 1e-7
    peak, when = offline.passive_peak(sc)
    assert peak == pytest.approx(_passive_peak(), rel=2e-3)
    wd = math.sqrt(STIFFNESS / MASS) * math.sqrt(
        1 - (DAMPING / (2 * math.sqrt(STIFFNESS * MASS))) ** 2)
    assert when == pytest.approx(math.pi / wd, abs=0.011)


@pytest.mark.parametrize('transport', TRANSPORTS)
def test_aircraft_pitch_meets_the_tutorial_requirements(transport):
    """A 0.2 rad pitch step: overshoot < 10 %, rise < 2 s, settling < 10 s, sse < 2 %."""
    sc = _scenario('aircraft_pitch')
    trace = offline.run(sc, transport=transport)
    t, y = _window(sc, trace)
    info = step_info(t, y, y0=0.0, yfinal=0.2)
    assert info['overshoot'] < 10.0
    assert info['rise_time'] < 2.0
    assert info['settling_time'] < 10.0
    assert info['steady_state_error'] < 2.0
    # The elevator stays within its +-0.35 rad limit.
    assert np.max(np.abs(trace.command.v)) <= 0.35


@pytest.mark.parametrize('name', SCENARIO_NAMES)
def test_evaluation_verdicts_all_pass(name):
    """Every stated requirement of every scenario passes in both transport models."""
    sc = _scenario(name)
    passive = offline.passive_peak(sc)[0] if sc.disturbance_input else None
    for transport in TRANSPORTS:
        ev = evaluate(sc, offline.run(sc, transport=transport), passive)
        assert ev.verdicts and ev.passed, [(v.text, v.value) for v in ev.verdicts]


def test_transport_sample_adds_one_frame_at_the_plant():
    """With 'sample' the plant sees a new command one frame later than with 'none'."""
    sc = _scenario('tank')
    h = sc.step_size
    levels = {}
    for transport in TRANSPORTS:
        trace = offline.run(sc, transport=transport, duration=0.2)
        t0 = trace.step_time(sc.step)
        k = np.argmin(np.abs(trace.output.t - t0))
        levels[transport] = trace.output.v[k:k + 3]
        # The valve is shut before the step and the tank empty.
        assert np.all(trace.output.v[:k + 1] == 0.0)
    # The command made at the step fills from the next frame ('none') or the one after.
    assert levels['none'][1] > 0.0
    assert levels['sample'][1] == 0.0 and levels['sample'][2] > 0.0
    # One frame at the full valve opening of 1e-3 m^3/s on 0.01 m^2: about 1 mm.
    assert levels['none'][1] == pytest.approx(1e-3 * h / 0.01, rel=0.01)


def test_scenario_wiring_matches_the_spec():
    """Namespaces, executables and remaps are the documented ones."""
    sc = _scenario('aircraft_pitch')
    nodes = {n.role: n for n in sc.nodes()}
    assert sc.namespace == '/aircraft_pitch'
    assert nodes['plant'].executable == 'aircraft_pitch_plant'
    assert nodes['plant'].remaps == (('elevator_cmd', 'command'),)
    assert nodes['sensor'].remaps == (('input', 'pitch'),)
    table = {n.role: n for n in _scenario('table').nodes()}
    assert list(table) == ['plant', 'sensor', 'controller', 'signal']
    assert table['signal'].remaps == (('signal', 'disturbance'),)
    assert table['plant'].remaps == (('force', 'command'),)
    # Sample times are whole multiples of the plant step (the offline loop relies on it).
    for name in SCENARIO_NAMES:
        s = _scenario(name)
        for role in ('sensor', 'controller'):
            ratio = s.sample_time(role) / s.step_size
            assert abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1


def _write(tmp_path, text, name='extra.yaml'):
    """Write a parameters file and return its path."""
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_extra_params_file_overrides_and_wildcards(tmp_path):
    """An extra file retunes a node by fqn or /** key and changes the runner's settings."""
    extra = _write(tmp_path, '/**/controller:\n  ros__parameters:\n    kp: 0.01\n'
                   '/tank/controller:\n  ros__parameters:\n    ki: 0.002\n'
                   'dynsim_loop:\n  ros__parameters:\n    duration: 3.0\n'
                   '    spec:\n      overshoot_max: 1.0\n')
    sc = _scenario('tank', extra)
    assert sc.params['controller']['kp'] == 0.01
    assert sc.params['controller']['ki'] == 0.002
    assert sc.params['controller']['output_max'] == 0.001
    assert sc.duration == 3.0 and sc.spec['overshoot_max'] == 1.0
    assert _scenario('tank', extra, duration=4.0).duration == 4.0


@pytest.mark.parametrize('text, what', [
    ('/tank/controller:\n  ros__parameters:\n    kpp: 1.0\n', "'kpp'"),
    ('/tank/tank:\n  ros__parameters:\n    areaa: 1.0\n', "'areaa'"),
    ('controller:\n  ros__parameters:\n    kp: 1.0\n', "'/tank/controller' or '/\\*\\*/"),
    ('/tank/controller:\n  ros__parameters:\n    setpoint_profile: const:1\n', 'not a step'),
    ('/tank/controller:\n  ros__parameters:\n    sample_time: 0.015\n', 'whole multiple'),
    ('/tank/controller:\n  ros__parameters:\n    type: fuzzy\n', 'fuzzy'),
    ('dynsim_loop:\n  ros__parameters:\n    controlled_output: volume\n', 'volume'),
    ('dynsim_loop:\n  ros__parameters:\n    spec:\n      wobble_max: 1.0\n', 'wobble_max'),
    ('dynsim_loop:\n  ros__parameters:\n    duration: -1.0\n', 'duration'),
    ('/tank/tank: [1, 2\n', 'not valid YAML'),
])
def test_bad_scenario_input_is_a_clear_error(tmp_path, text, what):
    """Mistakes in an extra file are ScenarioErrors naming the key and what is allowed."""
    with pytest.raises(ScenarioError, match=what):
        _scenario('tank', _write(tmp_path, text))


def test_plant_preset_with_a_bare_key_applies_below_namespaced_keys(tmp_path):
    """A plant preset keyed ``tank:`` applies, as the plant node does, under rcl's keys."""
    preset = _write(tmp_path, 'tank:\n  ros__parameters:\n    max_catch_up_frames: 20\n'
                    '    area: 0.02\n', 'preset.yaml')
    sc = _scenario('tank', preset)
    assert sc.params['plant']['max_catch_up_frames'] == 20
    # The scenario file's /tank/tank block sets the area, and rcl's value wins.
    assert sc.params['plant']['area'] == 0.01
    _scenario('tank', share('config', 'tank_lab.yaml'))


def test_unknown_scenario_is_a_clear_error():
    """An unknown scenario name lists the known ones."""
    with pytest.raises(ScenarioError, match='tank, table, aircraft_pitch'):
        load_scenario('submarine')


def _loop(*args):
    """Run the installed ``loop`` script; return the completed process."""
    return subprocess.run([installed('loop'), *args], capture_output=True, text=True,
                          timeout=120)


def test_cli_offline_all_scenarios():
    """``loop all --offline`` reports every scenario with PASS verdicts and exits 0."""
    res = _loop('all', '--offline')
    assert res.returncode == 0, res.stderr
    for name in SCENARIO_NAMES:
        assert f'== {name}:' in res.stdout
    assert 'FAIL' not in res.stdout
    assert res.stdout.count('PASS') >= 7
    assert 'summary' in res.stdout
    # Each scenario reports its plant's characteristic-root error at the step.
    assert res.stdout.count(': root error |e_lambda| ') == len(SCENARIO_NAMES)


def test_cli_failed_requirement_is_visible_and_strict_sets_status_1(tmp_path):
    """A failing requirement is printed FAIL; the status is 0, or 1 with --strict."""
    extra = _write(tmp_path, 'dynsim_loop:\n  ros__parameters:\n    spec:\n'
                   '      rise_time_max: 0.5\n')
    res = _loop('tank', '--offline', '--params-file', extra)
    assert res.returncode == 0
    assert 'FAIL  rise time < 0.5 s' in res.stdout
    strict = _loop('tank', '--offline', '--strict', '--params-file', extra)
    assert strict.returncode == 1


@pytest.mark.parametrize('args, what', [
    (['submarine'], "unknown scenario 'submarine'"),
    (['tank', '--duration', '0', '--offline'], '--duration'),
    (['tank', '--offline', '--transport', 'pigeon'], 'pigeon'),
])
def test_cli_usage_errors_exit_2(args, what):
    """Usage errors are one message and exit status 2, without a traceback."""
    res = _loop(*args)
    assert res.returncode == 2
    assert what in res.stderr and 'Traceback' not in res.stderr


def test_cli_bad_params_file_exits_2(tmp_path):
    """A params file naming an unknown parameter is one error line, status 2."""
    extra = _write(tmp_path, '/tank/controller:\n  ros__parameters:\n    kpp: 1.0\n')
    res = _loop('tank', '--offline', '--params-file', extra)
    assert res.returncode == 2
    assert "parameter 'kpp'" in res.stderr and 'Traceback' not in res.stderr
    missing = _loop('tank', '--offline', '--params-file', str(tmp_path / 'nope.yaml'))
    assert missing.returncode == 2 and 'nope.yaml' in missing.stderr


def test_installed_scenario_files_exist():
    """The scenario configs are installed where the runner and launch files look."""
    for name in SCENARIO_NAMES:
        path = share('config', f'scenario_{name}.yaml')
        assert load_scenario(name).files[0] == path
