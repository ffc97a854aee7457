"""
The ``signal`` node: a scalar signal of time on a topic, e.g. a disturbance step.

Publishes ``profile`` (a :class:`dynsim_ros.numerics.signals.Signal` SPEC) at
the time since the node started on ``signal`` every ``sample_time``, and a
status on ``/diagnostics``; with ``lockstep: true`` at ``k * sample_time``
after the first ``/clock`` tick, the profile's time counted from that tick.
User manuals: ``doc/signal.md``, ``doc/clock.md``.
"""

from dynsim_ros.cores.signal_source import SignalCore
from dynsim_ros.nodes.common import ParameterBinding, refuse_unknown_overrides, run_node
from dynsim_ros.nodes.diagnostics import StatusPublisher
from dynsim_ros.nodes.lockstep import Follower, lockstep_inputs, output
from dynsim_ros.nodes.on_demand import publish_value
from dynsim_ros.runtime import topics
from dynsim_ros.runtime.diagnostics import SIGNAL, STATUS_PERIOD
from dynsim_ros.settings.clock import LOCKSTEP_PARAMETERS
from dynsim_ros.settings.signal_source import all_parameters
from rclpy.clock import Clock, ClockType
from rclpy.node import Node


class SignalNode(Node):
    """The ``signal`` node over a :class:`~dynsim_ros.cores.signal_source.SignalCore`."""

    def __init__(self, **kwargs):
        super().__init__('signal', **kwargs)
        self._binding = ParameterBinding(
            self, all_parameters() + LOCKSTEP_PARAMETERS, check=SignalCore.check,
            on_change=lambda changed: self.core.change(changed))
        refuse_unknown_overrides(self, 'the signal node')
        self.core = SignalCore(self._binding.values)
        self._pub, self._delivery = output(self, topics.SIGNAL, 10, self._binding.values)
        self._status_pub = StatusPublisher(self, SIGNAL)
        self._start = self.get_clock().now()
        values = self._binding.values
        if values['lockstep']:
            lockstep_inputs(self, values, ())
            self._follower = Follower(
                self, values, self.core.cadence.period_ns, lambda elapsed: True,
                self._publish_at, None if self._delivery is None else self._delivery.restart)
        else:
            self.create_timer(self.core.cadence.period, self._tick)
        self.create_timer(STATUS_PERIOD, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _tick(self):
        """Publish the profile's value now."""
        self._publish_at((self.get_clock().now() - self._start).nanoseconds)

    def _publish_at(self, elapsed):
        """Publish the profile's value at ``elapsed`` [ns since the start]."""
        publish_value(self._pub, self.core.at(elapsed * 1e-9))
        if self._delivery is not None:
            self._delivery.sent(elapsed)

    def _publish_diagnostics(self):
        """Publish the status on ``/diagnostics``."""
        self._status_pub.publish(*self.core.status())


def main(args=None):
    """Run the ``signal`` node; return the exit status."""
    return run_node(SignalNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
