"""
The plant in real time: 100 Hz frames locked to the clock, slips, pause without burst.

``tank_plant`` runs as a subprocess on the system clock.  What is timed
comes from the plant (its frame stamps and diagnostics), not from when the
test's executor got to a message; the real-time factor is held to the
product's own rule (``RTF_TOLERANCE``, 5 %), and the test waits for events
with deadlines rather than sleeping, so the checks hold on a loaded machine.
"""

import os
import signal
import subprocess
import time

from conftest import installed
from diagnostic_msgs.msg import DiagnosticArray
from dynsim_ros.nodes.service_calls import call
from dynsim_ros.runtime.plant_health import RTF_TOLERANCE
from plant_harness import spin_for, spin_until, stamp_ns
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

pytestmark = [pytest.mark.ros, pytest.mark.slow]

H_NS = 10_000_000


@pytest.fixture(scope='module', autouse=True)
def ros():
    """Initialise rclpy for this module."""
    rclpy.init()
    yield
    rclpy.shutdown()


class Listener:
    """Collect the plant's states and diagnostics."""

    def __init__(self, ns):
        self.node = Node('realtime_listener')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.states, self.diagnostics = [], []
        self.subs = [
            self.node.create_subscription(JointState, f'{ns}/state', self._on_state, 100),
            self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                          self._on_diagnostics, 10)]
        self.pause = self.node.create_client(SetBool, f'{ns}/pause')
        self.fqn = f'{ns}/tank'

    def _on_state(self, msg):
        """Keep a state."""
        self.states.append(msg)

    def _on_diagnostics(self, msg):
        """Keep the plant's diagnostics as dicts."""
        for status in msg.status:
            if status.name == f'{self.fqn}: plant':
                values = {kv.key: kv.value for kv in status.values}
                self.diagnostics.append((status.level, status.message, values))

    def spin_for(self, seconds):
        """Spin for ``seconds`` of wall time."""
        spin_for(self.executor, seconds, step=0.005)

    def spin_until(self, condition, timeout=15.0, what='condition'):
        """Spin until ``condition()``; fail after ``timeout`` s."""
        spin_until(self.executor, condition, timeout, what, step=0.005)

    def close(self):
        """Destroy the node."""
        self.executor.shutdown(timeout_sec=0.0)
        self.node.destroy_node()


@pytest.fixture
def plant(request):
    """
    Start tank_plant at 100 Hz in /rt; yield ``(process, listener)``.

    ``max_catch_up_frames`` is the indirect parameter, default 100: a loaded
    machine's stalls of up to 1 s are caught up, not slipped.
    """
    catch_up = getattr(request, 'param', 100)
    proc = subprocess.Popen(
        [installed('tank_plant'), '--ros-args', '-r', '__ns:=/rt', '-p', 'step_size:=0.01',
         '-p', f'max_catch_up_frames:={catch_up}'],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    listener = Listener('/rt')
    try:
        listener.spin_until(lambda: len(listener.states) > 20 or proc.poll() is not None,
                            what='the plant to run')
        assert proc.poll() is None
        yield proc, listener
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.communicate()
        listener.close()


def _latest_stamp(listener):
    """Return the newest state stamp received [s]."""
    return stamp_ns(listener.states[-1].header.stamp) * 1e-9


def test_frames_locked_to_the_clock(plant):
    """Evenly stamped, gap-free, keeping pace with the system clock, RTF 1 within 5 %."""
    _, listener = plant
    first = len(listener.states)
    start = time.time()
    listener.spin_until(lambda: _latest_stamp(listener) >= start + 4.0, timeout=20.0,
                        what='4 s of frames')
    end = time.time()
    states = listener.states[first:]
    stamps = [stamp_ns(m.header.stamp) for m in states]
    gaps = sorted({b - a for a, b in zip(stamps, stamps[1:])})
    assert gaps == [H_NS], f'stamp spacing not exactly 10 ms: {gaps[:5]} ... {gaps[-5:]}'
    # Gap-free, so the frames run are the stamp span / 10 ms.  The stamps follow the
    # system clock: none is in the future, and the newest one keeps within 2 s of now
    # (a bound for a loaded machine, where this listener itself may lag a second; a plant
    # that fell behind by more would have slipped, a gap above).
    assert stamps[-1] * 1e-9 <= end
    assert stamps[-1] * 1e-9 >= end - 2.0
    assert stamps[0] * 1e-9 <= start + 0.5
    listener.spin_until(lambda: len(listener.diagnostics) >= 3, what='diagnostics')
    level, message, values = listener.diagnostics[-1]
    rtf = float(values['real_time_factor'])
    assert abs(rtf - 1.0) <= RTF_TOLERANCE, (rtf, message)
    assert values['slips'] == '0' and values['mode'] == 'running'
    assert float(values['lateness_p50']) < 0.01
    assert int(values['frames_run']) > 250


@pytest.mark.parametrize('plant', [10], indirect=True)
def test_stall_slips_instead_of_bursting(plant):
    """A 0.6 s stall (SIGSTOP) with max_catch_up_frames 10: a slip, no 60-frame burst."""
    proc, listener = plant
    listener.spin_until(lambda: len(listener.diagnostics) >= 1, what='diagnostics')
    slipped_before = int(listener.diagnostics[-1][2]['slipped_frames'])
    before = len(listener.states)
    stall = time.time()
    os.kill(proc.pid, signal.SIGSTOP)
    time.sleep(0.6)  # the stall itself, not a wait for anything
    stalled = time.time()
    os.kill(proc.pid, signal.SIGCONT)
    listener.spin_until(lambda: _latest_stamp(listener) >= stalled + 1.0, what='frames again')
    stamps = [stamp_ns(m.header.stamp) for m in listener.states[before - 1:]]
    jumps = [b - a for a, b in zip(stamps, stamps[1:]) if b - a != H_NS]
    # The stall shows as one jump of whole frames (the grid keeps its phase);
    # a loaded machine may add small slips of its own.
    assert jumps and all(j % H_NS == 0 for j in jumps), jumps
    assert max(jumps) >= 0.4e9, jumps
    # No burst: a full catch-up would stamp some 40 frames inside the stall.
    inside = [s for s in stamps if stall + 0.05 < s * 1e-9 < stalled - 0.15]
    assert len(inside) <= 2, len(inside)
    listener.spin_until(
        lambda: int(listener.diagnostics[-1][2]['slipped_frames']) > slipped_before,
        what='the slip in diagnostics')
    values = listener.diagnostics[-1][2]
    assert int(values['slipped_frames']) - slipped_before >= 40
    warned = [(level, message) for level, message, v in listener.diagnostics
              if 'slipped' in message]
    assert warned and all(level == b'\x01' for level, _ in warned), warned


def test_pause_resume_without_burst(plant):
    """Paused 0.7 s: no frame stamped in the pause; resumed: frames from now on, no burst."""
    _, listener = plant
    listener.spin_until(listener.pause.service_is_ready, what='the pause service')
    call(lambda: listener.pause.call_async(SetBool.Request(data=True)),
         lambda dt: listener.executor.spin_once(timeout_sec=dt), 20.0, 'pause')
    paused_at = time.time()  # the plant has paused by now
    listener.spin_for(0.7)  # the pause itself, not a wait for anything
    resumed = time.time()
    call(lambda: listener.pause.call_async(SetBool.Request(data=False)),
         lambda dt: listener.executor.spin_once(timeout_sec=dt), 20.0, 'resume')
    listener.spin_until(lambda: _latest_stamp(listener) >= resumed + 0.3, what='0.3 s of frames')
    stamps = [stamp_ns(m.header.stamp) for m in listener.states]
    # No frame is stamped inside the pause: a catch-up burst would stamp the
    # 70 frames that were due in it.
    assert not [s for s in stamps if paused_at < s * 1e-9 < resumed], 'frames in the pause'
    after = [s for s in stamps if s * 1e-9 >= resumed]
    # Resumed at once (within 0.5 s of the request on a loaded machine, where a burst
    # would start at the pause) and evenly from there.
    assert after[0] * 1e-9 - resumed < 0.5
    assert all(b - a == H_NS for a, b in zip(after, after[1:]))
