"""
Acceptance tests of the installed ``simulate`` command against analytic cases.

What a reviewer tries after the book's tables: every plant, integrator,
input policy, the stability check, the CSV contract and the error paths,
through the console script only.  Every expected value is computed here,
independently of the code under test: closed forms (eq. 1.48, eq. 1.60,
the square-root tank, the damped oscillator of example 2.2), the matrix
exponential of spec sections 7 and 8 (``scipy.linalg.expm``),
``scipy.signal`` responses of the spec's transfer function, ``solve_ivp`` at
tight tolerances, and the textbook stability limits of the methods.

All runs are started together by one module fixture, a few at a time.
"""

from concurrent.futures import ThreadPoolExecutor
import csv
import io
import math
import re
import subprocess

from conftest import installed, share
import numpy as np
import pytest
from scipy import signal
from scipy.integrate import solve_ivp
from scipy.linalg import expm
import yaml

FT = 0.3048
# Example 1.2 in SI (spec section 10) and the installed preset.
TANK_1_2 = share('config', 'tank_example_1_2.yaml')
AREA, RES, F1, H0 = 0.9290304, 1291.669, 2.359737e-3, 1.2192
TAU = AREA * RES
# Lab presets (their numbers are read from the installed files below).
TANK_LAB = share('config', 'tank_lab.yaml')
SQRT_LAB = share('config', 'tank_sqrt_lab.yaml')
TWO_LAB = share('config', 'two_tank_lab.yaml')
TWO_2_9 = share('config', 'two_tank_example_2_9.yaml')
TABLE_2_2 = share('config', 'table_example_2_2.yaml')
PITCH = share('config', 'aircraft_pitch.yaml')
# Example 2.2 (spec section 10, book rounding) and its step force.
MASS, STIFF, DAMP, FORCE = 18.12907, 656.7256, 58.37561, 53.37866
# Aircraft pitch airframe (spec section 7) and the preset's actuator lag.
AIRFRAME_A = np.array([[-0.313, 56.7, 0.0], [-0.0139, -0.426, 0.0], [0.0, 56.7, 0.0]])
AIRFRAME_B = np.array([0.232, 0.0203, 0.0])
ACTUATOR_TAU = 0.05
# A damped oscillator as a two-state lti plant: p' = v, v' = -w^2 p - 2 z w v + w^2 f.
OMEGA, ZETA = 3.0, 0.1
OSC_A = np.array([[0.0, 1.0], [-OMEGA ** 2, -2 * ZETA * OMEGA]])
OSC_B = np.array([0.0, OMEGA ** 2])
OSC = ['lti', '--set', 'a=[0.0, 1.0, -9.0, -0.6]', '--set', 'b=[0.0, 9.0]',
       '--set', 'c=[1, 0, 0, 1, 1, 1]', '--set', 'd=[0, 0, 0.5]',
       '--set', 'state_names=[p, v]', '--set', 'input_names=[f]',
       '--set', 'output_names=[pos, vel, mix]', '--set', 'initial_state=[1.0, -0.5]']
# First-order lag y' = -2 y + u, y(0) = 1 (example 1.1's plant) with u = 1 + sin(w t).
LAG = ['lti', '--set', 'a=[-2.0]', '--set', 'initial_state=[1.0]',
       '--input', 'u=sine:1,1,0.2', '--duration', '2']
LAG_W = 2 * math.pi * 0.2
ORDER_STEPS = (0.05, 0.025, 0.0125)
ORDERS = {'euler': 1, 'rk2_midpoint': 2, 'rk2_heun': 2, 'rk3_rt': 3, 'rk3': 3, 'rk4': 4,
          'ab2': 2, 'ab3': 3, 'ab4': 4, 'rtam2': 2}
# Square-root tank draining, no inflow: sqrt(H) = sqrt(H0) - c t / (2 A).
SQRT_AREA, SQRT_C, SQRT_H0 = 0.01, 1.5e-3, 0.3
# Real-axis stability limits |lambda| h of the methods (textbook values).
RAY_LIMITS = {'euler': 2.0, 'rk3_rt': 2.5127453266, 'rk4': 2.7852935634, 'ab2': 1.0,
              'ab3': 6.0 / 11.0, 'ab4': 0.3}

CASES = {
    # Tanks.
    'tank_rk4': ['tank', '--set', f'area={AREA}', '--set', f'resistance={RES}',
                 '--set', f'initial_level={H0}', '--input', f'inflow=const:{F1}',
                 '--step-size', '20', '--duration', '3600'],
    'tank_zoh': ['tank', '--params-file', TANK_1_2, '--input', f'inflow=const:{F1}',
                 '--integrator', 'zoh', '--step-size', '600', '--duration', '6000'],
    'table_1_3': ['tank', '--params-file', TANK_1_2, '--integrator', 'euler',
                  '--step-size', '15', '--duration', '120', '--input', f'inflow=const:{F1}'],
    'sqrt_steady': ['tank', '--params-file', SQRT_LAB, '--set', 'initial_level=0.0',
                    '--input', 'inflow=const:5e-4', '--step-size', '0.05',
                    '--duration', '100'],
    'sqrt_drain': ['tank', '--params-file', SQRT_LAB, '--step-size', '0.01',
                   '--duration', '10'],
    'sqrt_drain_euler': ['tank', '--params-file', SQRT_LAB, '--integrator', 'euler',
                         '--step-size', '2', '--duration', '30'],
    'rim': ['tank', '--params-file', TANK_LAB, '--input', 'inflow=step:2e-3,5e-4,5',
            '--step-size', '0.01', '--duration', '20'],
    'two_interacting': ['two_tank', '--params-file', TWO_LAB, '--input', 'inflow1=const:5e-4',
                        '--input', 'inflow2=const:2e-4', '--step-size', '0.02',
                        '--duration', '30'],
    'two_non_interacting': ['two_tank', '--params-file', TWO_LAB,
                            '--set', 'coupling=non_interacting',
                            '--input', 'inflow1=const:5e-4', '--input', 'inflow2=const:2e-4',
                            '--step-size', '0.02', '--duration', '30'],
    'two_interacting_steady': ['two_tank', '--params-file', TWO_LAB,
                               '--input', 'inflow1=const:5e-4', '--input', 'inflow2=const:2e-4',
                               '--integrator', 'zoh', '--step-size', '10',
                               '--duration', '500'],
    'two_non_interacting_steady': ['two_tank', '--params-file', TWO_LAB,
                                   '--set', 'coupling=non_interacting',
                                   '--input', 'inflow1=const:5e-4',
                                   '--input', 'inflow2=const:2e-4', '--integrator', 'zoh',
                                   '--step-size', '10', '--duration', '500'],
    'two_reversal': ['two_tank', '--params-file', TWO_LAB, '--set', 'initial_level1=0.1',
                     '--set', 'initial_level2=0.3', '--step-size', '0.01', '--duration', '10'],
    'two_2_9_zoh': ['two_tank', '--params-file', TWO_2_9, '--set', 'initial_level1=1.0',
                    '--set', 'initial_level2=0.5', '--input', 'inflow1=const:1e-3',
                    '--input', 'inflow2=step:0,5e-4,1000', '--integrator', 'zoh',
                    '--input-policy', 'hold', '--step-size', '100', '--duration', '5000'],
    # Table suspension, example 2.2.
    'table_step': ['table', '--params-file', TABLE_2_2, '--input', f'force=const:{FORCE}',
                   '--step-size', '0.01', '--duration', '5'],
    'table_sum': ['table', '--params-file', TABLE_2_2, '--input', 'force=const:30',
                  '--input', f'disturbance=const:{FORCE - 30}', '--step-size', '0.01',
                  '--duration', '5'],
    'table_late_step': ['table', '--params-file', TABLE_2_2,
                        '--input', f'force=step:0,{FORCE},1', '--step-size', '0.01',
                        '--duration', '5'],
    # Aircraft pitch.
    'pitch_linear': ['aircraft_pitch', '--params-file', PITCH, '--set', 'elevator_limit=0',
                     '--input', 'elevator_cmd=const:0.2', '--step-size', '0.01',
                     '--duration', '10'],
    'pitch_zoh': ['aircraft_pitch', '--params-file', PITCH, '--set', 'elevator_limit=0',
                  '--set', 'initial_alpha=0.01', '--set', 'initial_pitch_rate=-0.02',
                  '--set', 'initial_pitch=0.05', '--input', 'elevator_cmd=step:0.1,-0.05,2',
                  '--integrator', 'zoh', '--input-policy', 'hold', '--step-size', '0.25',
                  '--duration', '10'],
    'pitch_saturated': ['aircraft_pitch', '--params-file', PITCH,
                        '--input', 'elevator_cmd=const:1.0', '--step-size', '0.01',
                        '--duration', '3'],
    'pitch_saturated_down': ['aircraft_pitch', '--params-file', PITCH, '--integrator', 'euler',
                             '--input', 'elevator_cmd=const:-1.0', '--step-size', '0.02',
                             '--duration', '1'],
    # Two-state lti.
    'osc_rk4': [*OSC, '--input', 'f=step:0.5,-0.3,2.1', '--step-size', '0.01',
                '--duration', '6'],
    'osc_zoh': [*OSC, '--input', 'f=step:0.5,-0.3,0.9', '--integrator', 'zoh',
                '--input-policy', 'hold', '--step-size', '0.3', '--duration', '6'],
    # Input policies (rk4 and compatible methods), step 0.02 s.
    **{f'policy_{p}': [*LAG, '--integrator', 'rk4', '--step-size', '0.02',
                       '--input-policy', p]
       for p in ('hold', 'delay', 'extrapolate_linear', 'extrapolate_quadratic')},
    **{f'subframe_{m}_{p}': [*LAG, '--integrator', m, '--step-size', '0.1',
                             '--input-policy', p]
       for m in ('rk2_midpoint', 'rtam2') for p in ('subframe', 'exact')},
    # Orders of accuracy.
    **{f'order_{m}_{h}': [*LAG, '--integrator', m, '--step-size', str(h)]
       for m in ORDERS for h in ORDER_STEPS},
    **{f'order_sqrt_{h}': ['tank', '--params-file', SQRT_LAB, '--set', 'max_level=0',
                           '--step-size', str(h), '--duration', '4']
       for h in (0.4, 0.2, 0.1)},
    # Stability: 1 % beyond each method's limit on the example 1.2 tank, and below it.
    **{f'unstable_{m}': ['tank', '--params-file', TANK_1_2, '--integrator', m,
                         '--step-size', repr(1.01 * limit * TAU), '--duration', '1e6']
       for m, limit in RAY_LIMITS.items()},
    'euler_2400': ['tank', '--params-file', TANK_1_2, '--integrator', 'euler',
                   '--step-size', '2400', '--duration', '24000'],
    'euler_stable': ['tank', '--params-file', TANK_1_2, '--integrator', 'euler',
                     '--step-size', '2399', '--duration', '23990',
                     '--input', f'inflow=const:{F1}'],
    'euler_allowed': ['tank', '--params-file', TANK_1_2, '--integrator', 'euler',
                      '--step-size', '2401', '--duration', '24010', '--allow-unstable'],
    'pitch_unstable': ['aircraft_pitch', '--integrator', 'euler', '--step-size', '0.11'],
    # Area 0.1 m^2 puts the limit (about 547 s) below the largest step_size (3600 s).
    'sqrt_from_empty_unstable': ['tank', '--set', 'outflow_model=sqrt', '--set', 'area=0.1',
                                 '--set', 'initial_level=0', '--input', 'inflow=const:1e-3',
                                 '--integrator', 'euler', '--step-size', '1000',
                                 '--duration', '1e4'],
    # CSV contract.
    'duration_not_whole': ['tank', '--step-size', '0.01', '--duration', '0.015'],
}

# Bad arguments: (arguments, text the one error line must contain).  A name
# of a YAML_FILES entry stands for that file.
YAML_FILES = {
    'area_text.yaml': 'tank:\n  ros__parameters:\n    area: fast\n',
    'names_not_list.yaml': 'lti:\n  ros__parameters:\n    state_names: x\n',
    'coupling_number.yaml': 'two_tank:\n  ros__parameters:\n    coupling: 1\n',
    'integrator_number.yaml': '/**:\n  ros__parameters:\n    integrator: 4\n',
}
BAD = {
    'unknown plant': (['pump'], "invalid choice: 'pump'"),
    'no plant': ([], 'PLANT'),
    'unknown option': (['tank', '--speed', '2'], 'unrecognized arguments: --speed'),
    'missing value': (['tank', '--step-size'], 'expected one argument'),
    'not a number': (['tank', '--duration', 'long'], "invalid float value: 'long'"),
    'nan text': (['tank', '--set', 'area=nan'], "'area'"),
    'yaml inf': (['tank', '--set', 'area=.inf'], "'area' = inf"),
    'yaml nan': (['table', '--set', 'mass=.nan'], "'mass' = nan"),
    'nan in list': (['lti', '--set', 'b=[.nan]'], "'b'"),
    'input nan': (['tank', '--input', 'inflow=const:nan'], 'finite'),
    'input inf': (['tank', '--input', 'inflow=const:inf'], 'finite'),
    'input arity': (['tank', '--input', 'inflow=step:0,1'], 'step:V0,V1,T_STEP'),
    'input range': (['two_tank', '--input', 'inflow2=const:-1e-3'], "'inflow2'"),
    'list length': (['lti', '--set', 'state_names=[p, v]'], 'length 4'),
    'airframe length': (['aircraft_pitch', '--set', 'airframe_b=[0.232, 0.0203]'],
                        'exactly 3'),
    'text for number': (['tank', '--params-file', 'area_text.yaml'], "'area' = 'fast'"),
    'text for list': (['lti', '--params-file', 'names_not_list.yaml'], "'state_names'"),
    'number for choice': (['two_tank', '--params-file', 'coupling_number.yaml'],
                          "'coupling'"),
    'number for name': (['tank', '--params-file', 'integrator_number.yaml'],
                        "'integrator'"),
    'negative duration': (['tank', '--duration', '-1'], "'duration'"),
    'duration under a step': (['tank', '--duration', '0.004'], 'at least one step_size'),
    'zoh with a rim': (['tank', '--integrator', 'zoh', '--set', 'max_level=2'], 'linear'),
}


def _run(argv):
    """Run the installed ``simulate`` with ``argv``; return the completed process."""
    return subprocess.run([installed('simulate'), *argv], capture_output=True, text=True,
                          timeout=300)


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    """Run every case of CASES and BAD, three at a time; return the processes by name."""
    folder = tmp_path_factory.mktemp('yaml')
    for name, text in YAML_FILES.items():
        (folder / name).write_text(text)
    jobs = dict(CASES)
    for name, (argv, _) in BAD.items():
        jobs['bad ' + name] = [str(folder / a) if a in YAML_FILES else a for a in argv]
    with ThreadPoolExecutor(max_workers=3) as pool:
        procs = dict(zip(jobs, pool.map(_run, jobs.values())))
    return procs


def _csv(proc):
    """Return ``{column: array}`` of a successful run; check the CSV's form on the way."""
    assert proc.returncode == 0, proc.stderr
    assert 'Traceback' not in proc.stderr
    reader = csv.reader(io.StringIO(proc.stdout))
    header = next(reader)
    rows = list(reader)
    assert header[0] == 't' and len(set(header)) == len(header)
    for row in rows:
        assert len(row) == len(header)
        for field in row:
            assert repr(float(field)) == field  # full precision, reads back exactly
    data = np.array([[float(v) for v in row] for row in rows])
    return {name: data[:, i] for i, name in enumerate(header)}


def _preset(path, key):
    """Return the ros__parameters of block ``key`` of an installed preset."""
    with open(path) as stream:
        return yaml.safe_load(stream)[key]['ros__parameters']


# --- tank ------------------------------------------------------------------------------


def test_tank_rk4_follows_eq_1_60(runs):
    """rk4, T = 20 s on example 1.2: H(t) = R F + (H0 - R F) exp(-t/(A R)) to 1e-9."""
    d = _csv(runs['tank_rk4'])
    exact = RES * F1 + (H0 - RES * F1) * np.exp(-d['t'] / TAU)
    assert len(d['t']) == 181
    np.testing.assert_allclose(d['level'], exact, rtol=1e-9, atol=0)
    np.testing.assert_allclose(d['outflow'], d['level'] / RES, rtol=1e-14, atol=0)
    assert not d['spill'].any()


def test_tank_zoh_is_exact(runs):
    """Zoh with 10-minute frames hits eq. 1.60 at every frame to rounding."""
    d = _csv(runs['tank_zoh'])
    exact = RES * F1 + (H0 - RES * F1) * np.exp(-d['t'] / TAU)
    np.testing.assert_allclose(d['level'], exact, rtol=1e-13, atol=0)


def test_table_1_3_euler_column_is_eq_1_48(runs):
    """The installed preset with Euler, T = 15 s is eq. 1.48 to rounding and table 1.3."""
    d = _csv(runs['table_1_3'])
    h = [H0]
    for _ in range(8):
        h.append((1 - 15.0 / TAU) * h[-1] + 15.0 / AREA * F1)
    np.testing.assert_allclose(d['level'], h, rtol=1e-14, atol=0)
    book = {1: 4.0750, 2: 4.1491, 3: 4.2222, 4: 4.2944, 8: 4.5744}
    for n, level_ft in book.items():
        assert abs(d['level'][n] / FT - level_ft) <= 5e-5 + 1e-12


def test_sqrt_tank_steady_state(runs):
    """Square-root outflow from empty with 0.5 L/s settles at (F/c)^2, outflow = inflow."""
    c = _preset(SQRT_LAB, 'tank')['discharge_coefficient']
    d = _csv(runs['sqrt_steady'])
    assert d['level'][0] == 0.0
    assert d['level'][-1] == pytest.approx((5e-4 / c) ** 2, rel=1e-9)
    assert d['outflow'][-1] == pytest.approx(5e-4, rel=1e-9)
    assert np.all(np.diff(d['level']) >= 0.0)


def test_sqrt_tank_drains_as_the_closed_form(runs):
    """Draining: sqrt(H) = sqrt(H0) - c t/(2A) until empty at 2 A sqrt(H0)/c, then 0."""
    d = _csv(runs['sqrt_drain'])
    t_empty = 2 * SQRT_AREA * math.sqrt(SQRT_H0) / SQRT_C
    exact = np.maximum(math.sqrt(SQRT_H0) - SQRT_C * d['t'] / (2 * SQRT_AREA), 0.0) ** 2
    np.testing.assert_allclose(d['level'], exact, rtol=0, atol=1e-6)
    after = d['t'] > t_empty + 0.05
    assert after.any() and not d['level'][after].any() and not d['outflow'][after].any()
    np.testing.assert_allclose(d['outflow'], SQRT_C * np.sqrt(d['level']), rtol=1e-14)


def test_sqrt_tank_coarse_euler_never_negative(runs):
    """Euler with T = 2 s overshoots the empty tank: the level stops at 0, outflow 0 there."""
    d = _csv(runs['sqrt_drain_euler'])
    assert np.all(d['level'] >= 0.0)
    empty = d['level'] == 0.0
    assert empty[-5:].all() and not d['outflow'][empty].any()
    assert d['level'][1] == pytest.approx(SQRT_H0 - 2 * SQRT_C * math.sqrt(SQRT_H0) / SQRT_AREA)


def test_rim_spills_then_drains(runs):
    """Lab tank: 2 L/s fills to the 0.4 m rim and spills F - H/R; after 5 s 0.5 L/s drains."""
    p = _preset(TANK_LAB, 'tank')
    area, res, rim = p['area'], p['resistance'], p['max_level']
    d = _csv(runs['rim'])
    t = d['t']
    tau = area * res
    fill = t < 5.0
    np.testing.assert_allclose(d['level'][fill],
                               np.minimum(res * 2e-3 * (1 - np.exp(-t[fill] / tau)), rim),
                               rtol=0, atol=1e-9)
    at_rim = fill & (d['level'] >= rim)
    assert t[at_rim][0] == pytest.approx(tau * math.log(2.0), abs=0.011)
    assert d['level'].max() == rim
    np.testing.assert_allclose(d['spill'][at_rim], 2e-3 - rim / res, rtol=1e-12)
    assert not d['spill'][fill & ~at_rim].any() and not d['spill'][~fill].any()
    drain = ~fill
    np.testing.assert_allclose(d['level'][drain],
                               res * 5e-4 + (rim - res * 5e-4) * np.exp(-(t[drain] - 5) / tau),
                               rtol=0, atol=1e-9)


# --- two tanks -------------------------------------------------------------------------


def _two_tank_matrices(path, coupling):
    """Return areas and spec section 8's A, B from a preset's numbers."""
    p = _preset(path, 'two_tank')
    a1, a2, r12, r2 = p['area1'], p['area2'], p['resistance12'], p['resistance2']
    if coupling == 'interacting':
        a = [[-1 / (a1 * r12), 1 / (a1 * r12)], [1 / (a2 * r12), -1 / (a2 * r2) - 1 / (a2 * r12)]]
    else:
        a = [[-1 / (a1 * r12), 0.0], [1 / (a2 * r12), -1 / (a2 * r2)]]
    return (a1, a2, r12, r2), np.array(a), np.diag([1 / a1, 1 / a2])


def _levels(d):
    """Return the two levels of a two_tank run as an (N, 2) array."""
    return np.column_stack([d['level1'], d['level2']])


@pytest.mark.parametrize('coupling', ['interacting', 'non_interacting'])
def test_two_tank_transient_and_outputs(runs, coupling):
    """rk4 follows x_ss + expm(A t)(x0 - x_ss); flow12, outflow and volume as defined."""
    (a1, a2, r12, r2), a, b = _two_tank_matrices(TWO_LAB, coupling)
    d = _csv(runs[f'two_{coupling}'])
    steady = -np.linalg.solve(a, b @ [5e-4, 2e-4])
    exact = np.array([steady + expm(a * t) @ (np.zeros(2) - steady) for t in d['t']])
    np.testing.assert_allclose(_levels(d), exact, rtol=0, atol=1e-11)
    h1, h2 = d['level1'], d['level2']
    flow12 = (h1 - h2) / r12 if coupling == 'interacting' else h1 / r12
    np.testing.assert_allclose(d['flow12'], flow12, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(d['outflow'], h2 / r2, rtol=1e-12)
    np.testing.assert_allclose(d['volume'], a1 * h1 + a2 * h2, rtol=1e-14)


@pytest.mark.parametrize('coupling, h1, h2', [
    ('interacting', 200.0 * 5e-4 + 400.0 * 7e-4, 400.0 * 7e-4),   # H2 = R2 (F1+F2), +R12 F1
    ('non_interacting', 200.0 * 5e-4, 400.0 * 7e-4),              # H1 = R12 F1
])
def test_two_tank_steady_states(runs, coupling, h1, h2):
    """Long zoh runs settle at the hand-derived levels of the lab preset."""
    p = _preset(TWO_LAB, 'two_tank')
    assert (p['resistance12'], p['resistance2']) == (200.0, 400.0)
    d = _csv(runs[f'two_{coupling}_steady'])
    assert _levels(d)[-1] == pytest.approx([h1, h2], rel=1e-12)
    assert d['outflow'][-1] == pytest.approx(7e-4, rel=1e-12)


def test_two_tank_flow_reverses(runs):
    """Interacting, H2(0) > H1(0), no inflow: flow12 < 0, tank 1 fills first; expm."""
    (_, _, r12, _), a, _ = _two_tank_matrices(TWO_LAB, 'interacting')
    d = _csv(runs['two_reversal'])
    exact = np.array([expm(a * t) @ [0.1, 0.3] for t in d['t']])
    np.testing.assert_allclose(_levels(d), exact, rtol=0, atol=1e-11)
    assert d['flow12'][0] == pytest.approx((0.1 - 0.3) / r12, rel=1e-14)
    reversed_ = d['flow12'] < 0
    assert reversed_[:10].all() and d['level1'][10] > 0.1
    assert np.all(np.diff(d['level1'][reversed_]) > 0)


def test_example_2_9_zoh_with_spec_matrices(runs):
    """The example 2.9 preset, zoh with 100 s frames, a held inflow step: expm recursion."""
    (a1, a2, _, _), a, b = _two_tank_matrices(TWO_2_9, 'interacting')
    d = _csv(runs['two_2_9_zoh'])
    h = 100.0
    aug = np.zeros((4, 4))
    aug[:2, :2], aug[:2, 2:] = a * h, b * h
    e = expm(aug)
    x, expected = np.array([1.0, 0.5]), []
    for n in range(len(d['t'])):
        expected.append(x)
        x = e[:2, :2] @ x + e[:2, 2:] @ [1e-3, 5e-4 if n * h >= 1000 else 0.0]
    np.testing.assert_allclose(_levels(d), expected, rtol=1e-10, atol=0)
    np.testing.assert_allclose(d['volume'], a1 * d['level1'] + a2 * d['level2'], rtol=1e-14)


# --- table, example 2.2 ----------------------------------------------------------------


def _table_position(t):
    """Return x(t) [m] of the example 2.2 table for the step FORCE at t = 0 (0 before)."""
    wn = math.sqrt(STIFF / MASS)
    zeta = DAMP / (2 * math.sqrt(STIFF * MASS))
    wd, sigma = wn * math.sqrt(1 - zeta ** 2), zeta * wn
    t = np.asarray(t, float)
    x = FORCE / STIFF * (1 - np.exp(-sigma * t) * (np.cos(wd * t) + sigma / wd * np.sin(wd * t)))
    return np.where(t > 0, x, 0.0)


def test_table_step_response(runs):
    """Example 2.2 from the preset: x(t) analytic to 1e-7 m, the book's numbers in ft."""
    d = _csv(runs['table_step'])
    t = d['t']
    np.testing.assert_allclose(d['position'], _table_position(t), rtol=0, atol=1e-7)
    # The book's response, printed with 4-5 digits: wn 6.0187, zeta 0.2675.
    book = 0.2667 * (1 - np.exp(-1.6100 * t) * (np.cos(5.7994 * t) + 0.2776 * np.sin(5.7994 * t)))
    np.testing.assert_allclose(d['position'] / FT, book, rtol=0, atol=2e-4)
    assert d['position'][-1] / FT == pytest.approx(0.2667, abs=1e-3)
    # The velocity first returns to zero at the first peak, t = pi / wd.
    last_rising = 1 + np.nonzero(np.diff(np.sign(d['velocity'][1:])))[0][0]
    assert t[last_rising] == pytest.approx(math.pi / 5.7994, abs=0.011)
    accel = (FORCE - DAMP * d['velocity'] - STIFF * d['position']) / MASS
    np.testing.assert_allclose(d['acceleration'], accel, rtol=1e-12, atol=1e-12)


def test_table_force_and_disturbance_add(runs):
    """30 N of force plus 23.37866 N of disturbance is the 53.37866 N step."""
    d, s = _csv(runs['table_sum']), _csv(runs['table_step'])
    for name in ('position', 'velocity', 'acceleration'):
        np.testing.assert_allclose(d[name], s[name], rtol=1e-12, atol=1e-15)


def test_table_late_step_keeps_rk4_accuracy(runs):
    """A step at t = 1 s on the frame grid (default policy exact): x(t - 1) to 1e-7 m."""
    d = _csv(runs['table_late_step'])
    np.testing.assert_allclose(d['position'], _table_position(d['t'] - 1.0), rtol=0, atol=1e-7)
    before = d['t'] < 1.0
    assert not d['position'][before].any() and not d['acceleration'][before].any()
    assert d['acceleration'][round(1.0 / 0.01)] == pytest.approx(FORCE / MASS, rel=1e-12)


# --- aircraft pitch --------------------------------------------------------------------


def _pitch_system():
    """Return A, B of the 4-state pitch plant (spec section 7 plus the actuator lag)."""
    a = np.zeros((4, 4))
    a[:3, :3], a[:3, 3], a[3, 3] = AIRFRAME_A, AIRFRAME_B, -1 / ACTUATOR_TAU
    return a, np.array([0.0, 0.0, 0.0, 1 / ACTUATOR_TAU])


def test_pitch_linear_against_transfer_function(runs):
    """elevator_limit 0: pitch is the step response of theta/delta times the lag."""
    assert _preset(PITCH, 'aircraft_pitch')['actuator_time_constant'] == ACTUATOR_TAU
    d = _csv(runs['pitch_linear'])
    t = d['t']
    lag = 1 / ACTUATOR_TAU
    num = np.polymul([1.151, 0.1774], [lag])
    den = np.polymul([1.0, 0.739, 0.921, 0.0], [1.0, lag])
    _, theta = signal.step((num, den), T=t)
    # The spec's coefficients are rounded to 4 digits: 0.1 % of the response.
    np.testing.assert_allclose(d['pitch'], 0.2 * theta, rtol=0, atol=1e-3 * d['pitch'].max())
    a, b = _pitch_system()
    _, _, x = signal.lsim((a, b[:, None], np.eye(4), np.zeros((4, 1))), 0.2 * np.ones_like(t),
                          t)
    states = np.column_stack([d['alpha'], d['pitch_rate'], d['pitch'], d['elevator']])
    np.testing.assert_allclose(states, x, rtol=0, atol=1e-5)
    np.testing.assert_allclose(d['elevator'], 0.2 * (1 - np.exp(-t * lag)), rtol=0, atol=5e-6)
    np.testing.assert_allclose(d['flight_path_angle'], d['pitch'] - d['alpha'], rtol=0,
                               atol=1e-15)


def test_pitch_zoh_is_exact(runs):
    """Zoh, 0.25 s frames, held command step: the expm recursion to 1e-10."""
    d = _csv(runs['pitch_zoh'])
    a, b = _pitch_system()
    aug = np.zeros((5, 5))
    aug[:4, :4], aug[:4, 4] = a * 0.25, b * 0.25
    e = expm(aug)
    x, expected = np.array([0.01, -0.02, 0.05, 0.0]), []
    for n in range(len(d['t'])):
        expected.append(x)
        x = e[:4, :4] @ x + e[:4, 4] * (0.1 if n * 0.25 < 2 else -0.05)
    states = np.column_stack([d['alpha'], d['pitch_rate'], d['pitch'], d['elevator']])
    np.testing.assert_allclose(states, expected, rtol=0, atol=1e-10)


def test_pitch_elevator_saturates(runs):
    """A 1 rad command with the 0.35 rad limit: the lag of 0.35, never beyond it."""
    limit = _preset(PITCH, 'aircraft_pitch')['elevator_limit']
    d = _csv(runs['pitch_saturated'])
    t = d['t']
    np.testing.assert_allclose(d['elevator'], limit * (1 - np.exp(-t / ACTUATOR_TAU)), rtol=0,
                               atol=5e-6)
    assert d['elevator'].max() <= limit
    a, b = _pitch_system()
    _, _, x = signal.lsim((a, b[:, None], np.eye(4), np.zeros((4, 1))),
                          limit * np.ones_like(t), t)
    np.testing.assert_allclose(d['pitch'], x[:, 2], rtol=0, atol=1e-5)
    down = _csv(runs['pitch_saturated_down'])
    assert down['elevator'].min() >= -limit
    assert down['elevator'][-1] == pytest.approx(-limit, rel=1e-6)


# --- lti with two states ---------------------------------------------------------------


def _oscillator(h, frames, t_step):
    """
    Return the oscillator's states every ``h``: x(0) = (1, -0.5), f = 0.5, -0.3 from ``t_step``.

    The step is on the frame grid, so the input is constant over every frame
    and the expm recursion is the exact solution.
    """
    aug = np.zeros((3, 3))
    aug[:2, :2], aug[:2, 2] = OSC_A * h, OSC_B * h
    e = expm(aug)
    x, out = np.array([1.0, -0.5]), [np.array([1.0, -0.5])]
    for n in range(frames):
        x = e[:2, :2] @ x + e[:2, 2] * (-0.3 if n >= round(t_step / h) else 0.5)
        out.append(x)
    return np.array(out)


def test_lti_oscillator_rk4(runs):
    """Damped oscillator through --set names and matrices, rk4: a step at 2.1 s, to 1e-6."""
    d = _csv(runs['osc_rk4'])
    assert list(d) == ['t', 'p', 'v', 'pos', 'vel', 'mix']
    expected = _oscillator(0.01, 600, 2.1)
    np.testing.assert_allclose(np.column_stack([d['p'], d['v']]), expected, rtol=0, atol=1e-6)
    u = np.where(d['t'] >= 2.1 - 1e-9, -0.3, 0.5)
    np.testing.assert_allclose(d['mix'], d['p'] + d['v'] + 0.5 * u, rtol=0, atol=1e-15)
    assert d['pos'].tolist() == d['p'].tolist() and d['vel'].tolist() == d['v'].tolist()


def test_lti_oscillator_zoh_held_step(runs):
    """Zoh under hold to 1e-10; the step at 0.9 s is seen at frame 3 (3 * 0.3 < 0.9)."""
    d = _csv(runs['osc_zoh'])
    expected = _oscillator(0.3, 20, 0.9)
    np.testing.assert_allclose(np.column_stack([d['p'], d['v']]), expected, rtol=0, atol=1e-10)


# --- input policies and orders ---------------------------------------------------------


def _lag_input(t):
    """Return the LAG input u(t) = 1 + sin(w t)."""
    return 1.0 + np.sin(LAG_W * t)


def _policy_input(policy, n, c, h):
    """Return the input doc/integrators.md's policy gives a stage at t_n + c h."""
    u = [_lag_input(max(n - j, 0) * h) for j in range(3)]    # u_n, u_(n-1), u_(n-2)
    if policy == 'hold' or n == 0:
        return u[0]
    if policy == 'delay':
        return u[1] + c * (u[0] - u[1])
    if policy == 'extrapolate_linear' or n == 1:
        return u[0] + c * (u[0] - u[1])
    # Parabola through (-2, u_(n-2)), (-1, u_(n-1)), (0, u_n), evaluated at c.
    return np.polyval(np.polyfit([-2.0, -1.0, 0.0], u[::-1], 2), c)


@pytest.mark.parametrize('policy', ['hold', 'delay', 'extrapolate_linear',
                                    'extrapolate_quadratic'])
def test_stream_policies_as_documented(runs, policy):
    """rk4 with each stream policy solves the ODE with that policy's stage inputs."""
    d = _csv(runs[f'policy_{policy}'])
    h, y, expected = 0.02, 1.0, [1.0]
    for n in range(100):
        sol = solve_ivp(lambda t, x: -2 * x + _policy_input(policy, n, (t - n * h) / h, h),
                        (n * h, (n + 1) * h), [y], rtol=1e-12, atol=1e-13, method='DOP853')
        y = sol.y[0, -1]
        expected.append(y)
    np.testing.assert_allclose(d['x'], expected, rtol=0, atol=1e-8)


@pytest.mark.parametrize('method', ['rk2_midpoint', 'rtam2'])
def test_subframe_is_exact_for_compatible_methods(runs, method):
    """Subframe samples at the stage times: the same CSV as the known input function."""
    sub, exact = runs[f'subframe_{method}_subframe'], runs[f'subframe_{method}_exact']
    _csv(sub)
    assert sub.stdout == exact.stdout


def _lag_exact(t):
    """Return the closed-form solution of y' = -2 y + 1 + sin(w t), y(0) = 1."""
    w = LAG_W
    return (0.5 + (1.0 - 0.5 + w / (4 + w * w)) * np.exp(-2 * t)
            + (2 * np.sin(w * t) - w * np.cos(w * t)) / (4 + w * w))


def _slope(errors, steps):
    """Return the fitted slope of log(error) against log(step)."""
    return float(np.polyfit(np.log(steps), np.log(errors), 1)[0])


@pytest.mark.parametrize('method', list(ORDERS))
def test_order_of_accuracy(runs, method):
    """The error at t = 2 s falls as h^order (fitted slope within 0.3), input sampled exactly."""
    errors = [abs(_csv(runs[f'order_{method}_{h}'])['x'][-1] - _lag_exact(2.0))
              for h in ORDER_STEPS]
    assert abs(_slope(errors, ORDER_STEPS) - ORDERS[method]) <= 0.3, errors


def test_order_on_the_nonlinear_tank(runs):
    """rk4 on the draining square-root tank (closed form) is 4th order too."""
    exact = (math.sqrt(SQRT_H0) - SQRT_C * 4.0 / (2 * SQRT_AREA)) ** 2
    steps = (0.4, 0.2, 0.1)
    errors = [abs(_csv(runs[f'order_sqrt_{h}'])['level'][-1] - exact) for h in steps]
    assert abs(_slope(errors, steps) - 4) <= 0.3, errors


# --- stability -------------------------------------------------------------------------


def _error_line(proc):
    """Return the one error line of a failed run, checking exit status 2 and no CSV."""
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ''
    assert 'Traceback' not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith('simulate: error: ')
    return lines[0]


def _largest_stable_step(text):
    """Return the largest stable step [s] quoted in a message."""
    return float(re.search(r'largest stable step is ([0-9.e+-]+) s', text).group(1))


@pytest.mark.parametrize('method', list(RAY_LIMITS))
def test_step_just_beyond_the_limit_is_refused(runs, method):
    """1 % beyond r tau (r: the method's real-axis limit) exits 2 quoting r tau."""
    line = _error_line(runs[f'unstable_{method}'])
    assert f"'{method}'" in line and "'tank'" in line
    assert _largest_stable_step(line) == pytest.approx(RAY_LIMITS[method] * TAU, rel=1e-3)


def test_euler_limit_is_two_tau(runs):
    """Euler: 2400 s is just beyond 2 tau = 2399.9995 s; 2399 s runs and is eq. 1.48."""
    line = _error_line(runs['euler_2400'])
    assert 'step_size 2400 s' in line
    assert _largest_stable_step(line) == pytest.approx(2 * TAU, abs=1e-4) and 2 * TAU < 2400
    d = _csv(runs['euler_stable'])
    h = [H0]
    for _ in range(10):
        h.append((1 - 2399.0 / TAU) * h[-1] + 2399.0 / AREA * F1)
    np.testing.assert_allclose(d['level'], h, rtol=1e-12)


def test_allow_unstable_runs_it(runs):
    """--allow-unstable runs Euler at 2401 s, with one warning quoting the limit."""
    proc = runs['euler_allowed']
    d = _csv(proc)
    assert len(d['t']) == 11
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith('simulate: warning: ')
    assert _largest_stable_step(lines[0]) == pytest.approx(2 * TAU, rel=1e-4)
    # No inflow: (1 - 2401/tau) H0 < 0, so the level is clipped at empty and stays there.
    assert d['level'][0] == H0 and not d['level'][1:].any()


def test_fast_actuator_limits_the_pitch_step(runs):
    """Euler on the pitch plant: the 0.05 s actuator lag limits the step to 2 tau = 0.1 s."""
    line = _error_line(runs['pitch_unstable'])
    assert _largest_stable_step(line) == pytest.approx(2 * ACTUATOR_TAU, rel=1e-3)


def test_nonlinear_tank_judged_at_its_inflow(runs):
    """An empty square-root tank is judged where its inflow takes it, not as neutral."""
    line = _error_line(runs['sqrt_from_empty_unstable'])
    c, area = 8.5484e-4, 0.1                           # the tank's default c; area set
    level = (1e-3 / c) ** 2                            # where 1 L/s settles
    limit = 2 / (c / (2 * math.sqrt(level)) / area)    # Euler: 2 / |dF0/dH / A|
    assert _largest_stable_step(line) == pytest.approx(limit, rel=1e-3)


# --- CSV contract and durations --------------------------------------------------------


@pytest.mark.parametrize('case, header', [
    ('tank_rk4', ['t', 'level', 'outflow', 'spill']),
    ('two_interacting', ['t', 'level1', 'level2', 'flow12', 'outflow', 'volume']),
    ('table_step', ['t', 'position', 'velocity', 'acceleration']),
    ('pitch_linear', ['t', 'alpha', 'pitch_rate', 'pitch', 'elevator', 'flight_path_angle']),
])
def test_header_and_row_count(runs, case, header):
    """Header: t, the states, the outputs not among them; duration / step + 1 rows, t = n h."""
    d = _csv(runs[case])
    assert list(d) == header
    argv = CASES[case]
    step = float(argv[argv.index('--step-size') + 1])
    duration = float(argv[argv.index('--duration') + 1])
    assert len(d['t']) == round(duration / step) + 1
    np.testing.assert_allclose(d['t'], step * np.arange(len(d['t'])), rtol=1e-15, atol=0)
    assert d['t'][-1] == pytest.approx(duration, rel=1e-12)


def test_duration_not_a_whole_number_of_steps(runs):
    """0.015 s of 0.01 s steps ends at 0.01 s, the last step not after it, with a warning."""
    proc = runs['duration_not_whole']
    assert _csv(proc)['t'].tolist() == [0.0, 0.01]
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith('simulate: warning: ')
    assert '0.015' in lines[0] and 't = 0.01 s' in lines[0]


# --- bad arguments ---------------------------------------------------------------------


@pytest.mark.parametrize('case', list(BAD))
def test_bad_argument_is_one_error_line(runs, case):
    """Exit 2, no CSV, no traceback, exactly one 'simulate: error:' line naming the problem."""
    line = _error_line(runs['bad ' + case])
    assert BAD[case][1] in line, line
