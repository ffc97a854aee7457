"""
Reliability: ``/clock`` that bursts 1000 ticks at once, stops, and jumps back.

The plant runs in-process under the test's clock (``plant_harness``): a
linear tank with ``zoh`` and a held inflow, whose frames are exact,
``H(n+1) = e^(-h/tau) H(n) + R (1 - e^(-h/tau)) F``.
"""

import math

from builtin_interfaces.msg import Time as TimeMsg
from plant_harness import Harness, T0
import pytest
import rclpy
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

pytestmark = pytest.mark.ros

AREA, RESISTANCE, LEVEL0, INFLOW = 0.01, 400.0, 0.1, 1e-3
H_NS = 10_000_000


@pytest.fixture
def tank():
    """Yield a linear tank with zoh and a held inflow under the test clock."""
    rclpy.init()
    harness = Harness('tank', {'area': AREA, 'resistance': RESISTANCE,
                               'initial_level': LEVEL0, 'integrator': 'zoh',
                               'step_size': H_NS * 1e-9, 'input_timeout': 0.05,
                               'diagnostics_period': 0.1})
    harness.set_input('inflow', INFLOW)
    yield harness
    harness.close()
    rclpy.shutdown()


def exact(frames, level=LEVEL0):
    """Return the exact levels of ``frames`` frames with the held inflow."""
    decay = math.exp(-H_NS * 1e-9 / (AREA * RESISTANCE))
    out = [level]
    for _ in range(frames - 1):
        out.append(decay * out[-1] + RESISTANCE * (1 - decay) * INFLOW)
    return out


def clock(ns):
    """Return a /clock message for ``ns``."""
    return Clock(clock=TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000))


def test_burst_of_1000_ticks_runs_exactly_1000_frames(tank):
    """1000 /clock messages back to back: frames 1..1000 once each, exact, no slip."""
    assert tank.node.set_parameters([Parameter('input_timeout', value=0.0)])[0].successful
    tank.frame(T0)
    for k in range(1, 1001):
        tank.clock_pub.publish(clock(T0 + k * H_NS))
    tank.spin_until(lambda: len(tank.states) >= 1001, timeout=30.0, what='1000 frames')
    tank.spin_for(0.3)
    assert tank.stamps() == [T0 + k * H_NS for k in range(1001)]
    assert [p[0] for p in tank.positions()] == pytest.approx(exact(1001), abs=1e-12)
    start = len(tank.diagnostics)
    tank.spin_until(lambda: len(tank.diagnostics) >= start + 2, what='diagnostics')
    values = {kv.key: kv.value for kv in tank.diagnostics[-1].values}
    assert values['slips'] == '0' and values['fault'] == ''
    assert int(values['frames_run']) == 1001


def test_stopped_clock_runs_nothing_then_resumes_exactly(tank):
    """The clock stands still for 1 s of wall time: no frame; then one per tick again."""
    for k in range(3):
        tank.frame(T0 + k * H_NS)
    tank.set_input('inflow', INFLOW)
    tank.spin_for(1.0)
    assert len(tank.states) == 3
    tank.frame(T0 + 3 * H_NS)
    tank.frame(T0 + 4 * H_NS)
    assert tank.stamps() == [T0 + k * H_NS for k in range(5)]
    assert [p[0] for p in tank.positions()] == pytest.approx(exact(5), abs=1e-12)
    values = {kv.key: kv.value for kv in tank.diagnostics[-1].values}
    assert values['input_stale.inflow'] == 'false' and values['slips'] == '0'


def test_clock_jumping_back_repeatedly_keeps_the_model_going(tank):
    """Three jumps back: each counted, frames re-anchored, the state continues exactly."""
    stamps = []
    for start in (T0, T0 // 2, T0 // 3):
        for k in range(3):
            tank.set_input('inflow', INFLOW)
            tank.frame(start + k * H_NS)
            stamps.append(start + k * H_NS)
    assert tank.stamps() == stamps
    assert [p[0] for p in tank.positions()] == pytest.approx(exact(9), abs=1e-12)
    tank.spin_until(lambda: any({kv.key: kv.value for kv in d.values}['clock_jumps_back']
                                == '2' for d in tank.diagnostics), what='two jumps counted')
    assert tank.node.health()[2][-1] == ('fault', '')
