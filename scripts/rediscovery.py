"""
How long a running node takes to hear a plant restarted in its place.

Starts a tank plant, and in this process a listener of ``/diagnostics``;
then, ``--times`` times, stops the plant (SIGKILL or SIGINT), starts a new
one at once and measures the wall time until the listener has a status of
the new process (its ``frames_run`` counted from 0 again).  Prints each
delay and their range.  Run with the environment of ``scripts/env.sh``.

    python scripts/rediscovery.py --times 12 --signal KILL
"""

import argparse
import os
import pathlib
import signal
import subprocess
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from rclpy.executors import ExternalShutdownException

ROOT = pathlib.Path(__file__).resolve().parent.parent
PLANT = ROOT / 'install' / 'dynsim_ros' / 'lib' / 'dynsim_ros' / 'tank_plant'


def main():
    """Measure and print the delays."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--times', type=int, default=12)
    parser.add_argument('--signal', choices=('KILL', 'INT'), default='KILL')
    parser.add_argument('--run', type=float, default=8.0, help='seconds each plant runs')
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node('rediscovery_listener')
    statuses, lock = [], threading.Lock()

    def on_diag(msg):
        for status in msg.status:
            if status.name == '/tank: plant':
                frames = int(next(kv.value for kv in status.values if kv.key == 'frames_run'))
                with lock:
                    statuses.append((time.monotonic(), frames))
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 100)
    spinner = threading.Thread(target=lambda: _spin(node), daemon=True)
    spinner.start()
    argv = [str(PLANT), '--ros-args', '-p', 'diagnostics_period:=0.2']
    plant = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    delays = []
    try:
        for i in range(args.times):
            time.sleep(args.run)
            plant.send_signal(getattr(signal, f'SIG{args.signal}'))
            plant.wait()
            started = time.monotonic()
            plant = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            limit = 0.9 * args.run / 0.01       # fewer frames than the old plant ran
            delay = None
            while delay is None and time.monotonic() < started + 60.0:
                with lock:
                    delay = next((t - started for t, frames in statuses
                                  if t > started and frames < limit), None)
                time.sleep(0.05)
            delays.append(delay)
            print(f'restart {i + 1}: heard after '
                  + ('more than 60 s' if delay is None else f'{delay:.2f} s'), flush=True)
    finally:
        plant.send_signal(signal.SIGINT)
        plant.wait()
        rclpy.try_shutdown()
        spinner.join(timeout=5.0)
        node.destroy_node()
    heard = [d for d in delays if d is not None]
    print(f'SIG{args.signal}, {len(delays)} restarts: heard after {min(heard):.2f} to '
          f'{max(heard):.2f} s (median {sorted(heard)[len(heard) // 2]:.2f} s); '
          f'{len(delays) - len(heard)} not within 60 s; ROS_DOMAIN_ID '
          f"{os.environ.get('ROS_DOMAIN_ID', '0')}")


def _spin(node):
    try:
        rclpy.spin(node)
    except (ExternalShutdownException, KeyboardInterrupt):
        pass


if __name__ == '__main__':
    main()
