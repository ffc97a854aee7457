"""
Event-triggered nodes do not detune silently: their input interval is checked against sample_time.

The rule (``dynsim_ros.runtime.event_interval``) by hand; the sensor and
controller nodes over real DDS (a WARN naming both values); the offline
loop; and the aircraft loop with only ``trigger: event`` set, in lockstep:
reported as a problem, said in the node logs at start-up.
"""

import pathlib
import re

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from dynsim_ros.loop import offline
from dynsim_ros.loop.judging.evaluation import evaluate
from dynsim_ros.loop.scenario import load_scenario
from dynsim_ros.nodes.controller_node import ControllerNode
from dynsim_ros.nodes.sensor_node import SensorNode
from dynsim_ros.runtime.diagnostics import ControllerKeys, number, SensorKeys
from dynsim_ros.runtime.event_interval import EventIntervals, MIN_INTERVALS, TOLERANCE
from dynsim_ros.testing import run_loop
from plant_harness import spin_until
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

MS = 1_000_000

#: What a user writes after reading doc/controller.md: the trigger only.
EVENT_ONLY = ('/**/sensor:\n  ros__parameters:\n    trigger: event\n'
              '/**/controller:\n  ros__parameters:\n    trigger: event\n')

#: The same with the sample times set to the input period (the aircraft publishes every 10 ms).
EVENT_MATCHED = ('/**/sensor:\n  ros__parameters:\n    trigger: event\n    sample_time: 0.01\n'
                 '/**/controller:\n  ros__parameters:\n    trigger: event\n'
                 '    sample_time: 0.01\n')


def fed(sample_time, period_ms, count, start=0):
    """Return an EventIntervals fed ``count`` inputs ``period_ms`` apart; and the first message."""
    check = EventIntervals(sample_time, 'controller')
    said = [m for m in (check.add(start + k * period_ms * MS) for k in range(count)) if m]
    return check, said


def test_the_interval_is_unknown_until_enough_inputs():
    check, said = fed(0.02, 10, MIN_INTERVALS)           # MIN_INTERVALS inputs: one short
    assert check.measured is None and not check.mismatch and said == []
    assert check.message() == ''
    check.add(MIN_INTERVALS * 10 * MS)
    assert check.measured == pytest.approx(0.01) and check.mismatch


def test_half_the_sample_time_is_said_once_naming_both_values():
    check, said = fed(0.02, 10, 30)
    assert len(said) == 1, said                          # once, at start-up, not every input
    assert re.search(r"trigger 'event': inputs come every 0\.01 s but sample_time is 0\.02 s",
                     said[0]), said[0]
    assert "controller's discretisation" in said[0] and 'set sample_time to 0.01' in said[0]
    assert check.message() == said[0]


@pytest.mark.parametrize('ratio, mismatch', [
    (1.0, False), (1 + 0.9 * TOLERANCE, False), (1 - 0.9 * TOLERANCE, False),
    (1 + 1.1 * TOLERANCE, True), (1 - 1.1 * TOLERANCE, True), (2.0, True), (0.5, True)])
def test_the_tolerance(ratio, mismatch):
    """Within TOLERANCE (10 %) of sample_time it is fine; beyond, a mismatch."""
    check, said = fed(0.02, 20 * ratio, 12)
    assert check.mismatch is mismatch and bool(said) is mismatch


def test_the_median_ignores_jitter_and_bursts():
    """A catch-up burst and a gap here and there (a loaded machine) do not make a mismatch."""
    check = EventIntervals(0.01, 'sensor')
    t = 0
    for k in range(40):
        t += {7: 1, 8: 19, 20: 2, 21: 18}.get(k % 25, 10) * MS + (k % 3 - 1) * 300_000
        assert check.add(t) == ''
    assert check.measured == pytest.approx(0.01, rel=0.05) and not check.mismatch


def test_a_time_that_does_not_advance_is_ignored_and_restart_forgets():
    check, _ = fed(0.02, 10, 10)
    check.add(0)                                        # earlier than the last: ignored
    assert check.measured == pytest.approx(0.01)
    check.restart()
    assert check.measured is None and not check.mismatch


def test_offline_follows_the_same_rule(tmp_path):
    """The offline loop checks the same intervals; the matched loop meets its requirements."""
    def run(text, name):
        path = tmp_path / f'{name}.yaml'
        path.write_text(text)
        return offline.run(load_scenario('aircraft_pitch', params_files=[str(path)]))
    trace = run(EVENT_ONLY, 'only')
    assert [w.split(': ', 1)[0] for w in trace.extra['warnings']] == \
        ['the sensor', 'the controller'], trace.extra['warnings']
    for warning in trace.extra['warnings']:
        assert "trigger 'event': inputs come every 0.01 s but sample_time is 0.02 s" in \
            warning, warning
    scenario = load_scenario('aircraft_pitch')
    assert not evaluate(scenario, trace).passed        # the detuned loop of the issue
    matched = run(EVENT_MATCHED, 'matched')
    assert matched.extra['warnings'] == []
    assert evaluate(scenario, matched).passed, evaluate(scenario, matched).verdicts


@pytest.fixture
def ros():
    """Initialise rclpy for one test and shut it down afterwards."""
    rclpy.init()
    yield
    rclpy.try_shutdown()


def feed(node, topic, period, count, timeout=20.0):
    """Publish ``count`` samples on ``topic`` every ``period`` s to ``node``; return statuses."""
    driver = rclpy.create_node('interval_driver')
    executor = SingleThreadedExecutor()
    for n in (node, driver):
        executor.add_node(n)
    statuses = []
    driver.create_subscription(DiagnosticArray, '/diagnostics',
                               lambda msg: statuses.extend(msg.status), 10)
    pub = driver.create_publisher(Float64, topic, 10)
    sent = []

    def tick():
        """Timer: one sample (a timer keeps the period on a loaded machine, a loop drifts)."""
        if pub.get_subscription_count() > 0 and len(sent) < count:
            sent.append(None)
            pub.publish(Float64(data=0.1 * len(sent)))
    driver.create_timer(period, tick)
    try:
        spin_until(executor, lambda: len(sent) == count, 10.0 + 3 * count * period,
                   f'{count} samples sent')
        start = len(statuses)
        spin_until(executor, lambda: len(statuses) > start, timeout, 'a status')
        return statuses[start:]
    finally:
        executor.shutdown(timeout_sec=0.0)
        driver.destroy_node()


def values(status):
    """Return a DiagnosticStatus's values as a dict."""
    return {kv.key: kv.value for kv in status.values}


@pytest.mark.ros
@pytest.mark.parametrize('sample_time, level', [(0.5, DiagnosticStatus.WARN),
                                                (0.05, DiagnosticStatus.OK)])
def test_controller_node_keeps_a_warn_naming_both_values(ros, sample_time, level):
    """Measurements every 50 ms: a WARN with sample_time 0.5 s, none with 0.05 s."""
    node = ControllerNode(parameter_overrides=[
        Parameter('trigger', value='event'), Parameter('sample_time', value=sample_time)])
    try:
        statuses = feed(node, 'measurement', 0.05, 30)
        status = statuses[-1]
        measured = number(values(status), ControllerKeys.EVENT_INTERVAL)
        assert measured == pytest.approx(0.05, rel=0.05), values(status)
        assert status.level == level, status
        mismatch = level == DiagnosticStatus.WARN
        assert (values(status)[ControllerKeys.INTERVAL_MISMATCH] == 'true') is mismatch
        if mismatch:
            assert re.search(r'inputs come every 0\.0\d+ s but sample_time is 0\.5 s',
                             status.message), status.message
    finally:
        node.destroy_node()


@pytest.mark.ros
def test_sensor_node_keeps_a_warn_naming_both_values(ros):
    """Inputs every 50 ms to an event sensor with the default sample_time of 0.1 s."""
    node = SensorNode(parameter_overrides=[Parameter('trigger', value='event')])
    try:
        status = feed(node, 'input', 0.05, 30)[-1]
        assert status.level == DiagnosticStatus.WARN
        assert values(status)[SensorKeys.INTERVAL_MISMATCH] == 'true'
        assert re.search(r'inputs come every 0\.0\d+ s but sample_time is 0\.1 s, which the '
                         'lag and delay assume', status.message), status.message
    finally:
        node.destroy_node()


@pytest.mark.ros
@pytest.mark.slow
def test_aircraft_loop_with_only_trigger_event_is_reported(tmp_path):
    """The issue's trap, in lockstep: two problems naming both values, said at start-up."""
    path = tmp_path / 'event.yaml'
    path.write_text(EVENT_ONLY)
    result = run_loop('aircraft_pitch', params_files=[path], duration=1.0)
    assert not result.healthy and result.status == 3, result.summary()
    for role in ('sensor', 'controller'):
        assert any(p.startswith(f"the {role}: trigger 'event': inputs come every 0.01 s but "
                                'sample_time is 0.02 s') for p in result.problems), \
            result.summary()
    logs = pathlib.Path(next(p for p in result.problems if p.startswith('node logs: '))
                        .split(': ', 1)[1])
    for role in ('sensor', 'controller'):
        log = (logs / f'{role}.log').read_text()
        assert "trigger 'event': inputs come every 0.01 s but sample_time is 0.02 s" in log, log
