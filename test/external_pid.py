"""
A user's controller node, written as a user would: plain rclpy, no dynsim_ros.

A discrete PID with setpoint weight ``b`` on the proportional term and the
derivative on the measurement through a first-order filter ``tf``; it
subscribes ``measurement`` and ``setpoint`` and publishes ``command`` every
``sample_time`` from a timer on the node clock (so it follows
``use_sim_time``).  Run it as ``python3 external_pid.py --ros-args ...``.
"""

import math

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64


class Pid(Node):
    """The controller node."""

    def __init__(self):
        super().__init__('user_pid')
        p = {name: self.declare_parameter(name, value).value for name, value in (
            ('kp', 3.8), ('ki', 3.2), ('kd', 2.2), ('tf', 0.05), ('b', 0.2),
            ('sample_time', 0.02), ('u_min', -0.35), ('u_max', 0.35))}
        self.p = p
        self.setpoint = 0.0
        self.measurement = None
        self.integral = 0.0
        self.derivative = 0.0
        self.previous = None
        # A best-effort command publisher (a mistake for a loop): only for a test of it.
        best_effort = self.declare_parameter('command_best_effort', False).value
        self.pub = self.create_publisher(Float64, 'command', QoSProfile(
            depth=10, reliability=(ReliabilityPolicy.BEST_EFFORT if best_effort
                                   else ReliabilityPolicy.RELIABLE)))
        self.create_subscription(Float64, 'measurement', self.on_measurement, 10)
        self.create_subscription(Float64, 'setpoint', self.on_setpoint, 10)
        self.create_timer(p['sample_time'], self.tick)

    def on_measurement(self, msg):
        """Keep the latest finite measurement."""
        if math.isfinite(msg.data):
            self.measurement = msg.data

    def on_setpoint(self, msg):
        """Keep the latest setpoint."""
        self.setpoint = msg.data

    def tick(self):
        """Compute and publish one command."""
        p, y = self.p, self.measurement
        if y is None:
            self.pub.publish(Float64(data=0.0))
            return
        dt = p['sample_time']
        error = self.setpoint - y
        if self.previous is not None:
            alpha = p['tf'] / (p['tf'] + dt)
            self.derivative = alpha * self.derivative - (1 - alpha) * p['kd'] * (
                y - self.previous) / dt
        self.previous = y
        u = p['kp'] * (p['b'] * self.setpoint - y) + self.integral + self.derivative
        clipped = min(max(u, p['u_min']), p['u_max'])
        if clipped == u:
            self.integral += p['ki'] * error * dt
        self.pub.publish(Float64(data=clipped))


def main():
    """Spin the controller until Ctrl-C."""
    rclpy.init()
    node = Pid()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        try:
            rclpy.try_shutdown()
        except RuntimeError:
            # Ctrl-C's handler shut the context down a moment before: fine.
            if rclpy.ok():
                raise


if __name__ == '__main__':
    main()
