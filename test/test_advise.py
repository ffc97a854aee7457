"""The ``advise`` command, run as installed: its CSV, its recommendation and its errors."""

from concurrent.futures import ThreadPoolExecutor
import csv
import io
import math

from conftest import error_line, run_installed
from dynsim_ros.numerics.integrators import HOST_INTEGRATORS
import pytest
from scipy.optimize import brentq

COLUMNS = ['integrator', 'realtime_compatible', 'max_stable_step', 'error_at_step',
           'target_step', 'evaluations_per_second']
#: One row per method that integrates on the host, in the registry's order.
INTEGRATORS = list(HOST_INTEGRATORS)
#: The tank's default time constant A R [s] (models/tank.py defaults).
TAU = 0.9290304 * 1291.669


def advise(*args, check=True):
    """Run the installed ``advise`` and return the completed process."""
    return run_installed('advise', *args, check=check)


def rows(path):
    """Return ``(header, {integrator: row dict})`` of a CSV file."""
    with open(path, encoding='utf-8') as stream:
        text = stream.read()
    reader = csv.DictReader(io.StringIO(text))
    return reader.fieldnames, {row['integrator']: row for row in reader}


def test_csv_of_the_tank(tmp_path):
    path = tmp_path / 'tank.csv'
    proc = advise('tank', '--step-size', '10', '--target-error', '1e-4', '--csv', str(path))
    header, table = rows(path)
    assert header == COLUMNS
    assert list(table) == INTEGRATORS
    assert 'rk4' in table and 'fmu_cosimulation' not in table  # it steps the model itself
    # Euler on x' = -x/tau: zeta = 1 - h/tau, e = ln(1 - h/tau) / (-h/tau) - 1 (exact).
    z = -10.0 / TAU
    assert float(table['euler']['error_at_step']) == pytest.approx(
        math.log1p(z) / z - 1.0, rel=1e-9)
    h = brentq(lambda h: math.log1p(-h / TAU) / (-h / TAU) - 1.0 - 1e-4, 1e-6, TAU / 2)
    assert float(table['euler']['target_step']) == pytest.approx(h, rel=1e-6)
    assert float(table['euler']['evaluations_per_second']) == pytest.approx(1.0 / h, rel=1e-6)
    assert float(table['euler']['max_stable_step']) == pytest.approx(2 * TAU, rel=1e-6)
    assert float(table['rk4']['evaluations_per_second']) == pytest.approx(
        4.0 / float(table['rk4']['target_step']), rel=1e-12)
    # zoh: exact for held inputs, stable at any step; no step is implied.
    assert table['zoh']['error_at_step'] == '0.0'
    assert table['zoh']['max_stable_step'] == 'inf'
    assert table['zoh']['target_step'] == 'inf'
    assert table['zoh']['evaluations_per_second'] == ''
    assert all(row['realtime_compatible'] == 'true' for row in table.values())
    assert 'recommendation: ' in proc.stdout


def test_nonlinear_plant_zero_eigenvalue_and_zoh(tmp_path):
    path = tmp_path / 'pitch.csv'
    proc = advise('aircraft_pitch', '--csv', str(path))
    _, table = rows(path)
    assert [table['zoh'][c] for c in COLUMNS[2:]] == ['', '', '', '']
    assert 'linearisation about the initial state' in proc.stdout
    assert 'at zero (pure integrators' in proc.stdout
    assert 'oscillatory mode' in proc.stdout and 'damping ratio error' in proc.stdout
    # The operating point is the stability check's: initial state, failsafe inputs.
    proc = advise('aircraft_pitch', '--set', 'failsafe_inputs=[0.1]')
    assert 'the inputs at start (elevator_cmd=0.1)' in proc.stdout


def test_subframe_policy_and_the_recommendation(tmp_path):
    path = tmp_path / 'table.csv'
    proc = advise('table', '--input-policy', 'subframe', '--target-error', '1e-3',
                  '--input-bandwidth', '0.5', '--csv', str(path))
    _, table = rows(path)
    for name in INTEGRATORS:
        expected = 'false' if name in ('rk2_heun', 'rk3', 'rk4') else 'true'
        assert table[name]['realtime_compatible'] == expected
    line = proc.stdout.strip().splitlines()[-1]
    assert line.startswith('recommendation: ')
    name = line.split()[1]
    step = float(line.split('step_size ')[1].split()[0])
    assert table[name]['realtime_compatible'] == 'true'
    assert step <= float(table[name]['target_step'])
    assert 'input gain' in proc.stdout and '% of each' in proc.stdout


def test_params_file_and_set_are_read_as_by_simulate(tmp_path):
    params = tmp_path / 'tank.yaml'
    params.write_text('tank_plant:\n  ros__parameters:\n    step_size: 20.0\n'
                      '    input_policy: delay\n    area: 2.0\n    publish_every: 3\n')
    path = tmp_path / 'tank.csv'
    proc = advise('tank', '--params-file', str(params), '--set', 'resistance=1000.0',
                  '--csv', str(path))
    assert "step 20 s, target |e_lambda| <= 0.001, input policy 'delay'" in proc.stdout
    _, table = rows(path)
    # tau = A R = 2000 s now: Euler's limit is 2 tau.
    assert float(table['euler']['max_stable_step']) == pytest.approx(4000.0, rel=1e-6)
    z = -20.0 / 2000.0
    assert float(table['euler']['error_at_step']) == pytest.approx(
        math.log1p(z) / z - 1.0, rel=1e-9)
    # The flags win over the file.
    proc = advise('tank', '--params-file', str(params), '--step-size', '1',
                  '--input-policy', 'hold')
    assert "step 1 s, target |e_lambda| <= 0.001, input policy 'hold'" in proc.stdout


BAD = [
    (['nosuch'], 'invalid choice'),
    (['tank', '--step-size', '0'], 'step_size'),
    (['tank', '--step-size', '1e-5'], '>= 0.0001'),
    (['tank', '--set', 'integrator=foo'], 'integrator'),
    (['tank', '--set', 'failsafe_inputs=[1.0, 2.0]'], 'failsafe_inputs'),
    (['tank', '--step-size', 'nan'], 'step_size'),
    (['tank', '--step-size', 'abc'], 'invalid float'),
    (['tank', '--target-error', '0'], 'target_error'),
    (['tank', '--target-error', '2'], 'target_error'),
    (['tank', '--input-policy', 'exact'], 'extrapolate_linear'),
    (['tank', '--input-bandwidth', '-1'], 'input_bandwidth'),
    (['tank', '--input-bandwidth', 'inf'], 'input_bandwidth'),
    (['tank', '--set', 'area'], 'NAME=VALUE'),
    (['tank', '--set', 'area=-1.0'], "'area'"),
    (['tank', '--set', 'foo=1'], "'foo'"),
    (['tank', '--params-file', '/nonexistent/params.yaml'], 'cannot be read'),
    (['tank', '--csv', '/nonexistent/dir/out.csv'], 'cannot write'),
]


@pytest.fixture(scope='module')
def bad_runs():
    """Run every BAD case, a few at a time."""
    with ThreadPoolExecutor(max_workers=3) as pool:
        return list(pool.map(lambda case: advise(*case[0], check=False), BAD))


@pytest.mark.parametrize('case', range(len(BAD)), ids=[' '.join(a) for a, _ in BAD])
def test_bad_argument(bad_runs, case):
    """Exit status 2, no traceback, nothing on stdout, one error line naming the problem."""
    assert BAD[case][1] in error_line(bad_runs[case], 'advise')
