#!/usr/bin/env python3
"""
A pitch attitude controller node, written the way a user writes one: plain rclpy.

It knows nothing of dynsim_ros: it subscribes ``measurement`` (the measured
pitch [rad]) and ``setpoint`` (the commanded pitch [rad]), and publishes the
elevator ``command`` [rad] once per ``sample_time`` from a timer on the
node's clock, so with ``use_sim_time`` it runs on simulated time.  The
control law is a two-degree-of-freedom PID: the proportional term sees
``setpoint_weight`` of the setpoint, the derivative acts on the measurement
only, through a first-order filter, and the integrator stops while the
elevator is at a limit and the error would drive it further.

Run it by hand with ``python3 pitch_controller.py --ros-args -r
__ns:=/aircraft_pitch -p use_sim_time:=true``; ``test_pitch_hil.py`` lets
the ``loop`` runner start it.
"""

import math

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from std_msgs.msg import Float64

#: Parameter defaults: gains [rad/rad, 1/s, s], filter [s], weight, period [s], limit [rad].
DEFAULTS = {'kp': 3.8, 'ki': 3.2, 'kd': 2.2, 'filter_time': 0.05, 'setpoint_weight': 0.2,
            'sample_time': 0.02, 'elevator_limit': 0.35}


class PitchController(Node):
    """Subscribe measurement and setpoint, publish command every sample_time."""

    def __init__(self):
        super().__init__('pitch_controller')
        for name, value in DEFAULTS.items():
            self.declare_parameter(name, value)
        self.gain = {name: float(self.get_parameter(name).value) for name in DEFAULTS}
        self.setpoint = 0.0
        self.pitch = None          # latest measured pitch; None until the first arrives
        self.last_pitch = None     # pitch used at the previous sample
        self.integral = 0.0
        self.rate = 0.0            # filtered derivative term
        self.command = self.create_publisher(Float64, 'command', 10)
        self.create_subscription(Float64, 'measurement', self.on_measurement, 10)
        self.create_subscription(Float64, 'setpoint', self.on_setpoint, 10)
        self.create_timer(self.gain['sample_time'], self.on_sample)

    def on_measurement(self, msg):
        """Keep the newest pitch measurement (a NaN or inf is dropped)."""
        if math.isfinite(msg.data):
            self.pitch = msg.data

    def on_setpoint(self, msg):
        """Keep the newest pitch setpoint."""
        if math.isfinite(msg.data):
            self.setpoint = msg.data

    def on_sample(self):
        """Compute one elevator command and publish it (0 before any measurement)."""
        g = self.gain
        if self.pitch is None:
            self.command.publish(Float64(data=0.0))
            return
        dt, y, r = g['sample_time'], self.pitch, self.setpoint
        if self.last_pitch is not None:
            # Backward-Euler filter of kd * s / (filter_time * s + 1) on -y.
            a = g['filter_time'] / (g['filter_time'] + dt)
            self.rate = a * self.rate - g['kd'] * (1.0 - a) * (y - self.last_pitch) / dt
        self.last_pitch = y
        wanted = g['kp'] * (g['setpoint_weight'] * r - y) + self.integral + self.rate
        limit = g['elevator_limit']
        u = max(-limit, min(limit, wanted))
        error = r - y
        saturated = u != wanted and (error > 0.0) == (wanted > 0.0)
        if not saturated:
            self.integral += g['ki'] * error * dt
        self.command.publish(Float64(data=u))


def main():
    """Spin the controller until Ctrl-C (SIGINT), then exit 0."""
    rclpy.init()
    node = PitchController()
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
