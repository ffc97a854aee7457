"""
Reliability: a node of the tank loop killed with SIGKILL mid-run and restarted.

Real processes (the installed executables, as ``loop`` starts them) and real
DDS.  The tank scenario's own settings are the references: the plant's
``input_timeout`` is 0.5 s with failsafe inflow 0, the controller's
``measurement_timeout`` 0.5 s, diagnostics every 0.5 s.  The setpoint step
comes 1 s after the controller starts (an extra params file), so that a
restarted controller brings the level back to 0.2 m within seconds, and the
plant may catch up 100 frames (1 s) before it slips: the start of a new
Python process stalls the others of a loaded 2-core machine for up to some
0.3 s, more than the default budget of 10 frames.  The bounds on time are
loose.
"""

import time

import pytest
from reliability_harness import Rig

pytestmark = [pytest.mark.ros, pytest.mark.slow]

INPUT_TIMEOUT = 0.5            # scenario_tank.yaml, plant
DIAG_PERIOD = 0.5              # scenario_tank.yaml, plant
SETPOINT = 0.2
STEP_NS = 10_000_000           # the plant's 0.01 s frame
#: Catch-up budget of the plant [frames]: a node start-up stalls the other processes of a
#: loaded 2-core machine for up to ~0.3 s, more than the default 10 frames (0.1 s).
CATCH_UP = 100


@pytest.fixture
def rig(tmp_path):
    """Yield the running tank loop (plant, sensor, controller) with an early step."""
    early = tmp_path / 'early_step.yaml'
    early.write_text('/**/controller:\n  ros__parameters:\n'
                     "    setpoint_profile: 'step:0.0,0.2,1.0'\n"
                     '/**/tank:\n  ros__parameters:\n'
                     f'    max_catch_up_frames: {CATCH_UP}\n')
    r = Rig('tank', [str(early)])
    try:
        for role in ('plant', 'sensor', 'controller'):
            r.start(role)
        r.wait(lambda: any(v > 0.1 for v in r.values_since(0)), 30.0,
               'the level to rise after the step')
        r.wait(lambda: r.status_since('plant', 0), 10.0, 'a plant status')
        yield r
    finally:
        r.close()


def _status(rig, role, t, test):
    """Return the first status of ``role`` after ``t`` for which ``test`` holds, or None."""
    return next((s for s in rig.status_since(role, t) if test(s)), None)


def _arrival(rig, role, t, test):
    """Return when the first status of ``role`` after ``t`` passing ``test`` arrived."""
    name = rig.status_name(role)
    with rig.lock:
        return next(at for at, (n, *rest) in rig.statuses if at > t and n == name
                    and test(tuple(rest)))


def _slips(rig):
    """Return the plant's slip count in its next diagnostics (slips at start-up count too)."""
    t = time.monotonic()
    rig.wait(lambda: rig.status_since('plant', t), 10.0, 'a plant status')
    status = rig.status_since('plant', t)[0]
    assert status[2]['fault'] == '', status
    return int(status[2]['slips'])


def _recovers(rig, t):
    """Wait until the level is back within 10 % of the setpoint after ``t``."""
    rig.wait(lambda: any(abs(v - SETPOINT) < 0.1 * SETPOINT for v in rig.values_since(t)),
             20.0, 'the level to return to the setpoint')


def test_controller_killed_plant_failsafe_no_frame_lost_loop_recovers(rig):
    """SIGKILL the controller: stale WARN naming inflow in time, no lost frame, recovery."""
    slips_before = _slips(rig)
    killed = time.monotonic()
    rig.kill('controller')
    rig.wait(lambda: _status(rig, 'plant', killed, lambda s: s[0] == 1
                             and "input 'inflow' stale" in s[1]), 10.0, 'the stale WARN')
    stale = _status(rig, 'plant', killed, lambda s: "input 'inflow' stale" in s[1])
    first = next(s for s in rig.status_since('plant', killed))
    assert stale[2]['input_stale.inflow'] == 'true'
    # Stale within input_timeout: the first status later than that must say so.
    rig.wait(lambda: rig.status_since('plant', killed + INPUT_TIMEOUT + DIAG_PERIOD), 10.0,
             'a plant status after input_timeout')
    late = rig.status_since('plant', killed + INPUT_TIMEOUT + DIAG_PERIOD)
    assert "input 'inflow' stale" in late[0][1], (first, late[:1])
    warned = _arrival(rig, 'plant', killed, lambda s: "input 'inflow' stale" in s[1])
    restarted = time.monotonic()
    rig.start('controller')
    rig.wait(lambda: _status(rig, 'plant', restarted, lambda s: s[0] == 0
                             and s[2]['input_stale.inflow'] == 'false'), 20.0,
             'the plant to take commands again')
    _recovers(rig, restarted + 1.0)
    print(f'\ncontroller killed: stale WARN after {warned - killed:.2f} s; level back within '
          f'10 % {time.monotonic() - restarted:.2f} s after the restart')
    assert (_slips(rig), rig.frame_gaps(STEP_NS)) == (slips_before, [])


def test_sensor_killed_controller_goes_stale_loop_recovers(rig):
    """SIGKILL the sensor: the controller's measurement goes stale; restart, and it recovers."""
    slips_before = _slips(rig)
    killed = time.monotonic()
    rig.kill('sensor')
    rig.wait(lambda: _status(rig, 'controller', killed, lambda s: s[2].get('stale') == 'true'),
             10.0, "the controller's stale measurement")
    status = _status(rig, 'controller', killed, lambda s: s[2].get('stale') == 'true')
    assert status[0] >= 1 and 'measurement stale' in status[1]
    warned = _arrival(rig, 'controller', killed, lambda s: s[2].get('stale') == 'true')
    restarted = time.monotonic()
    rig.start('sensor')
    rig.wait(lambda: _status(rig, 'controller', restarted + 1.0,
                             lambda s: s[2].get('stale') == 'false'), 20.0,
             'the controller to have measurements again')
    _recovers(rig, restarted + 1.0)
    print(f'\nsensor killed: controller stale after {warned - killed:.2f} s; level back '
          f'within 10 % {time.monotonic() - restarted:.2f} s after the restart')
    assert (_slips(rig), rig.frame_gaps(STEP_NS)) == (slips_before, [])


def test_plant_killed_sensor_warns_restarted_plant_runs_the_loop_again(rig):
    """SIGKILL the plant: the sensor's input goes stale (WARN); a new plant starts over."""
    killed = time.monotonic()
    before = rig.frame_gaps(STEP_NS)
    rig.kill('plant')
    rig.wait(lambda: _status(rig, 'sensor', killed + 0.5, lambda s: s[0] == 1
                             and 'stale' in s[1]), 10.0, "the sensor's stale WARN")
    warned = _arrival(rig, 'sensor', killed, lambda s: s[0] == 1 and 'stale' in s[1])
    restarted = time.monotonic()
    rig.start('plant')
    # The new plant starts over, at frame 0 and its initial (empty) level, and the loop
    # fills it again.  The probe may discover the new process only seconds after it
    # started (DDS discovery of a restarted process, BENCHMARKS.md "Reliability"), too late to
    # see the level at 0; so a start from frame 0 is read from the plant's diagnostics: a
    # status that arrived 1 s after the restart (the killed plant's are long in) counts no
    # more frames than the new process can have run since it was started.
    rig.wait(lambda: _status(rig, 'plant', restarted + 1.0, lambda s: True), 45.0,
             'a status of the restarted plant')
    status = _status(rig, 'plant', restarted + 1.0, lambda s: True)
    arrived = _arrival(rig, 'plant', restarted + 1.0, lambda s: True)
    assert int(status[2]['frames_run']) * STEP_NS * 1e-9 <= arrived - restarted, status
    _recovers(rig, restarted)
    print(f'\nplant killed: sensor stale WARN after {warned - killed:.2f} s; level back '
          f'within 10 % {time.monotonic() - restarted:.2f} s after the restart')
    assert before == []
    recovered = time.monotonic()
    rig.wait(lambda: _status(rig, 'sensor', recovered, lambda s: s[0] == 0), 10.0,
             "the sensor's OK status")
