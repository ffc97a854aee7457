"""
A measurement that goes stale mid-run in a namespaced scenario makes the run unhealthy.

The ``tank`` scenario runs in ``/tank``; its controller's ``measurement_timeout``
is 0.5 s.  Shortly after the step the sensor process is stopped (SIGSTOP) for
2.5 s, longer than that timeout and than two of the controller's 1 s status
periods, then continued: the controller reports the stale measurement on
``/diagnostics`` under ``/tank/controller: controller`` and the loop must say so.
"""

import os
import pathlib
import signal
import threading
import time

from conftest import catch_up_file
from dynsim_ros.loop.online import runner as online
from dynsim_ros.loop.scenario import load_scenario
import numpy as np
import pytest

#: How long the sensor is stopped [s], and how long after the step that starts [s].
PAUSE, AFTER_STEP = 2.5, 0.3


def _child(name):
    """Return the pid of this process's child running the console script ``name``."""
    for entry in pathlib.Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            ppid = int((entry / 'stat').read_text().rsplit(')', 1)[1].split()[1])
            argv = (entry / 'cmdline').read_bytes().split(b'\0')[:2]
        except (OSError, ValueError, IndexError):
            continue
        if ppid == os.getpid() and any(os.path.basename(a.decode()) == name for a in argv):
            return int(entry.name)
    return None


@pytest.mark.ros
@pytest.mark.slow
def test_a_stale_measurement_in_a_namespaced_scenario_is_reported(tmp_path):
    """SIGSTOP the sensor past measurement_timeout: the run is unhealthy and says why."""
    scenario = load_scenario('tank', duration=4.0,
                             params_files=(catch_up_file(tmp_path, '/tank/tank'),))
    assert scenario.namespace == '/tank'
    paused = {}

    def pause_sensor():
        """Stop the sensor for PAUSE seconds, then let it go on."""
        time.sleep(AFTER_STEP)
        pid = _child('sensor')
        if pid is None:
            return
        os.kill(pid, signal.SIGSTOP)
        paused['pid'] = pid
        try:
            time.sleep(PAUSE)
        finally:
            os.kill(pid, signal.SIGCONT)

    thread = threading.Thread(target=pause_sensor, daemon=True)

    def log(text):
        """Start the pause once the step has been seen."""
        if text.startswith('step at'):
            thread.start()

    trace, health = online.run(scenario, log=log)
    thread.join(timeout=PAUSE + 5.0)
    assert paused, 'the sensor process was not found'
    # The measurement really went stale: a gap of about PAUSE seconds after the step.
    t_step = trace.step_time(scenario.step)
    t = trace.measurement.between(t_step, t_step + scenario.duration).t
    assert np.max(np.diff(t)) > PAUSE - 0.5
    assert not health.healthy
    stale = [p for p in health.problems if 'controller had a stale measurement' in p]
    assert stale, health.problems
    assert 'measurement stale' in stale[0] and 'failsafe_command' in stale[0], stale
    # Nothing else went wrong: every node exited 0 and the plant did not fault.
    assert all(code == 0 for code in health.exit_codes.values()), health.exit_codes
    assert not [p for p in health.problems if p.startswith('plant')], health.problems
