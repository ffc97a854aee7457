"""The sensor, controller and signal cores (dynsim_ros/cores), without ROS."""

import math
import subprocess
import sys

from dynsim_ros.cores.base import Cadence
from dynsim_ros.cores.controller import ControllerCore
from dynsim_ros.cores.sensor import SensorCore
from dynsim_ros.cores.signal_source import SignalCore
from dynsim_ros.runtime.diagnostics import ERROR, OK, WARN
import pytest

MS = 1_000_000      # one millisecond [ns]


class Log:
    """A log that keeps what it is told, as ``(level, text)``."""

    def __init__(self):
        self.lines = []

    def info(self, text):
        """Keep an info line."""
        self.lines.append(('info', text))

    def warning(self, text):
        """Keep a warning line."""
        self.lines.append(('warning', text))


def test_the_cores_import_no_rclpy():
    """A fresh interpreter imports all three cores without loading rclpy."""
    code = ('import sys\n'
            'import dynsim_ros.cores.controller, dynsim_ros.cores.sensor\n'
            'import dynsim_ros.cores.signal_source\n'
            "print('rclpy' in sys.modules)\n")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.strip() == 'False', out.stdout + out.stderr


# Controller -------------------------------------------------------------------

def controller(**values):
    """Return a P controller core (kp 2) with the given extra values, and its log."""
    log = Log()
    return ControllerCore({'kp': 2.0, 'failsafe_command': -7.0, **values}, log), log


def test_controller_waits_with_the_failsafe_command_then_controls():
    """Before the first measurement: failsafe_command, a WARN; then kp (r - y)."""
    core, log = controller(initial_setpoint=1.0)
    assert core.sample(0.0, core.age(0)) == -7.0
    assert core.action == 'waiting'
    level, message, _ = core.status(10 * MS, None)
    assert level == WARN and message == 'no measurement yet: publishing failsafe_command -7'
    assert core.measure(0.25, 10 * MS)
    assert core.sample(0.01, core.age(10 * MS)) == pytest.approx(2.0 * (1.0 - 0.25))
    assert core.action == 'control'
    assert ('info', 'measurement received: controlling') in log.lines
    assert core.status(20 * MS, 0.0)[0] == OK


def test_the_failsafe_default_is_the_parameters():
    """Without failsafe_command the core commands the parameter's default (0)."""
    core = ControllerCore({})
    assert core.sample(0.0, None) == 0.0


@pytest.mark.parametrize('stale_action, expected', [('failsafe', -7.0), ('hold', 1.5)])
def test_a_stale_measurement_gets_the_stale_action(stale_action, expected):
    """Older than measurement_timeout: failsafe_command, or the last command held."""
    core, log = controller(measurement_timeout=0.05, stale_action=stale_action,
                           initial_setpoint=1.0)
    core.measure(0.25, 0)
    assert core.sample(0.0, core.age(0)) == pytest.approx(1.5)
    assert not core.stale(core.age(50 * MS))
    assert core.sample(0.06, core.age(60 * MS)) == pytest.approx(expected)
    assert core.action == stale_action
    assert log.lines[-1][0] == 'warning'
    assert log.lines[-1][1].startswith('measurement stale (0.060 s old > measurement_timeout '
                                       '0.05 s)')
    level, message, values = core.status(70 * MS, core.age(70 * MS))
    assert level == ERROR and values['stale'] is True, message
    core.measure(0.5, 70 * MS)
    assert core.sample(0.07, core.age(70 * MS)) == pytest.approx(1.0)
    assert core.action == 'control'


def test_a_non_finite_measurement_is_refused_and_counted():
    """A NaN measurement is not kept: the controller still waits; the count says so."""
    core, _ = controller()
    assert not core.measure(math.nan, 0)
    assert core.measurement is None and core.counts['rejected_measurements'] == 1
    assert not core.take_setpoint(math.inf)
    assert core.counts['rejected_setpoints'] == 1


def test_the_setpoint_is_the_profile_else_the_topic_else_the_initial():
    """setpoint_profile wins; without one the topic's latest, before it initial_setpoint."""
    core, _ = controller(initial_setpoint=3.0)
    assert core.setpoint_at(1.0) == 3.0
    core.take_setpoint(4.0)
    assert core.setpoint_at(1.0) == 4.0
    profiled, _ = controller(setpoint_profile='step:0,2,0.5')
    profiled.take_setpoint(4.0)
    assert (profiled.setpoint_at(0.4), profiled.setpoint_at(0.5)) == (0.0, 2.0)


def test_retuning_changes_the_next_command_and_is_said():
    """A run-time kp change acts on the next sample and is logged."""
    core, log = controller()
    core.measure(-1.0, 0)
    core.change({'kp': 5.0})
    assert core.sample(0.0, 0.0) == pytest.approx(5.0)
    assert ('info', 'retuned: kp=5.0') in log.lines


def test_the_event_trigger_computes_on_measurements_and_waits_on_ticks():
    """With trigger event each measurement computes; before the first, only the ticks do."""
    core, log = controller(trigger='event', sample_time=0.05)
    assert core.event_computes(False, True)          # waiting: the failsafe tick
    assert not core.event_computes(False, False)
    timer, _ = controller(sample_time=0.05)
    assert not timer.arrived(1.0, 0)                 # a timer trigger waits for its tick
    assert core.arrived(1.0, 0)
    assert not core.arrived(math.nan, 1)
    assert not core.event_computes(False, True)      # a measurement is there: no tick
    assert core.watch_due(None) and not core.watch_due(10.0)
    for k in range(1, 8):                            # every 10 ms, not every 50 ms
        assert core.arrived(1.0, 10 * MS * k)
    assert core.intervals.mismatch
    warnings = [text for level, text in log.lines if level == 'warning']
    assert len(warnings) == 1 and 'inputs come every 0.01 s but sample_time is 0.05 s' \
        in warnings[0]
    level, message, values = core.status(0, 0.0)
    assert level == WARN and values['interval_mismatch'] is True, message


# Sensor -----------------------------------------------------------------------

def test_the_sensor_publishes_the_latest_finite_input():
    """No measurement before an input; a NaN input is refused and the old one sampled."""
    core = SensorCore({'gain': 2.0})
    assert core.sample_latest() is None and core.published == 0
    assert core.accept(1.5, 0)
    assert not core.accept(math.nan, MS)
    assert core.sample_latest() == 3.0
    assert (core.received, core.rejected, core.published) == (1, 1, 1)
    assert core.sample_at(None, 0) is None and core.sample_at(math.inf, 0) is None
    assert core.sample_at(0.5, 0) == 1.0 and core.published == 2


def test_the_sensor_counts_no_dropped_sample_as_published():
    """A delay of one sample: the first sample publishes nothing."""
    core = SensorCore({'delay': 0.1})
    assert core.sample_at(1.0, 0) is None
    assert core.sample_at(2.0, 100 * MS) == 1.0
    assert core.published == 1


def test_the_sensor_status_says_stale_and_no_input():
    """No input: WARN; stale after three sample times by default; fresh: OK."""
    core = SensorCore({'sample_time': 0.1})
    level, message, values = core.status(0)
    assert level == WARN and 'no input received yet' in message and values['stale'] is True
    core.accept(1.0, 0)
    assert core.stale_timeout() == pytest.approx(0.3)
    assert core.status(200 * MS)[0] == OK
    level, message, _ = core.status(400 * MS)
    assert level == WARN and message.startswith('input stale'), message
    core.change({'stale_timeout': 1.0}, 0.4)
    assert core.status(500 * MS)[0] == OK


def test_the_event_sensor_checks_its_input_interval():
    """With trigger event, inputs every 50 ms against sample_time 0.1 s are said once."""
    log = Log()
    core = SensorCore({'trigger': 'event'}, log)
    for k in range(8):
        core.accept(1.0, 50 * MS * k)
        assert core.sample_event(50 * MS * k) == 1.0
    assert core.interval_problem().startswith("trigger 'event': inputs come every 0.05 s")
    assert [level for level, _ in log.lines] == ['warning']
    timer = SensorCore({})
    assert timer.sample_at(1.0, 0) == 1.0 and timer.interval_problem() == ''


def test_a_sensor_fault_is_said_and_reported():
    """A fault at run time is logged with its start; clearing it is logged too."""
    log = Log()
    core = SensorCore({}, log)
    core.change({'fault': 'offset', 'fault_offset': 0.5}, 2.0)
    assert core.fault_description() == 'offset 0.5 since t = 2 s'
    assert core.status(0)[1].startswith('sensor fault: offset 0.5 since t = 2 s')
    core.change({'fault': 'none'}, 3.0)
    assert log.lines == [('warning', 'sensor fault: offset 0.5 since t = 2 s'),
                         ('info', "sensor fault 'offset' cleared at t = 3 s")]


# Signal and cadence -----------------------------------------------------------

def test_a_cadence_on_frames_and_on_instants():
    """sample_time 0.05 s on 10 ms frames: every fifth frame; ticks at 50 ms multiples."""
    cadence = Cadence(0.05)
    assert cadence.frames(0.01) == 5
    assert [n for n in range(12) if cadence.due(n, 0.01)] == [0, 5, 10]
    assert cadence.period_ns == 50 * MS
    assert cadence.tick(100 * MS) and not cadence.tick(110 * MS)
    assert Cadence(0.001).frames(0.01) == 1


def test_the_signal_core_gives_the_profile_and_counts():
    """The profile's value at a time since the start; a new profile at run time."""
    core = SignalCore({'profile': 'step:0,2,1.0', 'sample_time': 0.02})
    assert core.status()[1] == 'starting'
    assert (core.at(0.5), core.at(1.0)) == (0.0, 2.0)
    assert core.published == 2 and core.status()[2]['value'] == 2.0
    assert core.cadence.frames(0.01) == 2
    core.change({'profile': 'const:3'})
    assert core.at(0.0) == 3.0
    assert SignalCore({}).at(5.0) == 0.0      # the profile's default, const:0
