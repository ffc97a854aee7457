#!/usr/bin/env python3
"""
Benchmark the clock: lockstep throughput of a loop, and paced accuracy.

Prints (measured, not asserted):

- lockstep: the aircraft-pitch loop (plant 100 Hz, sensor and controller
  50 Hz, four processes) under ``--clock lockstep``: simulated seconds per
  wall second, and the mean wall time per tick split into its hops as the
  runner's monitor sees them (tick -> plant frame -> measurement ->
  command -> next tick), and the chain frame -> measurement -> command
  -> frame; the same loop with an external controller (the test's
  plain-rclpy PID), whose ticks wait for each delivery to be acknowledged;
- paced: the achieved real-time factor of the clock node at 0.5, 2 and 10,
  from the publication times (source timestamps) of its ticks over a few
  wall seconds.

Run after ``source scripts/env.sh`` with a ``ROS_DOMAIN_ID`` of your own:
``python3 scripts/bench_clock.py [--duration SECONDS] [--paced-seconds S]``.

Side by side with another checkout (built and set up the same way), e.g.
the previous main: ``--compare DIR [--rounds N]`` runs only the lockstep
loops, alternating between DIR and this checkout in one session (each run
in a child process with that checkout's ``scripts/env.sh``), and prints
each run and the ratios of the medians (the machine is shared: compare
ratios of one session, not figures of different sessions).
"""

import argparse
import json
import os
import pathlib
import shlex
import signal
import subprocess
import sys
import time

import numpy as np


def lockstep(duration, external=False):
    """Run the aircraft-pitch loop in lockstep; print its throughput and hops."""
    from dynsim_ros.loop.online import runner as online
    from dynsim_ros.loop.scenario import load_scenario
    scenario = load_scenario('aircraft_pitch', duration=duration)
    extra, what = {}, ''
    if external:
        pid = pathlib.Path(__file__).resolve().parent.parent / 'test' / 'external_pid.py'
        extra = {'controller_command': f'{sys.executable} {pid}'}
        what = ' with the external test controller (test/external_pid.py)'
    trace, health = online.run(scenario, clock='lockstep', **extra)
    print(f'lockstep aircraft_pitch{what}: {health.sim_time:.2f} simulated s in '
          f'{health.wall_time:.2f} wall s = {health.sim_time / health.wall_time:.2f} x real '
          f"time ({'healthy' if health.healthy else 'NOT healthy: ' + '; '.join(health.problems)})")
    hops = trace.extra.get('hops')
    if hops:
        print('  mean wall time per hop [ms]: ' + ', '.join(
            f'{name} {1e3 * value:.3f}' for name, value in hops.items()))


#: What a child process of ``--compare`` runs: one lockstep loop, printed as JSON.
_CHILD = """
import json, pathlib, sys
try:
    from dynsim_ros.loop.online import runner as online
except ImportError:     # a checkout from before loop/ was split into subpackages
    from dynsim_ros.loop import online
from dynsim_ros.loop.scenario import load_scenario
duration, external, pid = float(sys.argv[1]), sys.argv[2] == '1', sys.argv[3]
extra = {'controller_command': f'{sys.executable} {pid}'} if external else {}
trace, health = online.run(load_scenario('aircraft_pitch', duration=duration),
                           clock='lockstep', **extra)
print(json.dumps({'rate': health.sim_time / health.wall_time, 'healthy': health.healthy,
                  'hops': trace.extra.get('hops') or {}, 'module': online.__file__}))
"""


def _child_lockstep(tree, duration, external):
    """Run one lockstep loop of checkout ``tree`` in a child process; return its JSON."""
    pid = pathlib.Path(tree) / 'test' / 'external_pid.py'
    # From a directory without a dynsim_ros package: python -c puts the current one first.
    script = (f'source {shlex.quote(str(pathlib.Path(tree) / "scripts" / "env.sh"))} '
              f'>/dev/null && cd / && exec python3 -c {shlex.quote(_CHILD)} {duration} '
              f'{int(external)} {shlex.quote(str(pid))}')
    out = subprocess.run(['bash', '-c', script], capture_output=True, text=True,
                         env=dict(os.environ), timeout=600)
    lines = [line for line in out.stdout.splitlines() if line.startswith('{')]
    if out.returncode or not lines:
        return {'rate': float('nan'), 'healthy': False,
                'error': (out.stderr.strip().splitlines() or ['no output'])[-1]}
    return json.loads(lines[-1])


def compare(base, duration, rounds):
    """Run the lockstep loops of ``base`` and of this checkout alternately; print ratios."""
    here = pathlib.Path(__file__).resolve().parent.parent
    trees = {'before': pathlib.Path(base).resolve(), 'after': here}
    print(f'side by side: before = {trees["before"]}, after = {here}; {rounds} rounds, '
          f'--duration {duration:g}; load average {os.getloadavg()[0]:.2f}')
    for external in (False, True):
        what = 'external test controller' if external else 'our controller'
        rates = {'before': [], 'after': []}
        for k in range(rounds):
            for name in (('before', 'after') if k % 2 == 0 else ('after', 'before')):
                got = _child_lockstep(trees[name], duration, external)
                rates[name].append(got['rate'])
                hops = ', '.join(f'{h} {1e3 * v:.2f}' for h, v in got.get('hops', {}).items())
                assert got.get('module', str(trees[name])).startswith(str(trees[name])), got
                print(f'  {what}, {name}: {got["rate"]:.2f} x real time'
                      + ('' if got['healthy'] else f' NOT healthy {got.get("error", "")}')
                      + (f' (hops [ms]: {hops})' if hops else ''), flush=True)
        med = {name: float(np.median(r)) for name, r in rates.items()}
        print(f'lockstep aircraft_pitch, {what}: before {med["before"]:.2f} x, after '
              f'{med["after"]:.2f} x real time (medians of {rounds}); after / before = '
              f'{med["after"] / med["before"]:.2f}', flush=True)
    print(f'load average at end {os.getloadavg()[0]:.2f}')


def paced(rate, seconds):
    """Run the clock at ``rate`` for ``seconds``; return the achieved rate."""
    import rclpy
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from dynsim_ros.loop.online.processes import executable
    proc = subprocess.Popen([executable('clock'), '--ros-args', '-p',
                             f'real_time_factor:={rate}'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = Node('bench_clock_listener', context=context)
    ticks = []
    # Each tick at its source timestamp: when the clock published it (no listener lag).
    node.create_subscription(
        Clock, '/clock', lambda m, info: ticks.append(
            (info['source_timestamp'] * 1e-9, m.clock.sec + m.clock.nanosec * 1e-9)), 1000)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        while len(ticks) < 10:
            executor.spin_once(timeout_sec=0.05)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(10)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    wall, sim = np.array(ticks[5:]).T
    return (sim[-1] - sim[0]) / (wall[-1] - wall[0])


def main():
    """Run both benchmarks."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--duration', type=float, default=5.0,
                   help='judged seconds after the step of the lockstep loop (default 5)')
    p.add_argument('--paced-seconds', type=float, default=5.0,
                   help='wall seconds per paced rate (default 5)')
    p.add_argument('--compare', metavar='DIR',
                   help='another checkout: run only the lockstep loops, alternating with it')
    p.add_argument('--rounds', type=int, default=3,
                   help='with --compare: runs of each loop per checkout (default 3)')
    args = p.parse_args()
    if args.compare:
        compare(args.compare, args.duration, args.rounds)
        return
    lockstep(args.duration)
    lockstep(args.duration, external=True)
    for rate in (0.5, 2.0, 10.0):
        achieved = paced(rate, args.paced_seconds)
        print(f'paced real_time_factor {rate:g}: achieved {achieved:.4f} '
              f'({100 * (achieved / rate - 1):+.2f} %)')


if __name__ == '__main__':
    main()
