"""
Reliability: a command flood of >= 30 000 messages per second for 10 s on a real-time plant.

Two plain rclpy publishers (``scripts/flood.py``, separate processes) send
NaN, +inf, -inf, an out-of-range -1 and 1e308 and one valid inflow ``V`` in
turn to the tank plant's ``inflow``.  The plant (the installed executable,
real clock, linear tank with ``zoh``, a catch-up budget of 1 s for the
loaded shared machine) must keep real time (no slip, no missing frame),
count every sample it took (accepted + rejected), refuse every bad one
(its share of what arrived is the flood's 5/6, whatever DDS dropped on
the way: dropping does not look at values), and its level must
follow ``V`` exactly: every frame satisfies
``H(n+1) = e^(-h/tau) H(n) + R (1 - e^(-h/tau)) F`` with ``F`` 0 (before the
first valid sample) or ``V``.  The achieved rate is printed.
"""

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time

from conftest import installed
from diagnostic_msgs.msg import DiagnosticArray
import pytest
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from sensor_msgs.msg import JointState

pytestmark = [pytest.mark.ros, pytest.mark.slow]

FLOOD = os.path.join(os.path.dirname(__file__), os.pardir, 'scripts', 'flood.py')
AREA, RESISTANCE, LEVEL0, H = 0.01, 400.0, 0.1, 0.01
VALID = 5e-4
VALUES = 'nan,inf,-inf,-1,1e308,' + repr(VALID)
RATE, SECONDS, PUBLISHERS = 20000.0, 10.0, 2
#: Catch-up budget [frames]: 1 s, as in the kill tests.  With the default 10 (0.1 s) the
#: flood ran without a slip at load 8 but slipped 9 times at load 14 (three busy
#: processes on two shared cores).
CATCH_UP = 100


def test_flood_of_mixed_samples_keeps_real_time_and_the_valid_state():
    """>= 30 000 msg/s for 10 s: 0 slips, 0 missing frames, every sample counted, exact state."""
    plant = subprocess.Popen(
        [installed('tank_plant'), '--ros-args', '-r', '__ns:=/flood', '-p', f'area:={AREA}',
         '-p', f'resistance:={RESISTANCE}', '-p', f'initial_level:={LEVEL0}',
         '-p', 'integrator:=zoh', '-p', f'step_size:={H}', '-p', 'diagnostics_period:=0.5',
         '-p', f'max_catch_up_frames:={CATCH_UP}'],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    context = rclpy.Context()
    rclpy.init(context=context)
    probe = rclpy.create_node('flood_probe', context=context)
    states, statuses, lock = [], [], threading.Lock()

    def on_state(msg):
        with lock:
            states.append((msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec,
                           msg.position[0]))

    def on_diag(msg):
        with lock:
            statuses.extend({kv.key: kv.value for kv in s.values} for s in msg.status
                            if s.name == '/flood/tank: plant')
    probe.create_subscription(JointState, '/flood/state', on_state, 1000)
    probe.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 100)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)

    def spin():
        try:
            executor.spin()
        except ExternalShutdownException:
            pass
    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    floods = []
    try:
        end = time.monotonic() + 30.0
        while time.monotonic() < end and not (states and statuses):
            time.sleep(0.05)
        assert states and statuses, 'the plant did not start'
        before = dict(statuses[-1])
        floods = [subprocess.Popen([sys.executable, FLOOD, '/flood/inflow', '--rate',
                                    str(RATE), '--duration', str(SECONDS), '--values', VALUES],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                  for _ in range(PUBLISHERS)]
        reports = []
        for f in floods:
            out, err = f.communicate(timeout=SECONDS + 60)
            assert f.returncode == 0, err
            reports.append(json.loads(out.strip().splitlines()[-1]))
        with lock:
            count = len(statuses)
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and len(statuses) < count + 2:
            time.sleep(0.05)
        after = dict(statuses[-1])
    finally:
        for f in floods:
            if f.poll() is None:
                f.kill()
        plant.send_signal(signal.SIGINT)
        try:
            plant.wait(timeout=10)
        except subprocess.TimeoutExpired:
            plant.kill()
        executor.shutdown(timeout_sec=2.0)
        probe.destroy_node()
        rclpy.try_shutdown(context=context)
    sent = sum(r['sent'] for r in reports)
    rate = sum(r['rate'] for r in reports)
    rejected = int(after['input_rejected.inflow']) - int(before['input_rejected.inflow'])
    accepted = int(after['input_accepted.inflow']) - int(before['input_accepted.inflow'])
    print(f'\nflood: {sent} messages sent at {rate:.0f} msg/s by {PUBLISHERS} publishers; '
          f'the plant took {accepted + rejected} ({accepted} accepted, {rejected} rejected); '
          f"slips {before['slips']} -> {after['slips']}, frames {before['frames_run']} -> "
          f"{after['frames_run']}, lateness max {after['lateness_max']} s")
    assert rate >= 30000.0, f'the publishers reached only {rate:.0f} msg/s'
    assert after['slips'] == before['slips'] and after['fault'] == ''
    stamps = [s for s, _ in states]
    assert all(b - a == round(H * 1e9) for a, b in zip(stamps, stamps[1:])), 'missing frames'
    # What arrived is the flood's mix: 5 bad for 1 good (within the DDS queue's randomness).
    taken = accepted + rejected
    assert taken > 0.01 * sent
    assert rejected / taken == pytest.approx(5 / 6, abs=0.05)
    decay = math.exp(-H / (AREA * RESISTANCE))
    levels = [v for _, v in states]
    inflows = [(b - decay * a) / (RESISTANCE * (1 - decay)) for a, b in zip(levels, levels[1:])]
    first_valid = next(i for i, f in enumerate(inflows) if abs(f - VALID) < 1e-9)
    assert all(abs(f) < 1e-9 for f in inflows[:first_valid])
    assert all(abs(f - VALID) < 1e-9 for f in inflows[first_valid:])
