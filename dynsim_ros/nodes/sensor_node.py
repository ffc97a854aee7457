"""
The ``sensor`` node: a :class:`dynsim_ros.sensors.SensorModel` on topics.

Samples the latest ``input`` once per ``sample_time`` and publishes the
model's ``measurement``; reports rate, input age and counts on
``/diagnostics``.  User manual: ``doc/sensor.md``.
"""

from dynsim_ros.cores.sensor import SensorCore
from dynsim_ros.nodes.common import (
    ParameterBinding, refuse_unknown_overrides, run_node, WARN_PERIOD)
from dynsim_ros.nodes.diagnostics import StatusPublisher
from dynsim_ros.nodes.lockstep import Follower, lockstep_inputs, output, subscription
from dynsim_ros.nodes.on_demand import publish_value
from dynsim_ros.runtime import topics
from dynsim_ros.runtime.diagnostics import SENSOR, STATUS_PERIOD
from dynsim_ros.settings.clock import LOCKSTEP_PARAMETERS
from dynsim_ros.settings.sensor import all_parameters
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64


class SensorNode(Node):
    """
    Sample a ``Float64`` input through a sensor model and publish the measurement.

    The behaviour is the :class:`dynsim_ros.cores.sensor.SensorCore`'s; the
    node turns messages, timers and ``/clock`` into its calls.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``context``,
        ``parameter_overrides``, ``cli_args``); the node name defaults to
        ``sensor``.

    Raises
    ------
    dynsim_ros.nodes.common.StartupError
        When a parameter value given at start is not allowed.

    """

    def __init__(self, node_name='sensor', **kwargs):
        super().__init__(node_name, **kwargs)
        self._binding = ParameterBinding(
            self, all_parameters() + LOCKSTEP_PARAMETERS, check=SensorCore.check,
            on_change=lambda changed: self.core.change(changed, self._now()))
        refuse_unknown_overrides(self, 'the sensor node')
        self.core = SensorCore(self._binding.values, self.get_logger(), self._now())
        values = self._binding.values
        lockstep = values['lockstep']
        self._publisher, self._delivery = output(self, topics.MEASUREMENT, 10, values)
        self._status_pub = StatusPublisher(self, SENSOR, hardware_id='dynsim_ros sensor')
        self._input_sub = subscription(self, Float64, topics.SENSOR_INPUT,
                                       self._on_input_message, 10, lockstep)
        self._event = self.core.event and not lockstep
        self._lockstep = None
        if lockstep:
            self._counted = lockstep_inputs(self, values, (topics.SENSOR_INPUT,))[
                topics.SENSOR_INPUT]
            # Event trigger in lockstep: one instant per input sample, on the instant's own.
            period = self._counted.stream.period if self.core.event else \
                self.core.cadence.period_ns
            self._lockstep = Follower(self, values, period, self._lockstep_ready,
                                      self._lockstep_sample, self._lockstep_restart)
        elif not self._event:
            self.create_timer(self.core.cadence.period, self._on_sample)
        self.create_timer(STATUS_PERIOD, self._on_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def sensor(self):
        """Return the :class:`dynsim_ros.sensors.SensorModel` in use."""
        return self.core.model

    @property
    def received(self):
        """Return how many finite input samples arrived."""
        return self.core.received

    @property
    def rejected(self):
        """Return how many non-finite input samples were ignored."""
        return self.core.rejected

    @property
    def published(self):
        """Return how many measurements were published."""
        return self.core.published

    def _now(self):
        """Return the node clock's time [s]."""
        return self.get_clock().now().nanoseconds * 1e-9

    def fault_description(self):
        """Return the sensor fault in force, e.g. ``drift 0.01/s since t = 3 s``, or ``none``."""
        return self.core.fault_description()

    def stale_timeout(self):
        """Return the input age [s] beyond which the input is stale."""
        return self.core.stale_timeout()

    def _on_input_message(self, msg):
        """Input subscription: keep the sample; count it in lockstep; sample on an event."""
        if self._lockstep is not None:
            self._counted.add(msg.data)
        t_ns = self.get_clock().now().nanoseconds
        if not self.core.accept(msg.data, t_ns):
            self.get_logger().warning(
                f'ignored a non-finite input sample ({msg.data!r}) on '
                f"'{self.resolve_topic_name(topics.SENSOR_INPUT)}'; {self.rejected} so far",
                throttle_duration_sec=WARN_PERIOD)
        elif self._event:
            self._publish(self.core.sample_event(t_ns))
        if self._lockstep is not None:
            self._lockstep.run()

    def _on_sample(self):
        """Timer: take one sample of the latest input and publish the measurement, if any."""
        self._publish(self.core.sample_latest())

    def _publish(self, value):
        """Publish a measurement (None: there is none)."""
        if value is not None:
            publish_value(self._publisher, value)

    def _lockstep_restart(self):
        """Start the lockstep books again (the clock went back)."""
        self._counted.restart()
        if self._delivery is not None:
            self._delivery.restart()
        if self.core.intervals is not None:
            self.core.intervals.restart()

    def _lockstep_needed(self, elapsed):
        """Return how many input samples the lockstep instant ``elapsed`` waits for."""
        stream = self._counted.stream
        if self.core.event:
            return stream.due(elapsed)      # event: the input sample of the instant
        # The latest made strictly before the instant; at the start, the one made then.
        return max(stream.before(elapsed), min(stream.due(elapsed), 1))

    def _lockstep_ready(self, elapsed):
        """Return whether the sample the lockstep instant ``elapsed`` uses has arrived."""
        return self._counted.ready(self._lockstep_needed(elapsed))

    def _lockstep_sample(self, elapsed):
        """
        Take the lockstep sample of instant ``elapsed`` and publish it.

        A sample the sensor does not deliver (no input yet, dropout, delay
        line filling) is published as NaN, so that every instant has its
        message and a receiver can count them.
        """
        needed = self._lockstep_needed(elapsed)
        sample = self._counted.values[needed - 1] if needed else None
        value = self.core.sample_at(sample, elapsed)
        publish_value(self._publisher, float('nan') if value is None else value)
        if self._delivery is not None:
            self._delivery.sent(elapsed)

    def _on_diagnostics(self):
        """Publish the node's status on ``/diagnostics``."""
        self._status_pub.publish(*self.core.status(self.get_clock().now().nanoseconds))


def main(args=None):
    """Run the ``sensor`` node; return the exit status."""
    return run_node(SensorNode, args)
