#!/usr/bin/env python3
"""
Flood one ``std_msgs/msg/Float64`` topic with samples, as fast as asked, from plain rclpy.

Usage::

    python3 scripts/flood.py TOPIC [--rate HZ] [--duration S] [--values V,V,...]
                             [--wait-subscriber S]

The values are published in turn (``nan``, ``inf``, ``-inf`` allowed);
``--rate 0`` publishes as fast as the process can.  The publisher waits up
to ``--wait-subscriber`` seconds for a subscriber, then paces itself in
bursts of 100 messages.  At the end it prints one JSON line:
``{"sent": N, "seconds": T, "rate": N/T, "per_value": {...}}``.
"""

import argparse
import json
import sys
import time

import rclpy
from std_msgs.msg import Float64


def main(argv=None):
    """Publish the flood; return the exit status."""
    p = argparse.ArgumentParser(prog='flood.py', description=__doc__.split('\n')[1])
    p.add_argument('topic')
    p.add_argument('--rate', type=float, default=40000.0, help='messages per second')
    p.add_argument('--duration', type=float, default=10.0, help='seconds')
    p.add_argument('--values', default='nan,inf,-inf,-1,1e308,5e-4',
                   help='comma-separated values published in turn')
    p.add_argument('--wait-subscriber', type=float, default=10.0,
                   help='longest wait for a subscriber [s]')
    args = p.parse_args(argv)
    try:
        values = [float(v) for v in args.values.split(',')]
    except ValueError:
        p.error(f'--values {args.values!r}: comma-separated numbers (nan, inf allowed)')
    rclpy.init(args=[])
    node = rclpy.create_node('flood')
    pub = node.create_publisher(Float64, args.topic, 10)
    end = time.monotonic() + args.wait_subscriber
    while pub.get_subscription_count() == 0 and time.monotonic() < end:
        time.sleep(0.01)
    msgs = [Float64(data=v) for v in values]
    counts = [0] * len(msgs)
    burst = 100
    period = burst / args.rate if args.rate > 0 else 0.0
    start = time.monotonic()
    stop = start + args.duration
    sent = 0
    next_burst = start
    while True:
        now = time.monotonic()
        if now >= stop:
            break
        if now < next_burst:
            time.sleep(min(next_burst - now, 0.001))
            continue
        for _ in range(burst):
            k = sent % len(msgs)
            pub.publish(msgs[k])
            counts[k] += 1
            sent += 1
        next_burst += period
    seconds = time.monotonic() - start
    print(json.dumps({'sent': sent, 'seconds': seconds, 'rate': sent / seconds,
                      'per_value': {repr(v): c for v, c in zip(values, counts)}}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
