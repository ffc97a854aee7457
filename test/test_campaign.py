"""
Robustness campaigns (``campaign``, ``dynsim_ros.testing.run_campaign``), offline.

A small campaign of the aircraft pitch scenario (4 draws times a grid of 2
gains, 10 s judged) runs on a local cluster of 1 and of 2 workers and on a
real Dask cluster (a ``dask scheduler`` and two ``dask worker`` processes
on the loopback); the tables must be equal, run for run, and have the
columns of the issue.  ``campaign FILE --run INDEX`` of a failing run must
print the numbers of its row.  Bad campaign files get one error line, exit 2.
"""

import csv
import os
import socket
import subprocess
import sys
import time

from conftest import error_line, run_installed
from dynsim_ros.campaign import table as tables
from dynsim_ros.campaign.spec import load_campaign
from dynsim_ros.cli import campaign as cli
from dynsim_ros.testing import run_campaign
import numpy as np
import pytest

#: The small campaign: kp 3.0 overshoots more than 10 % (fails), kp 3.8 does not.
CAMPAIGN = """\
scenario: aircraft_pitch
mode: offline
runs: 4
seed: 7
duration: 10
vary:
  plant.airframe_a: {scale: {uniform: [0.8, 1.2]}}
  plant.actuator_time_constant: {uniform: [0.04, 0.06]}
  sensor.noise_stddev: {list: [0.0, 0.001]}
  controller.kp: {grid: [3.0, 3.8]}
  sensor.seed: {integers: [0, 1000000]}
faults:
  elevator_slow:
    node: plant
    input: elevator_cmd
    fault: rate_limit
    params: {fault_rate: {loguniform: [0.1, 1.0]}}
    start: {uniform: [1.0, 3.0]}
"""

VARIED = ['plant.airframe_a', 'plant.actuator_time_constant', 'sensor.noise_stddev',
          'controller.kp', 'sensor.seed', 'faults.elevator_slow.params.fault_rate',
          'faults.elevator_slow.start']

#: The requirements of the aircraft_pitch scenario, in its file's order.
REQUIREMENTS = ['overshoot_max', 'rise_time_max', 'settling_time_max',
                'steady_state_error_max']


def _write(path, text):
    """Write a campaign file; return its path as text."""
    path.write_text(text)
    return str(path)


def _free_port():
    """Return a TCP port free on the loopback now."""
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _read_csv(path):
    """Return the header and rows of a runs.csv."""
    with open(path, newline='') as handle:
        rows = list(csv.reader(handle))
    return rows[0], rows[1:]


def test_draws_depend_on_seed_run_and_key_only(tmp_path):
    path = _write(tmp_path / 'c.yaml', CAMPAIGN)
    campaign = load_campaign(path)
    assert campaign.total == 8 and campaign.grid_size == 2
    values = [campaign.values(i) for i in range(campaign.total)]
    # The grid's points share a draw; the list cycles per draw; draws differ.
    assert [v['controller.kp'] for v in values] == [3.0, 3.8] * 4
    assert [v['sensor.noise_stddev'] for v in values] == [0.0, 0.0, 0.001, 0.001] * 2
    for even, odd in zip(values[::2], values[1::2]):
        assert {k: v for k, v in even.items() if k != 'controller.kp'} == \
            {k: v for k, v in odd.items() if k != 'controller.kp'}
    assert len({v['plant.actuator_time_constant'] for v in values}) == 4
    # Run by run, in any order, and unchanged by another key before it or a new seed's
    # absence: a key's draws depend on (seed, draw, key) alone.
    again = load_campaign(path)
    assert [again.values(i) for i in reversed(range(8))] == values[::-1]
    more = CAMPAIGN.replace('vary:\n', 'vary:\n  sensor.bias: {normal: [0.0, 0.001]}\n')
    other = load_campaign(_write(tmp_path / 'more.yaml', more))
    for i in range(8):
        assert {k: other.values(i)[k] for k in values[i]} == values[i]
    reseeded = load_campaign(_write(tmp_path / 's.yaml', CAMPAIGN.replace('seed: 7', 'seed: 8')))
    assert reseeded.values(0)['plant.actuator_time_constant'] != \
        values[0]['plant.actuator_time_constant']
    # A scale multiplies the scenario's list as a whole.
    base = [-0.313, 56.7, 0.0, -0.0139, -0.426, 0.0, 0.0, 56.7, 0.0]
    factor = values[3]['plant.airframe_a']
    assert 0.8 <= factor <= 1.2
    assert campaign.node_values(3)['plant']['airframe_a'] == [b * factor for b in base]


def test_wilson_interval():
    # Wilson's interval of 0 of 10 and 10 of 10 (hand-computed with z = 1.96).
    low, high = tables.wilson(0, 10)
    assert low == 0.0 and high == pytest.approx(0.27753, abs=1e-4)
    low, high = tables.wilson(10, 10)
    assert low == pytest.approx(0.72247, abs=1e-4) and high == pytest.approx(1.0)
    low, high = tables.wilson(50, 100)
    assert (low, high) == pytest.approx((0.40383, 0.59617), abs=1e-4)


#: Bad campaign files: (what replaces what in CAMPAIGN, text the error line must have).
BAD = [
    (('mode: offline', 'mode: fast'), "'mode' = 'fast' is not allowed: one of offline, "
                                      'lockstep'),
    (('mode: offline', 'colour: red'), "'colour' = 'red' is not allowed: not a campaign key"),
    (('scenario: aircraft_pitch\n', ''), "the key 'scenario' is missing"),
    (('runs: 4\n', ''), "the key 'runs' is missing"),
    (('scenario: aircraft_pitch', 'scenario: boat'), "scenario: unknown scenario 'boat'"),
    (('scenario: aircraft_pitch', 'scenario: nowhere/boat.yaml'),
     "'scenario' = 'nowhere/boat.yaml' is not allowed: a scenario file that exists"),
    (('mode: offline', "controller_command: 'python3 c.py'"),
     "'controller_command' = 'python3 c.py' is not allowed: lockstep only"),
    (('runs: 4', 'runs: 0'), "'runs' = 0 is not allowed: the number of draws"),
    (('runs: 4', 'runs: 2.5'), "'runs' = 2.5 is not allowed"),
    (('seed: 7', 'seed: -1'), "'seed' = -1 is not allowed: a whole number >= 0"),
    (('duration: 10', 'duration: -1'), "'duration' = -1 is not allowed"),
    (('plant.airframe_a:', 'airframe_a:'), "'vary.airframe_a' = {'scale': {'uniform': "
                                           '[0.8, 1.2]}} is not allowed: a key ROLE.PARAMETER'),
    (('plant.airframe_a:', 'plant.wingspan:'), "'vary.plant.wingspan' = {'scale': "
                                               "{'uniform': [0.8, 1.2]}} is not allowed: a "
                                               'parameter of the plant node'),
    (('{grid: [3.0, 3.8]}', '{gauss: [3.0, 3.8]}'),
     "'vary.controller.kp' = {'gauss': [3.0, 3.8]} is not allowed: a draw, one of"),
    (('{uniform: [0.04, 0.06]}', '{uniform: [0.06, 0.04]}'),
     "'vary.plant.actuator_time_constant.uniform' = [0.06, 0.04] is not allowed: "
     '[LOW, HIGH] with LOW < HIGH'),
    (('{list: [0.0, 0.001]}', '{normal: [0.0, 0.0]}'),
     "'vary.sensor.noise_stddev.normal' = [0.0, 0.0] is not allowed: [MEAN, "
     'STANDARD_DEVIATION] with STANDARD_DEVIATION > 0'),
    (('{loguniform: [0.1, 1.0]}', '{loguniform: [0.0, 1.0]}'),
     "'faults.elevator_slow.params.fault_rate.loguniform' = [0.0, 1.0] is not allowed: "
     '[LOW, HIGH] with 0 < LOW < HIGH'),
    (('{integers: [0, 1000000]}', '{integers: [0, 1.5]}'),
     "'vary.sensor.seed.integers' = [0, 1.5] is not allowed: [LOW, HIGH], whole numbers"),
    (('{list: [0.0, 0.001]}', '{list: []}'), "'vary.sensor.noise_stddev.list' = [] is not "
                                             'allowed'),
    (('{list: [0.0, 0.001]}', '{scale: {scale: {uniform: [1, 2]}}}'),
     "'vary.sensor.noise_stddev.scale' = {'scale': {'uniform': [1, 2]}} is not allowed: a "
     'draw, one of'),
    # A draw a node refuses in some run: named with the run and the node's rule.
    (('{uniform: [0.04, 0.06]}', '{normal: [0.0, 0.05]}'),
     "'vary.plant.actuator_time_constant' = "),
    (('{list: [0.0, 0.001]}', '{list: [0.0, -0.001]}'),
     "'vary.sensor.noise_stddev' = -0.001 is not allowed: run 2 gives noise_stddev = -0.001"),
    (('input: elevator_cmd', 'input: rudder'), "'faults.elevator_slow.input' = 'rudder' is "
                                               'not allowed: an input of the plant'),
    (('fault: rate_limit', 'fault: melted'), "'faults.elevator_slow.fault' = 'melted' is not "
                                             'allowed'),
    (('node: plant', 'node: wing'), "'faults.elevator_slow.node' = 'wing' is not allowed"),
    (('start: {uniform: [1.0, 3.0]}', 'begin: 1.0'), "'faults.elevator_slow.begin' = 1.0 is "
                                                     'not allowed: one of node, input'),
    (('{fault_rate:', '{fault_speed:'), "'faults.elevator_slow.params.fault_speed' = "),
    (('start: {uniform: [1.0, 3.0]}', 'start: {uniform: [-3.0, 1.0]}'),
     "'faults.elevator_slow.start' = -"),
    (('seed: 7', 'seed: [7'), 'not a YAML file (line'),
]


@pytest.mark.parametrize('change, expected', BAD, ids=[b[1][:40] for b in BAD])
def test_bad_campaign_file_is_one_error_line(tmp_path, capsys, change, expected):
    assert change[0] in CAMPAIGN
    path = _write(tmp_path / 'bad.yaml', CAMPAIGN.replace(*change))
    assert cli.main([path]) == 2
    out, err = capsys.readouterr()
    assert out == ''
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f'campaign: error: {path}: '), err
    assert expected in lines[0], err


def test_bad_campaign_file_and_options_from_the_console_script(tmp_path):
    path = _write(tmp_path / 'bad.yaml', CAMPAIGN.replace('runs: 4', 'runs: many'))
    line = error_line(run_installed('campaign', path, check=False), 'campaign')
    assert "'runs' = 'many' is not allowed: the number of draws" in line
    good = _write(tmp_path / 'good.yaml', CAMPAIGN)
    line = error_line(run_installed('campaign', good, '--run', '8', check=False), 'campaign')
    assert '--run 8: a run of the campaign, 0 .. 7' in line
    line = error_line(run_installed('campaign', good, '--workers', '0', check=False),
                      'campaign')
    assert '--workers 0' in line


def test_without_dask_one_line_names_it(tmp_path):
    path = _write(tmp_path / 'c.yaml', CAMPAIGN)
    code = ('import sys; sys.modules["distributed"] = None; '
            'from dynsim_ros.cli.campaign import main; sys.exit(main(sys.argv[1:]))')
    proc = subprocess.run([sys.executable, '-c', code, path], capture_output=True, text=True,
                          timeout=120)
    line = error_line(proc, 'campaign')
    assert 'needs the Python packages distributed (not installed)' in line
    assert "pip install 'dask[distributed]'" in line


@pytest.fixture(scope='module')
def dask_cluster():
    """Start a real dask scheduler and two dask workers on the loopback; yield its address."""
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    dask = os.path.join(os.path.dirname(sys.executable), 'dask')
    logs = open(os.devnull, 'w')
    procs = [subprocess.Popen([dask, 'scheduler', '--host', '127.0.0.1', '--port', str(port),
                               '--no-dashboard'], stdout=logs, stderr=logs)]
    procs += [subprocess.Popen([dask, 'worker', address, '--nthreads', '1', '--nworkers', '1',
                                '--no-dashboard', '--name', f'w{i}'], stdout=logs, stderr=logs)
              for i in range(2)]
    try:
        yield address, procs
    finally:
        for proc in procs[::-1]:
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        logs.close()


def _wait_for_workers(address, count):
    """Wait until ``count`` workers joined the scheduler at ``address``."""
    from distributed import Client
    deadline = time.monotonic() + 120
    while True:
        try:
            with Client(address, timeout='10s') as client:
                client.wait_for_workers(count, timeout=max(1.0, deadline - time.monotonic()))
                return
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.5)


@pytest.fixture(scope='module')
def tables_three_ways(tmp_path_factory, dask_cluster):
    """Run the campaign with 1 and 2 local workers and on the Dask cluster."""
    tmp = tmp_path_factory.mktemp('campaign')
    path = _write(tmp / 'pitch.yaml', CAMPAIGN)
    one = run_campaign(path, workers=1, out=tmp / 'one')
    two = run_campaign(path, workers=2, out=tmp / 'two')
    address, procs = dask_cluster
    _wait_for_workers(address, 2)
    proc = run_installed('campaign', path, '--scheduler', address, '--out',
                         str(tmp / 'dask'), '--plot', str(tmp / 'envelope.png'), timeout=240)
    return path, tmp, one, two, proc


@pytest.mark.slow
def test_same_table_with_1_and_2_workers_and_on_a_dask_cluster(tables_three_ways):
    path, tmp, one, two, proc = tables_three_ways
    assert list(one) == list(two)
    for name in one:
        np.testing.assert_array_equal(one[name], two[name], err_msg=name)
    texts = {where: (tmp / where / 'runs.csv').read_text() for where in ('one', 'two', 'dask')}
    assert texts['one'] == texts['two'] == texts['dask']
    assert 'on tcp://127.0.0.1:' in proc.stdout
    # The figure, from the responses the cluster's workers sent back.
    assert f'plot written to {tmp / "envelope.png"}' in proc.stdout
    assert (tmp / 'envelope.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    # Both kp of the grid ran; the lower gain's overshoot fails, so not all pass.
    assert 0 < int(np.sum(one['passed'])) < 8
    assert one['healthy'].all()


@pytest.mark.slow
def test_table_columns_as_the_issue_names_them(tables_three_ways):
    import pyarrow.parquet as pq
    path, tmp, one, two, proc = tables_three_ways
    header, rows = _read_csv(tmp / 'one' / 'runs.csv')
    metrics = [h for h in header if h.startswith('metric.')]
    assert header == (['run'] + VARIED + metrics + [f'requirement.{r}' for r in REQUIREMENTS]
                      + ['passed', 'healthy'])
    assert header.index(metrics[0]) == 1 + len(VARIED) and len(rows) == 8
    for name in ('metric.overshoot', 'metric.rise_time', 'metric.settling_time',
                 'metric.steady_state_error', 'metric.peak_command'):
        assert name in metrics
    assert [r[0] for r in rows] == [str(i) for i in range(8)]
    assert {r[header.index('passed')] for r in rows} == {'true', 'false'}
    parquet = pq.read_table(tmp / 'one' / 'runs.parquet').to_pydict()
    assert list(parquet) == header
    for i, name in enumerate(header):
        column = one[name]
        assert list(parquet[name]) == column.tolist() or np.allclose(
            parquet[name], column, rtol=0, atol=0, equal_nan=True), name
    # The drawn values in the table are the campaign's values of each run.
    campaign = load_campaign(path)
    for i in range(8):
        for key, value in campaign.values(i).items():
            assert one[key][i] == value
    # A passed run met each requirement; a failed one missed at least one.
    met = np.all([one[f'requirement.{r}'] for r in REQUIREMENTS], axis=0)
    np.testing.assert_array_equal(met, one['passed'])
    assert np.all((one['metric.overshoot'] < 10.0) == one['requirement.overshoot_max'])


@pytest.mark.slow
def test_summary_names_worst_runs_and_run_reproduces_a_failing_run(tables_three_ways):
    path, tmp, one, two, proc = tables_three_ways
    n = 8
    k = int(np.sum(one['passed']))
    low, high = tables.wilson(k, n)
    assert (f'pass rate: {100 * k / n:.1f} % ({k} of {n} runs healthy and met every '
            f'requirement); 95 % interval {100 * low:.1f} % .. {100 * high:.1f} % (Wilson)'
            in proc.stdout)
    worst = int(np.argmax(one['metric.overshoot']))
    assert not one['passed'][worst]
    assert f'worst run {worst}: overshoot {one["metric.overshoot"][worst]:.4g} % (FAIL)' \
        in proc.stdout
    assert f'rerun: campaign {path} --run {worst}' in proc.stdout
    rerun = run_installed('campaign', path, '--run', str(worst), timeout=120)
    report = rerun.stdout
    assert f'run {worst} of 8' in report
    for label, metric, unit in (('rise time (10-90 %)', 'rise_time', 's'),
                                ('overshoot', 'overshoot', '%'),
                                ('steady-state error', 'steady_state_error', '%')):
        value = one[f'metric.{metric}'][worst]
        line = next(x for x in report.splitlines() if x.strip().startswith(label))
        assert f'{value:.4g} {unit}' in line, (line, value)
    assert 'FAIL  overshoot < 10 %' in report
    assert f'measured {one["metric.overshoot"][worst]:.4g} %' in report
