"""
The plant core without ROS: its mode machine, its inputs and its frames.

:class:`dynsim_ros.cores.plant.PlantCore` is driven here with plain clock
readings [ns], as the plant node and ``loop --offline`` drive it.  The
expected levels of the linear tank are its exact zero-order-hold solution,
written out here.
"""

import math
import subprocess
import sys

from dynsim_ros.cores.plant import plant_setup, PlantCore
from dynsim_ros.loop import offline
from dynsim_ros.loop.scenario import load_scenario
from dynsim_ros.params.spec import validate_all
from dynsim_ros.runtime.plant_health import FAULT, FINISHED, PAUSED, RUNNING, WAITING
from dynsim_ros.settings import plant as plant_settings
import pytest

AREA, RESISTANCE, LEVEL0 = 2.0, 10.0, 1.0
H, H_NS = 0.1, 100_000_000
#: First clock reading [ns] (0 means "no clock yet" under a simulated clock).
T0 = 1_000_000_000
DECAY = math.exp(-H / (AREA * RESISTANCE))


def make(plant='tank', **given):
    """Return a core of ``plant`` (a linear tank with zoh unless told) and its log list."""
    if plant == 'tank':
        given = {'area': AREA, 'resistance': RESISTANCE, 'initial_level': LEVEL0,
                 'integrator': 'zoh', 'step_size': H, **given}
    values = plant_settings.validate(plant, given)
    log = []
    core = PlantCore(plant_setup(plant, values), values,
                     lambda level, text, kind=None: log.append((level, text, kind)))
    return core, log


def levels(inflows, level=LEVEL0):
    """Return the exact tank levels after each held inflow of ``inflows``."""
    out = []
    for inflow in inflows:
        level = DECAY * level + RESISTANCE * (1.0 - DECAY) * inflow
        out.append(level)
    return out


def level(frames):
    """Return the published level of each frame."""
    return [f.values['level'] for f in frames]


def test_the_core_imports_no_ros():
    code = ('import sys, dynsim_ros.cores.plant; '
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'rcl_interfaces', 'std_msgs', 'sensor_msgs')))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == '[]', out.stdout


def test_waits_for_the_clock_then_runs_every_due_frame():
    core, _ = make()
    assert core.mode.state == WAITING
    assert core.wake(0, sim_time=True) == []          # no /clock yet
    assert core.mode.state == WAITING
    first = core.wake(T0, sim_time=True)
    assert [(f.index, f.stamp) for f in first] == [(0, T0)] and level(first) == [LEVEL0]
    assert core.mode.state == RUNNING
    burst = core.wake(T0 + 3 * H_NS, sim_time=True)   # a clock step of three frames
    assert [(f.index, f.stamp) for f in burst] == [(n, T0 + n * H_NS) for n in (1, 2, 3)]
    assert level(burst) == pytest.approx(levels([0.0] * 3), rel=1e-12)
    frame = burst[-1]
    assert frame.names == ('level',) and frame.position == [frame.values['level']]
    assert frame.velocity == pytest.approx([-frame.values['level'] / (AREA * RESISTANCE)])


def test_a_pause_freezes_and_a_resume_does_not_catch_up():
    core, _ = make()
    core.wake(T0 + 0, True)
    core.wake(T0 + 2 * H_NS, True)
    assert core.set_paused(True, T0 + 2 * H_NS) == 'paused'
    assert core.set_paused(True, T0 + 3 * H_NS) == 'already paused'
    assert core.mode.state == PAUSED
    assert core.wake(T0 + 10 * H_NS, True) == []
    assert core.set_paused(False, T0 + 10 * H_NS) == 'resumed'
    assert core.mode.state == RUNNING
    again = core.wake(T0 + 10 * H_NS, True)           # the next frame, due now: no burst
    assert [(f.index, f.stamp) for f in again] == [(3, T0 + 10 * H_NS)]
    assert level(again) == pytest.approx(levels([0.0] * 3)[-1:], rel=1e-12)
    assert core.set_paused(False, T0 + 11 * H_NS) == 'already running'


def test_a_pause_before_the_first_clock_waits_for_it_after_the_resume():
    core, _ = make()
    core.set_paused(True, 0)
    assert core.mode.state == PAUSED and core.wake(T0, True) == []
    core.set_paused(False, T0)
    assert core.mode.state == WAITING                  # never started: still waiting
    assert [f.stamp for f in core.wake(T0 + H_NS, True)] == [T0 + H_NS]


def test_a_reset_while_paused_stays_paused_and_starts_again_at_the_resume():
    core, _ = make()
    core.offer('inflow', 0.05, T0)
    core.wake(T0, True)
    core.wake(T0 + 4 * H_NS, True)
    core.set_paused(True, T0 + 4 * H_NS)
    assert 'reset' in core.reset()
    assert core.mode.state == PAUSED and core.wake(T0 + 5 * H_NS, True) == []
    core.set_paused(False, T0 + 6 * H_NS)
    frames = core.wake(T0 + 6 * H_NS, True)
    assert [(f.index, f.stamp) for f in frames] == [(0, T0 + 6 * H_NS)]
    assert level(frames) == [LEVEL0]
    # The latest sample stays in force through the reset.
    assert level(core.wake(T0 + 7 * H_NS, True)) == pytest.approx(levels([0.05]), rel=1e-12)


def _diverging():
    """Return an lti core whose state overflows within 300 frames of 10 ms, and its log."""
    return make('lti', a=[1000.0], b=[1.0], c=[1.0], initial_state=[1.0], step_size=0.01)


def test_a_fault_stops_the_frames_until_reset_and_is_logged_once():
    core, log = _diverging()
    core.wake(T0, True)
    frames = core.wake(T0 + 300 * 10_000_000, True)
    assert 50 < len(frames) < 300 and all(math.isfinite(f.values['y']) for f in frames)
    assert core.mode.state == FAULT and 'not finite' in core.mode.fault
    assert core.wake(T0 + 400 * 10_000_000, True) == []
    assert [t for lvl, t, _ in log if lvl == 'error'] == [
        f'fault: {core.mode.fault}; publishing stopped until reset']
    level_, message, values = core.health(T0 + 400 * 10_000_000)
    assert level_ == 2 and dict(values)['mode'] == FAULT and 'not finite' in message
    core.reset()
    assert core.mode.state == WAITING and core.mode.fault is None
    assert [f.values['y'] for f in core.wake(T0 + 500 * 10_000_000, True)] == [1.0]


def test_a_pause_asked_for_in_the_fault_state_holds_after_the_reset():
    core, _ = _diverging()
    core.wake(T0, True)
    core.wake(T0 + 300 * 10_000_000, True)
    assert core.set_paused(True, T0 + 300 * 10_000_000) == 'paused'
    assert core.mode.state == FAULT                    # the fault is what is reported
    core.reset()
    assert core.mode.state == PAUSED and core.wake(T0 + 301 * 10_000_000, True) == []


def test_inputs_take_their_failsafe_until_a_sample_and_when_stale():
    core, log = make(failsafe_inputs=[0.02], input_timeout=2.5 * H)
    core.wake(T0, True)
    core.offer('inflow', 0.08, T0 + H_NS // 2)
    frames = core.wake(T0 + 6 * H_NS, True)
    # Frame 1 came from the failsafe; the sample holds for frames 2..4, then it is stale.
    assert level(frames) == pytest.approx(levels([0.02, 0.08, 0.08, 0.08, 0.02, 0.02]),
                                          rel=1e-12)
    assert core.inputs.stale('inflow', T0 + 6 * H_NS)
    core.health(T0 + 6 * H_NS)
    assert ('warn', "input 'inflow' is stale; using its failsafe value", None) in log


def test_a_sample_out_of_range_is_refused_and_the_previous_one_stays():
    core, log = make(max_inflow=0.1)
    core.offer('inflow', 0.05, T0)
    core.wake(T0, True)
    for bad in (0.2, -0.01, math.nan, math.inf):
        assert core.offer('inflow', bad, T0 + 1) is not None
    assert core.inputs.rejected['inflow'] == 4 and core.inputs.accepted['inflow'] == 1
    assert level(core.wake(T0 + 2 * H_NS, True)) == pytest.approx(levels([0.05, 0.05]),
                                                                  rel=1e-12)
    warnings = [(t, kind) for lvl, t, kind in log if lvl == 'warn']
    assert len(warnings) == 4 and {kind for _, kind in warnings} == {'input rejected'}
    assert 'outside the allowed range [0, 0.1]' in warnings[0][0]


def test_only_every_publish_every_th_frame_is_published():
    core, _ = make(publish_every=3)
    core.wake(T0, True)
    frames = core.wake(T0 + 7 * H_NS, True)
    assert [f.index for f in frames] == [3, 6]
    assert level(frames) == pytest.approx(levels([0.0] * 6)[2::3], rel=1e-12)


def test_an_actuator_fault_acts_on_the_samples():
    core, log = make()
    core.configure_faults(validate_all(plant_settings.fault_parameters(core.simulation.model),
                                       {'inflow.fault': 'stuck'}), T0)
    assert any(lvl == 'warn' and 'stuck' in t for lvl, t, _ in log)
    core.offer('inflow', 0.07, T0)
    core.wake(T0, True)
    core.offer('inflow', 0.01, T0 + H_NS // 2)        # stuck: the first sample stays
    assert level(core.wake(T0 + 3 * H_NS, True)) == pytest.approx(
        levels([0.07] * 3), rel=1e-12)


def test_step_runs_exactly_the_next_frame_with_the_samples_offered_before_it():
    core, _ = make()
    assert level(core.step(0, ahead=False)) == [LEVEL0]
    core.offer('inflow', 0.05, 1)                      # just after frame 0's start
    assert level(core.step(H_NS, ahead=False)) == pytest.approx(levels([0.0]), rel=1e-12)
    assert level(core.step(2 * H_NS, ahead=False)) == pytest.approx(
        levels([0.0, 0.05])[-1:], rel=1e-12)


def test_the_finished_mode_at_the_model_stop_time():
    core, _ = make()
    core.simulation.model.stop_time = 2 * H           # as an FMU's stopTime
    core.wake(T0, True)
    frames = core.wake(T0 + 5 * H_NS, True)
    assert [f.index for f in frames] == [1, 2] and core.mode.state == FINISHED
    assert core.wake(T0 + 6 * H_NS, True) == []
    core.reset()
    assert core.mode.state == WAITING


def test_offline_uses_the_plant_core_input_timeout():
    """``input_timeout`` shorter than the controller period: the plant falls to its failsafe."""
    scenario = load_scenario('tank', duration=1.0)
    plain = offline.run(scenario)
    scenario.params['plant'].update(input_timeout=0.5 * scenario.step_size,
                                    failsafe_inputs=[0.0])
    timed = offline.run(scenario)
    assert plain.output.v.size == timed.output.v.size
    assert timed.output.v[-1] != pytest.approx(plain.output.v[-1], rel=1e-3)
