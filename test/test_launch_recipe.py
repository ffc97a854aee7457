"""
What the launch files start, started for real: an external controller in lockstep.

launch_ros is not installable here, so each entry of
:func:`dynsim_ros.loop.online.launching.launch_nodes` is started as ``ros2 launch``
would start its ``Node``: the executable with ``--ros-args``, the namespace,
the node name, one ``--params-file`` per parameters entry (a dict as a file
of its own) and the remaps.  With ``controller:=external clock:=lockstep``
and the HIL example's controller (plain rclpy), once unpaused as the user
does it, the clock must advance, the setpoint step must come and the pitch
must follow it, with no runner.
"""

import pathlib
import signal
import subprocess
import sys
import time

from conftest import installed, REPO
from dynsim_ros.loop.online.launching import launch_nodes, SETPOINT_NODE
from dynsim_ros.nodes.service_calls import call
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool
import yaml

CONTROLLER = REPO / 'examples' / 'hil' / 'pitch_controller.py'


def _argv(spec, tmp_path):
    """Return the command line that starts one launch_nodes entry, as launch_ros does."""
    argv = [installed(spec['executable']), '--ros-args', '-r', f"__ns:={spec['namespace']}",
            '-r', f"__node:={spec['name']}"]
    for i, entry in enumerate(spec['parameters']):
        if isinstance(entry, dict):
            path = tmp_path / f"{spec['name']}_{i}.yaml"
            path.write_text(yaml.safe_dump({'/**': {'ros__parameters': entry}}))
            entry = path
        argv += ['--params-file', str(entry)]
    for source, target in spec['remappings']:
        argv += ['-r', f'{source}:={target}']
    return argv


@pytest.mark.ros
@pytest.mark.slow
def test_external_controller_in_lockstep_without_the_runner(tmp_path):
    """controller:=external clock:=lockstep: the loop runs on the clock and tracks the step."""
    specs = launch_nodes('aircraft_pitch', controller='external', clock='lockstep')
    commands = [_argv(spec, tmp_path) for spec in specs] + [
        [sys.executable, str(CONTROLLER), '--ros-args', '-r', '__ns:=/aircraft_pitch',
         '-p', 'use_sim_time:=true']]
    logs = [open(tmp_path / f'{i}.log', 'wb') for i in range(len(commands))]
    procs = [subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT)
             for argv, log in zip(commands, logs)]
    context = Context()
    rclpy.init(context=context)
    seen = {'clock': 0.0, 'pitch': []}
    try:
        node = Node('launch_recipe_probe', context=context)
        node.create_subscription(Clock, '/clock', lambda m: seen.update(
            clock=m.clock.sec + m.clock.nanosec * 1e-9), 100)
        # Transient-local, as the lockstep plant publishes: a match made late (on a busy
        # machine) still gets every frame from the first.
        states = node.create_subscription(
            JointState, '/aircraft_pitch/state', lambda m: seen['pitch'].append(
                (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                 m.position[list(m.name).index('pitch')])),
            QoSProfile(depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        # The clock starts paused: unpause it, as the user would, once every subscription
        # of the user's command (the clock's, the plant's, the sensor's, the setpoint
        # source's) has turned volatile: a command sent before would be lost to it.
        pause = node.create_client(SetBool, '/clock/pause')

        def settled():
            infos = node.get_subscriptions_info_by_topic('/aircraft_pitch/command')
            names = {i.node_name for i in infos
                     if i.qos_profile.durability == DurabilityPolicy.VOLATILE}
            return ({'clock', 'aircraft_pitch', 'sensor', SETPOINT_NODE} <= names
                    and all(i.qos_profile.durability == DurabilityPolicy.VOLATILE
                            for i in infos) and pause.service_is_ready()
                    and states.get_publisher_count() > 0)
        deadline = time.monotonic() + 60.0
        while not settled():
            assert time.monotonic() < deadline, 'the loop never connected'
            executor.spin_once(timeout_sec=0.05)
        assert seen['clock'] == 0.0
        assert call(lambda: pause.call_async(SetBool.Request(data=False)),
                    lambda dt: executor.spin_once(timeout_sec=dt), 20.0, 'resume').success
        deadline = time.monotonic() + 90.0
        while seen['clock'] < 9.0 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            assert all(p.poll() is None for p in procs), [
                (c[0], pathlib.Path(log.name).read_text(errors='replace')[-500:])
                for c, p, log in zip(commands, procs, logs) if p.poll() is not None]
        assert seen['clock'] >= 9.0, f"the clock reached only {seen['clock']} s"
    finally:
        for proc in procs:
            proc.send_signal(signal.SIGINT)
        codes = []
        for proc in procs:
            try:
                codes.append(proc.wait(15.0))
            except subprocess.TimeoutExpired:
                proc.kill()
                codes.append(proc.wait())
        for log in logs:
            log.close()
        rclpy.try_shutdown(context=context)
    pitch = dict(seen['pitch'])
    # At rest before the step (5 s after the setpoint node's first tick), then rising
    # toward 0.2 rad: the aircraft loop's rise time is about 1.4 s.
    before = [v for t, v in pitch.items() if t < 5.0]
    after = [v for t, v in pitch.items() if 8.0 <= t <= 9.0]
    assert before and max(abs(v) for v in before) < 1e-3
    assert after and min(after) > 0.15 and max(after) < 0.23
    assert codes == [0] * len(procs), codes
