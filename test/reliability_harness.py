"""
A scenario's nodes as separate processes plus an in-process probe, for the reliability tests.

The nodes are the installed executables started with the same command
lines as ``loop`` (:func:`dynsim_ros.loop.online.runner.command_line`); the probe
is an rclpy node in the scenario's namespace, spun in a thread of its own,
that records the plant's ``state`` stamps (reliable, 1000 deep, so no frame
is lost in the probe), the command and measurement topics and every
``/diagnostics`` status by name.  Nothing of ROS is mocked.
"""

import os
import signal
import subprocess
import tempfile
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from dynsim_ros.loop.online.processes import command_line
from dynsim_ros.loop.scenario import load_scenario
from dynsim_ros.runtime.diagnostics import status_name
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64


def stamp_ns(stamp):
    """Return a ``builtin_interfaces/Time`` in nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class Rig:
    """
    The nodes of one scenario and a probe.

    Parameters
    ----------
    name : str
        The scenario (its shipped file and namespace).
    params_files : sequence of str
        Extra parameters files for every node.

    """

    def __init__(self, name, params_files=()):
        self.scenario = load_scenario(name, params_files)
        self.launches = {launch.role: launch for launch in self.scenario.nodes()}
        self.logdir = tempfile.mkdtemp(prefix=f'dynsim_reliability_{name}_')
        self.procs = {}
        self.lock = threading.Lock()
        self.stamps = []
        self.commands = []
        self.measurements = []
        self.statuses = []
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.probe = rclpy.create_node('reliability_probe', namespace=self.scenario.namespace,
                                       context=self.context)
        self.probe.create_subscription(JointState, 'state', self._on_state, 1000)
        self.probe.create_subscription(Float64, 'command', lambda m: self._keep(
            self.commands, m.data), 100)
        self.probe.create_subscription(Float64, 'measurement', lambda m: self._keep(
            self.measurements, m.data), 100)
        self.probe.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 100)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.probe)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        """Spin the probe until shutdown."""
        try:
            self.executor.spin()
        except (ExternalShutdownException, KeyboardInterrupt):
            pass

    def _keep(self, where, value):
        """Append ``(monotonic time, value)``."""
        with self.lock:
            where.append((time.monotonic(), value))

    def _on_state(self, msg):
        """Keep each state's stamp and first state value."""
        self._keep(self.stamps, (stamp_ns(msg.header.stamp), msg.position[0]))

    def _on_diag(self, msg):
        """Keep every status as ``(time, name, level, message, values)``."""
        for s in msg.status:
            level = s.level[0] if isinstance(s.level, bytes) else int(s.level)
            self._keep(self.statuses, (s.name, level, s.message,
                                       {kv.key: kv.value for kv in s.values}))

    def fqn(self, role):
        """Return the fully qualified name of a node of the scenario."""
        return self.scenario.fqn(self.launches[role].name)

    def status_name(self, role):
        """Return the diagnostics status name of a node."""
        return status_name(self.fqn(role), role)

    def start(self, role, extra=()):
        """Start the node of ``role``; return its process."""
        argv = command_line(self.scenario, self.launches[role]) + list(extra)
        log = open(os.path.join(self.logdir, f'{role}.log'), 'ab')
        proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log,
                                stderr=subprocess.STDOUT,
                                env=dict(os.environ, PYTHONUNBUFFERED='1'))
        log.close()
        self.procs[role] = proc
        return proc

    def kill(self, role):
        """SIGKILL the node of ``role`` and reap it."""
        proc = self.procs.pop(role)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)

    def wait(self, condition, timeout, what):
        """Wait until ``condition()``; fail with ``what`` after ``timeout`` s."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if condition():
                return
            time.sleep(0.02)
        raise AssertionError(f'timed out after {timeout:g} s waiting for {what} '
                             f'(logs in {self.logdir})')

    def values_since(self, t):
        """Return the plant's first state value of each frame after monotonic time ``t``."""
        return [v for _, v in self.since(self.stamps, t)]

    def since(self, where, t):
        """Return the entries of ``where`` recorded after monotonic time ``t``."""
        with self.lock:
            return [v for at, v in where if at > t]

    def status_since(self, role, t):
        """Return ``(level, message, values)`` of each status of ``role`` after ``t``."""
        name = self.status_name(role)
        return [(lv, msg, vals) for n, lv, msg, vals in self.since(self.statuses, t)
                if n == name]

    def frame_gaps(self, step_ns):
        """Return the stamps' gaps that are not one frame: ``[(stamp, gap frames), ...]``."""
        with self.lock:
            stamps = [s for _, (s, _) in self.stamps]
        return [(b, (b - a) / step_ns) for a, b in zip(stamps, stamps[1:])
                if b - a != step_ns]

    def close(self):
        """Stop every node with SIGINT (SIGKILL after 10 s), then the probe."""
        for proc in self.procs.values():
            proc.send_signal(signal.SIGINT)
        for proc in self.procs.values():
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self.executor.shutdown(timeout_sec=2.0)
        self.probe.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=2.0)
