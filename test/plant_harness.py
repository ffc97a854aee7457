"""
In-process test harness for the plant node: a driver node, a test clock, one executor.

The plant node runs in this process with ``use_sim_time``; a driver node
publishes ``/clock`` and the inputs and collects what the plant publishes.
Both nodes spin in one single-threaded executor in the test's own thread,
so a test advances the plant one clock step at a time and waits for its
answer: nothing of ROS is mocked, only the clock is the test's.
"""

import itertools
import math
import time

from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray
from dynsim_ros.nodes.plant_node import PlantNode
from dynsim_ros.nodes.service_calls import call
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

#: First reading of the test clock [ns] (0 means "no clock yet" to a node).
T0 = 1_000_000_000

_ids = itertools.count()


def stamp_ns(stamp):
    """Return a ``builtin_interfaces/Time`` as integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def spin_until(executor, condition, timeout, what='condition', step=0.01):
    """Spin ``executor`` until ``condition()`` holds; fail after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out waiting for {what}')
        executor.spin_once(timeout_sec=step)


def spin_for(executor, seconds, step=0.01):
    """Spin ``executor`` for ``seconds`` of wall time."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=step)


class Harness:
    """
    A plant node under a test-controlled clock, with a driver node.

    Parameters
    ----------
    plant : str
        The plant name.
    params : dict, optional
        Parameter overrides of the plant node.
    sim_time : bool
        Whether the plant follows the test's ``/clock``.
    namespace : str, optional
        The plant node's namespace.

    """

    def __init__(self, plant, params=None, sim_time=True, namespace=None):
        overrides = [Parameter(k, value=list(v) if isinstance(v, tuple) else v)
                     for k, v in (params or {}).items()]
        overrides.append(Parameter('use_sim_time', value=sim_time))
        kwargs = {'namespace': namespace} if namespace else {}
        self.node = PlantNode(plant, parameter_overrides=overrides, **kwargs)
        ns = self.node.get_namespace().rstrip('/')
        self.ns = ns
        self.driver = Node(f'plant_test_driver_{next(_ids)}')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.executor.add_node(self.driver)
        self.clock_pub = self.driver.create_publisher(Clock, '/clock', 10)
        self.states = []
        self.values = {}
        self.diagnostics = []
        self._subs = [
            self.driver.create_subscription(JointState, f'{ns}/state', self.states.append,
                                            1000),
            self.driver.create_subscription(DiagnosticArray, '/diagnostics',
                                            self._on_diagnostics, 10)]
        for name in self.node.value_topics:
            self.values[name] = []
            self._subs.append(self.driver.create_subscription(
                Float64, f'{ns}/{name}', lambda m, n=name: self.values[n].append(m.data), 1000))
        self.input_pubs = {name: self.driver.create_publisher(Float64, f'{ns}/{name}', 10)
                           for name in self.node.input_names}
        self.reset_client = self.driver.create_client(Trigger, f'{ns}/reset')
        self.pause_client = self.driver.create_client(SetBool, f'{ns}/pause')
        self.spin_until(lambda: (
            (not sim_time or self.clock_pub.get_subscription_count() > 0)
            and all(p.get_subscription_count() > 0 for p in self.input_pubs.values())
            and all(s.get_publisher_count() > 0 for s in self._subs)
            and self.reset_client.service_is_ready() and self.pause_client.service_is_ready()),
            what='discovery')

    def _on_diagnostics(self, msg):
        """Keep the plant's own diagnostics."""
        for status in msg.status:
            if status.name == f'{self.node.get_fully_qualified_name()}: plant':
                self.diagnostics.append(status)

    def spin_until(self, condition, timeout=10.0, what='condition'):
        """Spin both nodes until ``condition()`` holds; fail after ``timeout`` s."""
        spin_until(self.executor, condition, timeout, what, step=0.01)

    def spin_for(self, seconds):
        """Spin both nodes for ``seconds`` of wall time."""
        spin_for(self.executor, seconds, step=0.01)

    def set_clock(self, ns):
        """Publish ``/clock`` = ``ns`` and wait until the plant's clock reads it."""
        msg = Clock(clock=TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000))
        self.clock_pub.publish(msg)
        self.spin_until(lambda: self.node.get_clock().now().nanoseconds == ns,
                        what=f'the plant clock to read {ns} ns')
        # Let the wake-up the clock step triggered run.
        for _ in range(3):
            self.executor.spin_once(timeout_sec=0.0)

    def frame(self, ns):
        """Advance the clock to ``ns`` and wait for the state stamped ``ns``."""
        self.set_clock(ns)
        self.spin_until(lambda: any(stamp_ns(m.header.stamp) == ns for m in self.states[-3:]),
                        what=f'the state stamped {ns} ns')

    def received(self, name):
        """Return how many samples of input ``name`` the plant has taken (good or bad)."""
        inputs = self.node.inputs
        return inputs.accepted[name] + inputs.rejected[name]

    def set_input(self, name, value):
        """Publish one input sample and wait until the plant has taken it."""
        before = self.received(name)
        self.input_pubs[name].publish(Float64(data=float(value)))
        self.spin_until(lambda: self.received(name) > before, what=f'input {name} = {value}')

    def call(self, client, request):
        """Call a service of the plant and return the response."""
        return call(lambda: client.call_async(request),
                    lambda dt: self.executor.spin_once(timeout_sec=dt), 10.0, client.srv_name)

    def reset(self):
        """Call the plant's ``reset`` service."""
        return self.call(self.reset_client, Trigger.Request())

    def pause(self, on):
        """Call the plant's ``pause`` service."""
        return self.call(self.pause_client, SetBool.Request(data=on))

    def positions(self):
        """Return the published state vectors, in order."""
        return [list(m.position) for m in self.states]

    def stamps(self):
        """Return the published state stamps [ns], in order."""
        return [stamp_ns(m.header.stamp) for m in self.states]

    def close(self):
        """Destroy both nodes."""
        self.executor.shutdown(timeout_sec=0.0)
        self.node.destroy_node()
        self.driver.destroy_node()


def piecewise(changes, h):
    """Return ``u(t)``: the value last set at or before frame ``floor(t / h)``."""
    def u(t):
        """Return the input at ``t`` [s]."""
        n = math.floor(t / h + 1e-6)
        value = 0.0
        for frame in sorted(changes):
            if frame <= n:
                value = changes[frame]
        return value
    return u


def drive(harness, inputs, h, frames):
    """Run ``frames + 1`` frames under the test clock, changing inputs between frames."""
    h_ns = round(h * 1e9)
    for name, changes in inputs.items():
        if 0 in changes:
            harness.set_input(name, changes[0])
    for k in range(frames + 1):
        harness.frame(T0 + k * h_ns)
        # Past every sample time of frame k (all < 1), then the inputs of frame k + 1.
        harness.set_clock(T0 + k * h_ns + round(0.9 * h_ns))
        for name, changes in inputs.items():
            if k + 1 in changes:
                harness.set_input(name, changes[k + 1])
