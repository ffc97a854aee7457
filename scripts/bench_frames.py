#!/usr/bin/env python3
"""
CPU per frame of tank plants sharing one process (one events executor), as ``plant_host`` runs them.

Prints the process's CPU time [us] per frame run over ``--seconds`` (after a
warm-up) of ``--plants`` tank plants at 100 Hz, and how many ``state``
subscriptions were matched (start ``--state-reader`` in another shell, or
let this script start one in a child process with ``--with-reader``): CPU
time, so the figure holds better on a loaded machine than a slip count.

Run after ``source scripts/env.sh`` with a ``ROS_DOMAIN_ID`` of your own:
``python3 scripts/bench_frames.py [--plants N] [--seconds S] [--with-reader]``;
side by side with another checkout: run it with each checkout's env, alternating.
"""

import argparse
import json
import subprocess
import sys
import time


def reader(plants):
    """Subscribe every plant's ``state`` until interrupted."""
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = Node('bench_frames_reader')
    subs = [node.create_subscription(JointState, f'/frames{i}/state', lambda m: None, 10)
            for i in range(plants)]
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    return len(subs)


def measure(plants, seconds):
    """Return ``{us_per_frame, frames, state_subscribers}`` of ``plants`` tank plants."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from dynsim_ros.nodes.plant_node import PlantNode
    rclpy.init(args=['bench_frames', '--ros-args', '--log-level', 'error'])
    nodes = [PlantNode('tank', namespace=f'/frames{i}') for i in range(plants)]
    executor = EventsExecutor()
    for node in nodes:
        executor.add_node(node)

    def spin(duration):
        end = time.monotonic() + duration
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    spin(3.0)
    frames, cpu = sum(n.frame for n in nodes), time.process_time()
    spin(seconds)
    frames, cpu = sum(n.frame for n in nodes) - frames, time.process_time() - cpu
    readers = sum(n._state_pub.get_subscription_count() for n in nodes)
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown()
    return {'us_per_frame': round(1e6 * cpu / frames, 1), 'frames': frames,
            'state_subscribers': readers}


def main():
    """Run the measurement (or the reader)."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--plants', type=int, default=20)
    p.add_argument('--seconds', type=float, default=10.0)
    p.add_argument('--with-reader', action='store_true',
                   help="subscribe every plant's state from a child process")
    p.add_argument('--state-reader', action='store_true', help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.state_reader:
        return reader(args.plants) and 0
    child = None
    if args.with_reader:
        child = subprocess.Popen([sys.executable, __file__, '--state-reader',
                                  '--plants', str(args.plants)])
    try:
        print(json.dumps(measure(args.plants, args.seconds)))
    finally:
        if child is not None:
            child.terminate()
            child.wait(10)
    return 0


if __name__ == '__main__':
    sys.exit(main())
