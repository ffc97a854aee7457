"""
The ``simulate`` command, run as installed, against the book's tables.

Expected values: Klee & Allen table 1.3 (example 1.2, the tank; converted
from SI back to ft), eq. 1.23 and tables 1.1 and 1.2 (example 1.1,
``y' = -2 y + u``), and the closed form of the tank's step response.
"""

from concurrent.futures import ThreadPoolExecutor
import csv
import glob
import io
import math
import os
import subprocess
import sys

from conftest import error_line, installed, run_installed, share
from dynsim_ros.models import MODELS
import pytest
import yaml

PLANTS = tuple(MODELS)
FT = 0.3048
# Example 1.2 in SI (spec section 10).
TANK_SI = ['--set', 'area=0.9290304', '--set', 'resistance=1291.669',
           '--set', 'initial_level=1.2192', '--input', 'inflow=const:2.359737e-3']
# Table 1.3: n -> (Euler H(n), exact H(t)) in ft, T = 0.25 min = 15 s.
TABLE_1_3 = {0: (4.0, 4.0), 1: (4.0750, 4.0745), 2: (4.1491, 4.1481), 3: (4.2222, 4.2208),
             4: (4.2944, 4.2926), 8: (4.5744, 4.5710)}
# Example 1.1: y' = -2 y + u, y(0) = 1, as an LTI plant.
EXAMPLE_1_1 = ['--set', 'a=[-2.0]', '--set', 'b=[1.0]', '--set', 'c=[1.0]',
               '--set', 'initial_state=[1.0]', '--integrator', 'euler', '--duration', '2']
TIMES_1_1 = (0.2, 0.5, 1.0, 1.5, 2.0)


def simulate(*args, check=True):
    """Run the installed ``simulate`` and return the completed process."""
    return run_installed('simulate', *args, check=check)


def table(text):
    """Return ``(header, rows of floats)`` of CSV text."""
    reader = csv.reader(io.StringIO(text))
    header = next(reader)
    return header, [[float(v) for v in row] for row in reader]


def column(text, name):
    """Return one column of CSV text as a list of floats."""
    header, rows = table(text)
    return [row[header.index(name)] for row in rows]


def test_table_1_3_euler_in_si():
    """Euler, T = 15 s, reproduces table 1.3's Euler column to 4 decimals (in ft)."""
    out = simulate('tank', *TANK_SI, '--integrator', 'euler', '--step-size', '15',
                   '--duration', '120').stdout
    level = column(out, 'level')
    assert len(level) == 9
    for n, (euler, _) in TABLE_1_3.items():
        assert level[n] / FT == pytest.approx(euler, abs=5.1e-5), n


def test_table_1_3_exact_column():
    """rk4 with a 1 s step gives table 1.3's exact column (eq. 1.60) to 4 decimals."""
    out = simulate('tank', *TANK_SI, '--step-size', '1', '--duration', '120').stdout
    header, rows = table(out)
    level = {round(row[0]): row[header.index('level')] for row in rows}
    for n, (_, exact) in TABLE_1_3.items():
        assert level[15 * n] / FT == pytest.approx(exact, abs=5.1e-5), n
    # And the closed form itself, at full precision (tau = A R, gain R).
    area, res, f1, h0 = 0.9290304, 1291.669, 2.359737e-3, 1.2192
    for t in (0, 60, 120):
        closed = res * f1 + (h0 - res * f1) * math.exp(-t / (area * res))
        assert level[t] == pytest.approx(closed, rel=1e-12)


def test_example_1_1_eq_1_23():
    """Euler as eq. 1.23 (u(n) at the frame start) gives 0.7183, 0.6373, ..."""
    out = simulate('lti', *EXAMPLE_1_1, '--step-size', '0.01', '--input', 'u=ramp:0,3').stdout
    y = column(out, 'x')
    got = [y[round(t / 0.01)] for t in TIMES_1_1]
    assert got == pytest.approx([0.7183, 0.6373, 0.9821, 1.5845, 2.2808], abs=5.1e-5)
    assert column(out, 'y') == y


@pytest.mark.parametrize('step, ramp, expected', [
    (0.01, 'ramp:0.03,3', (0.7233, 0.6468, 0.9951, 1.5988, 2.2955)),
    (0.1, 'ramp:0.3,3', (0.7240, 0.6743, 1.0718, 1.7063, 2.4184)),
])
def test_tables_1_1_and_1_2(step, ramp, expected):
    """The book's tables, whose input is one step ahead, with the input shifted by T."""
    out = simulate('lti', *EXAMPLE_1_1, '--step-size', str(step), '--input', f'u={ramp}').stdout
    y = column(out, 'x')
    assert [y[round(t / step)] for t in TIMES_1_1] == pytest.approx(expected, abs=5.1e-5)


@pytest.mark.parametrize('plant, header', [
    ('tank', ['t', 'level', 'outflow', 'spill']),
    ('lti', ['t', 'x', 'y']),
])
def test_header_and_rows(plant, header):
    """Header: t, states, other outputs; one row per frame from 0 to the duration."""
    got_header, rows = table(simulate(plant, '--duration', '1').stdout)
    assert got_header == header
    assert len(rows) == 101
    assert [row[0] for row in rows] == [n * 0.01 for n in range(101)]


@pytest.mark.parametrize('plant', PLANTS)
def test_every_plant_runs_with_defaults(plant, fmus):
    """Each plant runs with its defaults (``fmu``: with a file); states first, no repeats."""
    file = ('--set', f"fmu_path={fmus['tank_me']}") if plant == 'fmu' else ()
    text = simulate(plant, '--duration', '0.1', *file).stdout
    header, rows = table(text)
    assert header[0] == 't' and len(set(header)) == len(header)
    assert len(rows) == 11 and all(len(row) == len(header) for row in rows)


def test_default_duration_is_10_s():
    """Without --duration the run is doc/simulate.md's 10 s: rows at t = 0, 0.5, ..., 10."""
    _, rows = table(simulate('tank', '--step-size', '0.5').stdout)
    assert [row[0] for row in rows] == [0.5 * n for n in range(21)]


def test_row_count_guards_float_error():
    """0.3 / 0.1 is 2.999...96 in floating point; the run still has 3 frames."""
    _, rows = table(simulate('tank', '--step-size', '0.1', '--duration', '0.3').stdout)
    assert len(rows) == 4


def test_full_precision():
    """Every value is printed as repr(float): it reads back to the same float."""
    text = simulate('tank', '--duration', '0.05').stdout
    for line in text.splitlines()[1:]:
        for field in line.split(','):
            assert repr(float(field)) == field


def test_csv_file(tmp_path):
    """--csv writes the same CSV to a file and nothing to stdout."""
    path = tmp_path / 'out.csv'
    proc = simulate('tank', '--duration', '0.5', '--csv', str(path))
    assert proc.stdout == ''
    assert path.read_text() == simulate('tank', '--duration', '0.5').stdout


def test_module_entry_point():
    """``python -m dynsim_ros.cli.simulate`` is the same command."""
    proc = subprocess.run([sys.executable, '-m', 'dynsim_ros.cli.simulate', 'tank',
                           '--duration', '0.05'], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == simulate('tank', '--duration', '0.05').stdout


def test_input_policies_through_the_command():
    """With rk3_rt, subframe equals exact and hold differs from it."""
    args = ('tank', '--duration', '2', '--step-size', '0.5', '--input', 'inflow=sine:1,1,0.2')
    exact = simulate(*args, '--integrator', 'rk3_rt').stdout
    assert simulate(*args, '--integrator', 'rk3_rt', '--input-policy', 'subframe').stdout \
        == exact
    assert simulate(*args, '--integrator', 'rk3_rt', '--input-policy', 'hold').stdout \
        != exact


def test_allow_unstable_runs_with_a_warning():
    """An unstable step runs with --allow-unstable, with one warning on stderr."""
    proc = simulate('tank', '--integrator', 'euler', '--step-size', '3000', '--duration',
                    '12000', '--allow-unstable')
    assert 'warning' in proc.stderr and '2400' in proc.stderr
    assert len(table(proc.stdout)[1]) == 5


def test_broken_pipe_is_quiet():
    """Reading only the first line (like ``| head -1``) gives no traceback."""
    proc = subprocess.Popen([installed('simulate'), 'tank', '--duration', '100'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout.readline().startswith(b't,')
    proc.stdout.close()
    stderr = proc.stderr.read().decode()
    proc.wait(timeout=120)
    assert 'Traceback' not in stderr and 'Exception' not in stderr


PARAMS = """\
/**:
  ros__parameters:
    use_sim_time: false
    integrator: euler
    step_size: 15.0
    input_policy: hold
    publish_every: 3
    input_timeout: 1.0
    max_catch_up_frames: 5
    diagnostics_period: 1.0
    failsafe_inputs: [0.0]
    qos_overrides:
      /state:
        publisher:
          depth: 5
    allow_unstable: false
tank_plant:
  ros__parameters:
    area: 0.9290304
    resistance: 1291.669
    initial_level: 1.2192
two_tank_plant:
  ros__parameters:
    area: 99.0
"""


@pytest.fixture
def params_file(tmp_path):
    """Write a parameters file with a /** block and two plant blocks."""
    path = tmp_path / 'params.yaml'
    path.write_text(PARAMS)
    return str(path)


def test_params_file_selects_the_plant_block(params_file):
    """The tank_plant block and /** (integrator, step) give table 1.3; node-only keys pass."""
    out = simulate('tank', '--params-file', params_file, '--input',
                   'inflow=const:2.359737e-3', '--duration', '120').stdout
    level = column(out, 'level')
    assert len(level) == 9
    for n, (euler, _) in TABLE_1_3.items():
        assert level[n] / FT == pytest.approx(euler, abs=5.1e-5)


def test_flags_and_set_override_the_file(params_file):
    """--set overrides the file; the dedicated flags override both."""
    base = ('tank', '--params-file', params_file, '--duration', '120')
    assert len(table(simulate(*base, '--set', 'step_size=30').stdout)[1]) == 5
    assert len(table(simulate(*base, '--set', 'step_size=30', '--step-size', '60')
                     .stdout)[1]) == 3
    proc = simulate(*base, '--set', 'area=-1', check=False)
    assert proc.returncode == 2 and "'area'" in proc.stderr


def test_params_file_block_of_another_node_is_not_used(params_file):
    """The two_tank plant takes the two_tank_plant block, not the tank_plant one."""
    proc = simulate('two_tank', '--params-file', params_file, check=False)
    assert proc.returncode == 2
    assert "'area'" in proc.stderr and 'unknown parameter' in proc.stderr


def _installed_configs():
    """Return ``(path, plant)`` of every installed config whose blocks name a plant."""
    found = []
    for path in sorted(glob.glob(os.path.join(share('config'), '*.yaml'))):
        with open(path) as stream:
            keys = [str(k).strip('/').split('/')[-1] for k in (yaml.safe_load(stream) or {})]
        for plant in PLANTS:
            if plant in keys or f'{plant}_plant' in keys:
                found.append((path, plant))
    return found


@pytest.mark.parametrize('path, plant', _installed_configs() or [(None, None)])
def test_installed_config(path, plant):
    """Every installed plant config runs through simulate with its plant."""
    if path is None:
        pytest.fail(f"no plant config installed in {share('config')}")
    simulate(plant, '--params-file', path, '--duration', '0.5')


def test_installed_example_1_2_config():
    """config/tank_example_1_2.yaml with the book's step and inflow gives table 1.3."""
    out = simulate('tank', '--params-file', share('config', 'tank_example_1_2.yaml'),
                   '--integrator', 'euler', '--step-size', '15', '--duration', '120',
                   '--input', 'inflow=const:2.359737e-3').stdout
    level = column(out, 'level')
    for n, (euler, _) in TABLE_1_3.items():
        assert level[n] / FT == pytest.approx(euler, abs=5.1e-5)


def test_installed_example_1_1_config():
    """config/lti_first_order.yaml with Euler, T = 0.01 and u = 3t gives eq. 1.23's values."""
    out = simulate('lti', '--params-file', share('config', 'lti_first_order.yaml'),
                   '--integrator', 'euler', '--step-size', '0.01', '--duration', '2',
                   '--input', 'u=ramp:0,3').stdout
    y = column(out, 'y')
    got = [y[round(t / 0.01)] for t in TIMES_1_1]
    assert got == pytest.approx([0.7183, 0.6373, 0.9821, 1.5845, 2.2808], abs=5.1e-5)


def _bad_yaml(tmp_path):
    """Return a malformed YAML file."""
    path = tmp_path / 'bad.yaml'
    path.write_text('tank_plant:\n  ros__parameters:\n    area: [1.0\n    resistance: 2\n')
    return str(path)


def _flat_yaml(tmp_path):
    """Return a YAML file without a ros__parameters block."""
    path = tmp_path / 'flat.yaml'
    path.write_text('area: 2.0\n')
    return str(path)


def _bad_value_yaml(tmp_path):
    """Return a parameters file with a value out of range."""
    path = tmp_path / 'value.yaml'
    path.write_text('tank_plant:\n  ros__parameters:\n    resistance: 0.0\n')
    return str(path)


BAD = [
    # (arguments, text expected in the error line); callables make files.
    (['nosuch'], 'invalid choice'),
    (['tank', '--integrator', 'foo'], 'rk3_rt'),
    (['tank', '--set', 'integrator=foo'], 'integrator'),
    (['tank', '--set', 'foo=1'], "'foo'"),
    (['tank', '--input-policy', 'bar'], 'extrapolate_linear'),
    (['tank', '--set', 'area=-1.0'],
     "parameter 'area' = -1.0 is not allowed: a finite number > 0 [m^2]"),
    (['tank', '--input-policy', 'subframe'], 'real-time-compatible'),
    (['tank', '--integrator', 'zoh', '--set', 'outflow_model=sqrt'], 'linear'),
    (['tank', '--integrator', 'euler', '--step-size', '3000'], 'largest stable step'),
    (['tank', '--step-size', '5000'], "'step_size' = 5000.0 is not allowed: a finite number "
     '>= 0.0001 and <= 3600 [s]'),
    (['tank', '--set', 'area'], 'NAME=VALUE'),
    (['tank', '--set', 'area=[1,'], 'YAML'),
    (['tank', '--input', 'inflow'], 'NAME=SPEC'),
    (['tank', '--input', 'x=const:1'], 'inflow'),
    (['tank', '--input', 'inflow=foo:1'], 'ramp:V0,SLOPE'),
    (['tank', '--input', 'inflow=ramp:1,-1', '--duration', '5'], "'inflow'"),
    (['tank', '--params-file', '/nonexistent/params.yaml'], 'cannot be read'),
    (['tank', '--params-file', _bad_yaml], 'line 4'),
    (['tank', '--params-file', _flat_yaml], 'ros__parameters'),
    (['tank', '--params-file', _bad_value_yaml], "'resistance'"),
    (['tank', '--step-size', '0'], 'step_size'),
    (['tank', '--step-size', 'nan'], 'step_size'),
    (['tank', '--step-size', 'abc'], 'invalid float'),
    (['tank', '--duration', '0'], 'duration'),
    (['tank', '--duration', '1e9', '--step-size', '1e-3'], 'limit'),
    (['tank', '--duration', '0.1', '--csv', '/nonexistent/dir/out.csv'], 'cannot write'),
]


@pytest.fixture(scope='module')
def bad_runs(tmp_path_factory):
    """Run every BAD case, a few at a time, and return the processes in order."""
    tmp_path = tmp_path_factory.mktemp('bad')
    argvs = [[a(tmp_path) if callable(a) else a for a in args] for args, _ in BAD]
    with ThreadPoolExecutor(max_workers=3) as pool:
        return list(pool.map(lambda argv: simulate(*argv, check=False), argvs))


@pytest.mark.parametrize('case', range(len(BAD)), ids=[' '.join(
    a if isinstance(a, str) else a.__name__ for a in args) for args, _ in BAD])
def test_bad_argument(bad_runs, case):
    """Exit status 2, no traceback, no CSV, and one clear error line naming the problem."""
    assert BAD[case][1] in error_line(bad_runs[case], 'simulate')
