"""
The online run's health and latencies from hand-made records, without rclpy.

Every expected value is worked out by hand from the definitions in
doc/loop.md: plant frames every 10 ms, a step at 0.995 s judged for 2 s
(window [0.995, 2.995]), the controller's period 50 ms.
"""

import subprocess
import sys

from dynsim_ros.loop.judging.health import assess, input_fed, latencies
from dynsim_ros.loop.judging.traces import Series, Trace
import numpy as np
import pytest

T_STEP, DURATION, FRAME, CONTROLLER = 0.995, 2.0, 0.01, 0.05


def _plant(arrival, level=0, message='running', mode='running', fault='', rtf='1', slips='0',
           slipped='0', late='0', catch_up='0', inflow='0.01'):
    """Return one plant status record."""
    return (arrival, level, message, {
        'mode': mode, 'fault': fault, 'real_time_factor': rtf, 'slips': slips,
        'slipped_frames': slipped, 'late_callbacks': late, 'catch_up_frames': catch_up,
        'frames_run': '300', 'input_age.inflow': inflow})


def _controller(arrival, stale, message):
    """Return one controller status record."""
    return (arrival, 2 if stale else 0, message, {'stale': 'true' if stale else 'false'})


#: Frames 0 .. 3.50 s, the two at 2.00 and 2.01 s lost; they arrive at twice their stamp.
STAMPS = np.array([round(0.01 * n, 10) for n in range(351) if n not in (200, 201)])
#: Measurements, and commands after them: the last pair is late.
MEASUREMENTS = [1.0534, 1.5534, 2.5055]
COMMANDS = [1.06, 1.56, 2.5755]


def _trace():
    """Return a trace with the frames, measurements and commands above."""
    empty = Series.of([])
    return Trace(mode='online', output=empty, setpoint=empty,
                 measurement=Series.of((t, 0.0) for t in MEASUREMENTS),
                 command=Series.of((t, 0.0) for t in COMMANDS),
                 extra={'stamps': STAMPS, 'stamp_arrivals': 2.0 * STAMPS})


def _records(plant=None, controller=()):
    """Return monitor records with a quiet plant unless given."""
    if plant is None:
        plant = [_plant(0.5, rtf='0.9', slips='1', slipped='4', late='2', catch_up='3'),
                 _plant(1.5, rtf='0.98', slips='1', slipped='4', late='4', catch_up='5'),
                 _plant(2.5, rtf='1.01', slips='1', slipped='4', late='5', catch_up='7'),
                 _plant(3.2, rtf='0.97', slips='1', slipped='4', late='5', catch_up='7')]
    return {'diagnostics': plant, 'controller': list(controller)}


def _assess(records):
    """Return the health of the hand-made run."""
    return assess(records, _trace(), T_STEP, DURATION, FRAME, CONTROLLER, 1.0)


def test_a_quiet_run_is_healthy_with_the_counts_split_at_the_step():
    """Counters after the step are the last status minus the last one before it."""
    health = _assess(_records(controller=[_controller(2.0, False, 'controlling')]))
    assert health.healthy, health.problems
    assert health.before_step == {'slips': 1, 'slipped_frames': 4, 'late_callbacks': 2,
                                  'catch_up_frames': 3}
    assert health.window == {'slips': 0, 'slipped_frames': 0, 'late_callbacks': 3,
                             'catch_up_frames': 4}
    # 0.9 arrived before the step; 0.97 at 3.2 s is within 1.5 periods of the end.
    assert health.rtf_min == pytest.approx(0.97)
    # Frames 1.00 .. 2.99 s: 200 expected, 2 lost; they arrive at half speed.
    assert health.frames_received == 198 and health.frames_missing == 2
    assert health.rtf_stamps == pytest.approx(0.5)
    assert health.plant['frames_run'] == '300'


def test_latency_samples_beyond_the_offline_model_are_counted():
    """Only the last measurement's loop latency exceeds one period + one frame + slack."""
    health = _assess(_records())
    assert health.latency['plant_sensor'] == pytest.approx([0.0034, 0.0034, 0.0055])
    assert health.latency['sensor_command'] == pytest.approx([0.0066, 0.0066, 0.07])
    assert health.latency['loop'] == pytest.approx([0.0066, 0.0066, 0.0745])
    # 0.0745 s > 0.05 + 0.01 + 0.003 s; every plant_sensor sample is within 0.013 s.
    assert (health.beyond_model, health.latency_samples) == (1, 6)


def test_a_stale_controller_in_the_window_makes_the_run_unhealthy():
    """The controller's stale status inside the window is a problem naming its message."""
    message = 'measurement stale (0.612 s old): publishing failsafe_command 0'
    health = _assess(_records(controller=[_controller(0.5, True, 'before the step'),
                                          _controller(2.0, True, message)]))
    assert health.problems == [
        f'the controller had a stale measurement during the run ({message})']


def test_a_stale_controller_outside_the_window_is_not_judged():
    """Before the step (the loop at rest) and after the end, staleness is not a problem."""
    health = _assess(_records(controller=[_controller(0.9, True, 'early'),
                                          _controller(3.1, True, 'late')]))
    assert health.healthy, health.problems


def test_a_slip_after_the_step_is_a_problem():
    """Two slips (8 frames) after the step are reported; the one before it is not."""
    plant = [_plant(0.5, slips='1', slipped='4'), _plant(3.2, slips='3', slipped='12')]
    health = _assess(_records(plant))
    assert health.window['slips'] == 2 and health.window['slipped_frames'] == 8
    assert len(health.problems) == 1
    assert 'slipped 2 time(s) after the step (8 frames)' in health.problems[0]


def test_a_plant_fault_and_no_plant_status_are_problems():
    """A fault at the end names it; a run without any plant status says so."""
    fault = _plant(3.2, level=2, message='fault: state not finite; call reset', mode='fault',
                   fault='state not finite')
    health = _assess(_records([_plant(0.5), fault]))
    assert health.problems == ['plant fault: state not finite',
                               "plant mode 'fault' at the end (not running)"]
    assert _assess(_records([])).problems == ['no diagnostics from the plant']


def test_latency_definitions_on_synthetic_times():
    """Each latency pairs the events its definition names."""
    stamps = np.arange(0.0, 1.0, 0.01)          # plant frames every 10 ms
    meas = np.array([0.1034, 0.1234])           # measurements
    cmds = np.array([0.1100, 0.1300])           # commands after them
    lat = latencies(stamps, meas, cmds, 0.0, 1.0)
    assert lat['plant_sensor'] == pytest.approx([0.0034, 0.0034])
    assert lat['sensor_command'] == pytest.approx([0.0066, 0.0066])
    # The frame at 0.11 samples the command that arrived at 0.1100 (due at or after it).
    assert lat['command_plant'] == pytest.approx([0.0, 0.0], abs=1e-12)
    assert lat['loop'] == pytest.approx([0.0066, 0.0066])
    late = latencies(stamps, meas, cmds + 0.0005, 0.0, 1.0)
    assert late['command_plant'] == pytest.approx([0.0095, 0.0095])
    assert late['loop'] == pytest.approx([0.0166, 0.0166])


def test_input_fed_once_its_age_is_a_number():
    """An input counts as received from the first status with a numeric age."""
    statuses = [_plant(0.5, inflow='n/a'), _plant(1.5, inflow='0.02')]
    assert not input_fed(statuses, 'inflow', before=1.0)
    assert input_fed(statuses, 'inflow', before=2.0)
    assert input_fed(statuses, 'inflow')
    assert not input_fed(statuses, 'outflow')


def test_the_health_module_imports_no_rclpy():
    """The analytics are ROS-free: importing them loads no rclpy."""
    code = ('import sys, dynsim_ros.loop.judging.health, dynsim_ros.runtime.diagnostics; '
            "sys.exit('rclpy' in sys.modules)")
    assert subprocess.run([sys.executable, '-c', code]).returncode == 0
