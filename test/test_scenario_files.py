"""
Scenario files given by path, their reference page, and ``loop --csv`` / ``--json``.

All offline (no ROS): a user's file outside the package for the ``lti``
plant, the refusals a user meets, the shipped ``two_tank`` scenario's
requirements, and the machine-readable results checked against the loop's
own trace and against values worked out here.
"""

import json
import math
import subprocess

from conftest import installed, REPO
from dynsim_ros.loop import offline
from dynsim_ros.loop.judging.evaluation import evaluate
from dynsim_ros.loop.output import results
from dynsim_ros.loop.scenario import (load, LOOP_DEFAULTS, LOOP_KEYS, SCENARIO_NAMES,
                                      ScenarioError, SPEC_KEYS)
import numpy as np
import pytest

DOC = REPO / 'doc' / 'scenario.md'

#: A user's scenario: a first-order lag dx/dt = -x + u under PI control.
LTI = """
/{name}/lti:
  ros__parameters:
    a: [-1.0]
    b: [1.0]
    c: [1.0]
    state_names: [x]
    input_names: [u]
    output_names: ['y']
    step_size: 0.01
/{name}/sensor:
  ros__parameters:
    sample_time: 0.02
/{name}/controller:
  ros__parameters:
    type: pid
    sample_time: 0.02
    kp: 2.0
    ki: 2.0
    setpoint_profile: 'step:0.0,1.0,1.0'
dynsim_loop:
  ros__parameters:
    plant: lti
    command_input: u
    controlled_output: x
    duration: 5.0
    spec:
      overshoot_max: 10.0
"""


def _write(tmp_path, filename, name):
    """Write the LTI scenario with blocks keyed ``/<name>/...``; return its path."""
    path = tmp_path / filename
    path.write_text(LTI.format(name=name))
    return path


def test_reference_page_names_every_key_and_default():
    """doc/scenario.md lists every runner key, requirement and default the code knows."""
    text = DOC.read_text()
    for key in LOOP_KEYS:
        assert f'| `{key}` |' in text, key
    for key in SPEC_KEYS:
        assert f'| `spec.{key}` |' in text, key
    for key, default in LOOP_DEFAULTS.items():
        row = next(line for line in text.splitlines() if line.startswith(f'| `{key}` |'))
        assert f'`{default!r}`' in row or (default == '' and "`''`" in row), (key, row)
    for name in SCENARIO_NAMES:
        assert f'`{name}`' in text
    for column in results.TRACE_COLUMNS:
        assert f'| `{column}` |' in text


def test_a_user_file_anywhere_is_a_scenario_named_after_it(tmp_path):
    """``scenario_my_lti.yaml`` and ``my_lti.yaml`` are both /my_lti, for the lti plant."""
    for filename in ('scenario_my_lti.yaml', 'my_lti.yaml'):
        scenario = load(str(_write(tmp_path, filename, 'my_lti')))
        assert scenario.name == 'my_lti' and scenario.namespace == '/my_lti'
        assert scenario.plant == 'lti' and scenario.files[0] == str(tmp_path / filename)
        assert [n.executable for n in scenario.nodes()] == ['lti_plant', 'sensor',
                                                            'controller']
        assert scenario.nodes()[0].remaps == (('u', 'command'),)
        assert scenario.settling_threshold == 0.02       # doc/scenario.md's default


def test_settling_threshold_is_read_from_the_file(tmp_path):
    """A file's ``settling_threshold: 0.07`` is the scenario's band, and evaluate's."""
    path = tmp_path / 'my_lti.yaml'
    path.write_text(LTI.format(name='my_lti').replace(
        '    duration: 5.0\n', '    duration: 5.0\n    settling_threshold: 0.07\n'))
    scenario = load(str(path))
    assert scenario.settling_threshold == 0.07
    trace = offline.run(scenario)
    wide = evaluate(scenario, trace).metrics['settling_time']
    narrow = evaluate(load(str(_write(tmp_path, 'my_lti.yaml', 'my_lti'))),
                      trace).metrics['settling_time']
    assert wide < narrow                          # a wider band is reached sooner


def test_user_scenario_meets_its_requirement_offline(tmp_path):
    """The lag x' = -x + u under PI: no overshoot, settled near the setpoint."""
    scenario = load(str(_write(tmp_path, 'my_lti.yaml', 'my_lti')))
    evaluation = evaluate(scenario, offline.run(scenario))
    assert evaluation.passed
    assert evaluation.metrics['overshoot'] < 10.0
    # PI with kp = ki = 2 on 1/(s+1): closed loop 2/(s^2 + 3 s + 2) without delay, poles
    # -1 and -2, so about 98 % of the step within 5 s; the loop delays change it little.
    assert evaluation.metrics['final_value'] == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize('filename, name, message', [
    ('my_lti.yaml', 'tank', "the key '/tank/lti' selects no node of the scenario 'my_lti'"),
    ('my-lti.yaml', 'my-lti', "the name 'my-lti' from its file name is its namespace"),
])
def test_a_file_that_does_not_fit_its_name_is_refused(tmp_path, filename, name, message):
    """Blocks keyed for another namespace, or a name that is not a ROS name."""
    with pytest.raises(ScenarioError, match=message):
        load(str(_write(tmp_path, filename, name)))


def test_missing_file_is_one_error_line(tmp_path):
    """``loop missing.yaml`` exits 2 with one line naming the file."""
    res = subprocess.run([installed('loop'), str(tmp_path / 'missing.yaml'), '--offline'],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        f"loop: error: {tmp_path / 'missing.yaml'}: scenario file "
        f"'{tmp_path / 'missing.yaml'}' does not exist (or is not a file)"]


def test_two_tank_scenario_meets_its_requirements_offline():
    """The shipped two_tank scenario passes under both transport models."""
    scenario = load('two_tank')
    assert scenario.plant == 'two_tank' and scenario.controlled_output == 'level2'
    for transport in offline.TRANSPORTS:
        evaluation = evaluate(scenario, offline.run(scenario, transport=transport))
        assert {v.key for v in evaluation.verdicts} == {
            'overshoot_max', 'settling_time_max', 'steady_state_error_max', 'command_range'}
        assert evaluation.passed, (transport, evaluation.metrics)
        # The level settles where the valve's flow holds it: H2 = R2 F1 (0.1 m at 0.25 L/s).
        assert evaluation.metrics['final_value'] == pytest.approx(0.1, rel=0.02)


def _held_by_hand(times, values, t):
    """Return the latest of ``values`` at or before ``t`` (NaN before the first)."""
    out = math.nan
    for ti, vi in zip(times, values):
        if ti <= t + 1e-9:
            out = vi
    return out


def test_csv_and_json_of_an_offline_run(tmp_path):
    """One row per plant frame with held values; the JSON verdicts are the loop's."""
    csv_path, json_path = tmp_path / 'run.csv', tmp_path / 'run.json'
    res = subprocess.run([installed('loop'), 'table', '--offline', '--duration', '1',
                          '--csv', str(csv_path), '--json', str(json_path)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert csv_path.read_text().splitlines()[0] == \
        't,setpoint,measurement,command,output,disturbance'
    table = results.read_csv(csv_path)
    scenario = load('table', duration=1.0)
    trace = offline.run(scenario)
    h = scenario.step_size
    # One row per plant frame, on the frame grid from 0 to the end of the judged window.
    n = table['t'].size
    assert np.array_equal(table['t'], np.arange(n) * h)
    assert table['t'][-1] == pytest.approx(trace.step_time(scenario.step) + 1.0, abs=1e-9)
    assert np.array_equal(table['output'], trace.output.v[:n])
    # Held samples: spot-check rows against the raw series, by hand.
    for i in (0, 1, 2, 7, table['t'].size // 2, table['t'].size - 1):
        t = table['t'][i]
        for column, series in (('command', trace.command), ('measurement',
                               trace.measurement), ('disturbance', trace.disturbance)):
            expected = _held_by_hand(series.t, series.v, t)
            got = table[column][i]
            assert (math.isnan(expected) and math.isnan(got)) or got == expected, (column, i)
    document = json.loads(json_path.read_text())
    assert document['format'] == results.JSON_FORMAT and document['status'] == 0
    (run,) = document['runs']
    evaluation = evaluate(scenario, trace, offline.passive_peak(scenario)[0])
    assert run['scenario'] == 'table' and run['mode'] == 'offline'
    assert run['requirements'] == {v.key: v.passed for v in evaluation.verdicts}
    assert run['metrics']['peak_reduction'] == evaluation.metrics['peak_reduction']
    assert run['passed'] is evaluation.passed and run['healthy'] is True
    assert run['problems'] == [] and run['error'] is None and run['csv'] == str(csv_path)
    assert run['signals']['disturbance']['name'] == scenario.disturbance_input
    assert run['step']['time'] == pytest.approx(evaluation.step_time)


def test_json_of_a_failed_load_and_csv_per_scenario(tmp_path):
    """A run that cannot start is an error record; several scenarios get a CSV each."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text(LTI.format(name='bad').replace('duration: 5.0', 'duration: -1.0'))
    good = _write(tmp_path, 'good.yaml', 'good')
    json_path = tmp_path / 'out.json'
    res = subprocess.run([installed('loop'), str(good), str(bad), '--offline',
                          '--csv', str(tmp_path / 'trace.csv'), '--json', str(json_path)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    document = json.loads(json_path.read_text())
    assert document['status'] == 2
    first, second = document['runs']
    assert first['passed'] is True and first['status'] == 0
    assert second['status'] == 2 and second['passed'] is False and second['healthy'] is False
    assert 'duration' in second['error'] and second['problems'] == [second['error']]
    assert first['csv'] == str(tmp_path / 'trace_good.csv')
    assert results.read_csv(first['csv'])['t'].size == 601   # 1 s + 5 s, 0.01 s frames
    assert sorted(p.name for p in tmp_path.glob('*.csv')) == ['trace_good.csv']
