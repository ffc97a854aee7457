"""
Scheduled faults in scenarios: the schedule, the offline loop, the report, and one online run.

The tank scenario starts empty with the valve shut, so a valve stuck from
the step on keeps the level at exactly 0 and the error at exactly the 0.2 m
step while it lasts; after it the level rises at most at the full valve's
1e-3 m^3/s / 0.01 m^2 = 0.1 m/s, so it needs at least 1.96 s to enter the
2 % band.  These bounds are from the tank's numbers, not from the runner.
"""

import subprocess
import textwrap

from conftest import catch_up_file, installed
from dynsim_ros.loop import offline
from dynsim_ros.loop.judging.evaluation import evaluate
from dynsim_ros.loop.output.report import format_report
from dynsim_ros.loop.scenario import load_scenario, ScenarioError
import pytest

STEP = 0.2            # the tank scenario's setpoint step [m]
MAX_RISE = 0.1        # full valve / area [m/s]


def fault_file(tmp_path, faults, extra=''):
    """Write a scenario based on ``tank`` with the given ``faults:`` YAML; return its path."""
    path = tmp_path / 'scenario_tank_faulty.yaml'
    path.write_text('dynsim_loop:\n  ros__parameters:\n    base: tank\n    duration: 8.0\n'
                    + extra + '    faults:\n' + textwrap.indent(textwrap.dedent(faults), ' ' * 6))
    return path


def load(tmp_path, faults, extra=''):
    """Load the faulty tank scenario."""
    return load_scenario('tank_faulty', path=fault_file(tmp_path, faults, extra))


STUCK_VALVE = """
valve:
  node: plant
  fault: stuck
  start: 0.0
  end: 2.0
"""


def test_base_scenario_gives_nodes_namespace_and_settings(tmp_path):
    """A fault scenario runs the base's nodes in its namespace; its own keys override."""
    sc = load(tmp_path, STUCK_VALVE)
    base = load_scenario('tank')
    assert sc.namespace == '/tank' and sc.name == 'tank_faulty' and sc.base == 'tank'
    assert sc.params == base.params and sc.duration == 8.0
    assert sc.files[0] == base.files[0]
    (fault,) = sc.faults
    assert (fault.node, fault.input_name, fault.kind, fault.start, fault.end) == \
        ('plant', 'inflow', 'stuck', 0.0, 2.0)
    assert fault.parameters == {'inflow.fault': 'stuck'}
    assert fault.cleared == {'inflow.fault': 'none'}


def test_stuck_valve_offline_effect_matches_the_tank_bounds(tmp_path):
    """While stuck the level stays 0 (error = the step); then >= 1.96 s back into the band."""
    sc = load(tmp_path, STUCK_VALVE)
    trace = offline.run(sc)
    evaluation = evaluate(sc, trace)
    (effect,) = evaluation.faults
    assert effect.max_deviation == pytest.approx(STEP, abs=1e-12)
    t0 = evaluation.step_time
    during = trace.output.between(t0, t0 + 2.0)
    assert max(abs(v) for v in during.v) < 1e-12
    assert effect.recovery_time >= (STEP * 0.98) / MAX_RISE - 0.05
    assert effect.recovery_time < 6.0
    lines = '\n'.join(format_report(sc, trace, evaluation))
    assert 'faults:\n  valve: plant inflow stuck from 0 s to 2 s after the step' in lines
    assert 'largest |level - setpoint| while active 0.2 m' in lines


def test_the_same_schedule_gives_the_same_run(tmp_path):
    """Deterministic: a seeded noise fault twice gives identical traces."""
    noisy = """
    wobble:
      node: sensor
      fault: noise
      params:
        fault_noise_stddev: 0.01
      start: 1.0
      end: 3.0
    """
    sc = load(tmp_path, noisy)
    a, b = offline.run(sc), offline.run(sc)
    assert list(a.output.v) == list(b.output.v) and list(a.measurement.v) == \
        list(b.measurement.v)
    clean = offline.run(load_scenario('tank', duration=8.0))
    assert list(a.measurement.v) != list(clean.measurement.v)


def test_sensor_stuck_at_zero_keeps_the_valve_open(tmp_path):
    """A level sensor stuck at the empty tank's reading from the step: the valve opens fully."""
    sc = load(tmp_path, """
    frozen:
      node: sensor
      fault: stuck
      start: 0.0
      end: 3.0
    """)
    trace = offline.run(sc)
    t0 = trace.step_time(sc.step)
    measured = trace.measurement.between(t0 + 0.2, t0 + 2.9)
    held = set(measured.v)          # the noisy reading of the empty tank, clipped at 0
    assert len(held) == 1 and 0.0 <= held.pop() < 0.002
    commands = trace.command.between(t0 + 1.0, t0 + 3.0)
    assert min(commands.v) == pytest.approx(1e-3)      # the valve's limit, all the time
    (effect,) = evaluate(sc, trace).faults
    assert effect.max_deviation == pytest.approx(STEP, abs=1e-12)   # level 0 at the step


@pytest.mark.parametrize('faults, words', [
    ('x:\n  node: controller\n  fault: stuck\n  start: 1\n', ['faults.x.node', 'plant, sensor']),
    ('x:\n  node: plant\n  fault: melted\n  start: 1\n', ['faults.x.fault', 'rate_limit']),
    ('x:\n  node: plant\n  input: outflow\n  fault: stuck\n  start: 1\n',
     ['faults.x.input', 'inflow']),
    ('x:\n  node: sensor\n  fault: drift\n  start: 2\n  end: 1\n', ['faults.x.end', 'after']),
    ('x:\n  node: sensor\n  fault: drift\n  start: -1\n', ['faults.x.start', '>= 0']),
    ('x:\n  node: sensor\n  fault: drift\n', ['faults.x.start', 'missing']),
    ('x:\n  node: sensor\n  fault: drift\n  start: 1\n  params:\n    fault_rate: 1\n',
     ['faults.x.params.fault_rate', 'fault_drift_rate']),
    ('x:\n  node: plant\n  fault: loss\n  start: 1\n  params:\n    fault_effectiveness: 2\n',
     ['inflow.fault_effectiveness', '<= 1']),
    ('x:\n  node: plant\n  fault: loss\n  when: 1\n', ['faults.x.when', 'start']),
])
def test_bad_schedules_are_refused_with_the_key(tmp_path, faults, words):
    """Each mistake names the key and what is allowed."""
    with pytest.raises(ScenarioError) as err:
        load(tmp_path, faults)
    for word in words:
        assert word in str(err.value), str(err.value)


def test_shipped_fault_scenarios_run_offline():
    """Both shipped fault scenarios run with ``loop --offline NAME`` and report their faults."""
    out = subprocess.run([installed('loop'), '--offline', 'aircraft_pitch_elevator_stuck',
                          'tank_level_sensor_drift'], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert 'elevator_stuck: plant elevator_cmd stuck from 1 s to 3 s after the step' \
        in out.stdout
    assert 'level_drift: sensor drift from 6 s to 10 s after the step' in out.stdout
    assert out.stdout.count('largest |') == 2


LOST_VALVE = """
valve:
  node: plant
  fault: loss
  params:
    fault_effectiveness: 0.0
  start: 0.5
  end: 1.5
"""


def _never_rises(series):
    """Return whether a level series never rises (the tank only drains)."""
    return all(b <= a + 1e-12 for a, b in zip(series.v, series.v[1:]))


@pytest.mark.ros
@pytest.mark.slow
def test_scheduled_fault_reaches_the_running_plant_as_offline(tmp_path):
    """Online the runner sets the fault on the plant: with no valve the level only drains."""
    path = fault_file(tmp_path, LOST_VALVE, extra='    description: valve lost\n')
    sc = load_scenario('tank_faulty', path=path, duration=3.0,
                       params_files=(catch_up_file(tmp_path, '/tank/tank'),))
    from dynsim_ros.loop.online import runner as online
    runs = {'offline': offline.run(sc)}
    runs['online'], health = online.run(sc)
    assert health.healthy, health.problems
    for mode, trace in runs.items():
        t0 = trace.step_time(sc.step)
        # The valve rises the level before and after, and not at all while lost (the
        # set takes milliseconds to arrive: judged from 0.1 s into the fault on).
        assert not _never_rises(trace.output.between(t0 + 0.1, t0 + 0.5)), mode
        assert _never_rises(trace.output.between(t0 + 0.6, t0 + 1.5)), mode
        assert not _never_rises(trace.output.between(t0 + 1.6, t0 + 2.0)), mode
        (effect,) = evaluate(sc, trace).faults
        assert effect.recovery_time is not None and effect.max_deviation > 0.1, mode
