"""
Hardware-in-the-loop style test written the ROS 2 way: launch_testing.

``generate_test_description`` includes the package's own
``aircraft_pitch.launch.py`` with ``controller:=external clock:=lockstep``
(the plant, the attitude sensor, the setpoint node and a paused lockstep
clock) and starts our controller, ``pitch_controller.py`` (plain rclpy), with
``use_sim_time:=true``.  The active test waits for the graph to connect,
unpauses the clock (``/clock/pause``), records the pitch from the plant's
``state`` until SPAN seconds of simulated time have run, and judges the step
against the requirements of ``config/scenario_aircraft_pitch.yaml`` with
``dynsim_ros.loop.judging.evaluation``.  After the launch is shut down,
``assertExitCodes`` checks that every process ended with 0.

Run it with ``launch_test examples/hil/test_pitch_launch.py`` or
``python -m pytest examples/hil/test_pitch_launch.py`` (doc/hil.md).
"""

import os
import pathlib
import sys
import time
import unittest

from ament_index_python.packages import get_package_share_directory
from dynsim_ros.loop.judging.evaluation import evaluate
from dynsim_ros.loop.judging.traces import Series, Trace
from dynsim_ros.loop.online.runner import EXTERNAL_SETTLE_TIME
from dynsim_ros.loop.scenario import load
import launch
from launch.actions import ExecuteProcess, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
import launch_testing
import launch_testing.actions
import launch_testing.asserts
import pytest
import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool

CONTROLLER = pathlib.Path(__file__).resolve().parent / 'pitch_controller.py'
SCENARIO = load('aircraft_pitch')
NAMESPACE = SCENARIO.namespace
#: Simulated time to run [s]: the setpoint step (5 s in), the judged window after it
#: (the scenario's duration, 15 s) and one second to spare.
SPAN = SCENARIO.step.time + SCENARIO.duration + 1.0
#: Wall-time limits [s]: for the graph to connect, and for SPAN to run (lockstep with an
#: external controller runs at about 2 x real time, slower on a loaded machine).
CONNECT_TIMEOUT = 120.0
RUN_TIMEOUT = 240.0


@pytest.mark.launch_test
def generate_test_description():
    """Include the scenario's launch file and start our controller beside it."""
    share = get_package_share_directory('dynsim_ros')
    scenario = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(os.path.join(share, 'launch', 'aircraft_pitch.launch.py')),
        launch_arguments={'controller': 'external', 'clock': 'lockstep'}.items())
    controller = ExecuteProcess(
        cmd=[sys.executable, str(CONTROLLER), '--ros-args', '-r', f'__ns:={NAMESPACE}',
             '-p', 'use_sim_time:=true'],
        name='pitch_controller', output='screen')
    return launch.LaunchDescription([scenario, controller,
                                     launch_testing.actions.ReadyToTest()]), {}


def _seconds(stamp):
    """Return a builtin_interfaces/Time as seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


class TestPitchResponse(unittest.TestCase):
    """Unpause the clock, record the step response, judge it."""

    @classmethod
    def setUpClass(cls):
        """Start rclpy for the test's own node."""
        rclpy.init()

    @classmethod
    def tearDownClass(cls):
        """Stop rclpy."""
        rclpy.try_shutdown()

    def setUp(self):
        """Subscribe what the test records: /clock, the plant state, setpoint, command."""
        self.node = Node('pitch_launch_test')
        self.clock = 0.0
        self.pitch, self.setpoints, self.setpoint_times, self.commands = [], [], [], []
        self.node.create_subscription(
            Clock, '/clock', lambda m: setattr(self, 'clock', _seconds(m.clock)), 100)
        # The plant publishes its state transient-local in lockstep: a late match still
        # gets every frame from the first.
        self.state = self.node.create_subscription(
            JointState, f'{NAMESPACE}/state', self.on_state,
            QoSProfile(depth=5000, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        # The setpoint node announces the instant [s] of each setpoint it delivered.
        self.node.create_subscription(Float64, f'{NAMESPACE}/setpoint',
                                      lambda m: self.setpoints.append(m.data), 5000)
        self.node.create_subscription(Float64, f'{NAMESPACE}/setpoint_delivered',
                                      lambda m: self.setpoint_times.append(m.data), 5000)
        self.node.create_subscription(
            Float64, f'{NAMESPACE}/command',
            lambda m: self.commands.append((self.clock, m.data)), 5000)
        self.pause = self.node.create_client(SetBool, '/clock/pause')

    def tearDown(self):
        """Destroy the test's node."""
        self.node.destroy_node()

    def on_state(self, msg):
        """Keep (stamp, pitch) of every plant frame."""
        output = SCENARIO.controlled_output
        self.pitch.append((_seconds(msg.header.stamp), msg.position[list(msg.name).index(output)]))

    def spin_until(self, done, timeout, what):
        """Spin the test's node until ``done()``; fail naming ``what`` after ``timeout``."""
        deadline = time.monotonic() + timeout
        while not done():
            self.assertLess(time.monotonic(), deadline, f'timed out waiting for {what}')
            rclpy.spin_once(self.node, timeout_sec=0.05)

    def connected(self):
        """Return whether the loop is wired up and every command subscription is volatile."""
        subs = self.node.get_subscriptions_info_by_topic(f'{NAMESPACE}/command')
        pubs = self.node.get_publishers_info_by_topic(f'{NAMESPACE}/command')
        return (any(p.node_name == 'pitch_controller' for p in pubs)
                and {'clock', SCENARIO.plant, 'sensor', 'setpoint'}
                <= {s.node_name for s in subs}
                and all(s.qos_profile.durability == DurabilityPolicy.VOLATILE for s in subs)
                and self.state.get_publisher_count() > 0 and self.pause.service_is_ready())

    def test_pitch_step_meets_the_scenario_requirements(self, proc_output):
        """Unpause, run SPAN s of simulated time, judge the recorded pitch step."""
        # The clock starts paused (lockstep with an external controller): unpause once
        # our controller is in the graph and the lockstep subscriptions of its command
        # have turned volatile, plus a moment for the matches the graph cannot show.
        self.spin_until(self.connected, CONNECT_TIMEOUT, 'the loop to connect')
        settle = time.monotonic() + EXTERNAL_SETTLE_TIME
        self.spin_until(lambda: time.monotonic() > settle, 2 * EXTERNAL_SETTLE_TIME, 'settle')
        self.assertEqual(self.pitch, [], 'the plant ran before the clock was unpaused')
        future = self.pause.call_async(SetBool.Request(data=False))
        self.spin_until(future.done, CONNECT_TIMEOUT, '/clock/pause')
        self.assertTrue(future.result().success)
        self.spin_until(lambda: self.pitch and self.pitch[-1][0] >= SPAN, RUN_TIMEOUT,
                        f'{SPAN:g} s of simulated time')
        count = min(len(self.setpoints), len(self.setpoint_times))
        trace = Trace('online', output=Series.of(self.pitch),
                      setpoint=Series.of(zip(self.setpoint_times[:count],
                                             self.setpoints[:count])),
                      measurement=Series.of([]), command=Series.of(self.commands))
        result = evaluate(SCENARIO, trace)
        report = '; '.join(f'{v.text}: {v.value:.4g} {v.unit} '
                           f"{'ok' if v.passed else 'FAILED'}" for v in result.verdicts)
        print(f'aircraft_pitch step at {result.step_time:.2f} s: {report}')
        self.assertEqual({v.key for v in result.verdicts}, set(SCENARIO.spec))
        self.assertTrue(result.passed, report)
        limit = SCENARIO.params['plant']['elevator_limit']
        self.assertLessEqual(max(abs(u) for _, u in self.commands), limit)


@launch_testing.post_shutdown_test()
class TestShutdown(unittest.TestCase):
    """Every process of the launch ended cleanly."""

    def test_exit_codes(self, proc_info):
        """Exit code 0 for each: the plant, sensor, setpoint, clock and our controller."""
        launch_testing.asserts.assertExitCodes(proc_info)
