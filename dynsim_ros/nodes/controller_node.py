"""
The ``controller`` node: a discrete controller between a measurement and a command.

Runs a :mod:`dynsim_ros.control` controller once per ``sample_time`` on the
latest ``measurement`` and the setpoint (topic or profile), publishes
``command``, holds or goes to failsafe when the measurement is stale, and
reports on ``/diagnostics``.  User manual: ``doc/controller.md``.
"""

from dynsim_ros.control import controller_class, CONTROLLER_TYPES
from dynsim_ros.cores.base import finite
from dynsim_ros.cores.controller import ControllerCore
from dynsim_ros.nodes.common import (
    given_parameters, ParameterBinding, refuse_unknown_overrides, run_node, WARN_PERIOD)
from dynsim_ros.nodes.diagnostics import StatusPublisher
from dynsim_ros.nodes.lockstep import Follower, lockstep_inputs, publisher, subscription
from dynsim_ros.nodes.on_demand import publish_value
from dynsim_ros.runtime import topics
from dynsim_ros.runtime.diagnostics import CONTROLLER, STATUS_PERIOD
from dynsim_ros.settings.clock import LOCKSTEP_PARAMETERS
from dynsim_ros.settings.controller import NODE_PARAMETERS, TYPE_PARAMETER
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64


class ControllerNode(Node):
    """
    The ``controller`` node; see the module docstring.

    The behaviour is the :class:`dynsim_ros.cores.controller.ControllerCore`'s;
    the node turns messages, timers and ``/clock`` into its calls.

    Raises
    ------
    dynsim_ros.nodes.common.StartupError
        When a parameter given at start is not allowed.

    """

    def __init__(self, **kwargs):
        super().__init__('controller', **kwargs)
        self._type = ParameterBinding(self, (TYPE_PARAMETER,))['type']
        specs = controller_class(self._type).parameters
        foreign = self._warn_foreign_parameters(tuple(p.name for p in specs))
        self._binding = ParameterBinding(
            self, specs + NODE_PARAMETERS + LOCKSTEP_PARAMETERS,
            check=lambda values: ControllerCore.check(self._type, values),
            on_change=self._on_change)
        refuse_unknown_overrides(self, f'the {self._type} controller node', foreign)
        values = self._binding.values
        self._start = self.get_clock().now()
        self.core = ControllerCore({**values, 'type': self._type}, self.get_logger(),
                                   self._start.nanoseconds)
        self._lockstep = None
        self._lockstep_age = None
        self._make_topics(values['lockstep'])
        if values['lockstep']:
            self._make_follower(values)
        else:
            self.create_timer(self.core.cadence.period,
                              self._watch if self.core.event else self._tick)
        self.create_timer(STATUS_PERIOD, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        profile = self.core.profile
        self.get_logger().info(
            f'{self._type} controller, sample time {self.controller.sample_time:g} s, '
            'setpoint from ' + (f"profile '{profile.spec}'" if profile
                                else 'the setpoint topic'))

    def _make_topics(self, lockstep):
        """Create the publishers and subscriptions."""
        self._command_pub = publisher(self, Float64, topics.COMMAND, 10, lockstep)
        self._setpoint_pub = None
        if self.core.profile is not None:
            self._setpoint_pub = publisher(self, Float64, topics.SETPOINT, 10, lockstep)
        self._status_pub = StatusPublisher(self, CONTROLLER,
                                           hardware_id=self.get_fully_qualified_name())
        self._subs = [subscription(self, Float64, topics.MEASUREMENT, self._on_measurement,
                                   10, lockstep),
                      subscription(self, Float64, topics.SETPOINT, self._on_setpoint, 10,
                                   lockstep)]

    def _make_follower(self, values):
        """Follow ``/clock`` in lockstep: count the inputs, one instant per sample."""
        inputs = (topics.MEASUREMENT,) + (() if self.core.profile is not None
                                          else (topics.SETPOINT,))
        self._counted = lockstep_inputs(self, values, inputs)
        # Event trigger in lockstep: one instant per measurement, on the instant's own.
        period = self._counted[topics.MEASUREMENT].stream.period if self.core.event else \
            self.core.cadence.period_ns
        self._lockstep = Follower(self, values, period, self._lockstep_ready,
                                  self._lockstep_tick, self._lockstep_restart)

    @property
    def controller(self):
        """Return the :mod:`dynsim_ros.control` controller in use."""
        return self.core.controller

    @property
    def action(self):
        """Return the action of the last sample: waiting, control, hold or failsafe."""
        return self.core.action

    # Parameters -----------------------------------------------------------

    def _warn_foreign_parameters(self, own):
        """Warn about given parameters of other controller types only; return their names."""
        given = set(given_parameters(self))
        foreign = set()
        for name, cls in CONTROLLER_TYPES.items():
            for spec in cls.parameters:
                if spec.name in given and spec.name not in own:
                    self.get_logger().warning(
                        f"parameter '{spec.name}' belongs to controller type '{name}', not "
                        f"'{self._type}'; it is ignored (this type has: {', '.join(own)})")
                    given.discard(spec.name)
                    foreign.add(spec.name)
        return foreign

    def _on_change(self, changed):
        """Apply accepted run-time changes: retune the controller, switch the profile."""
        self.core.change(changed)
        if self.core.profile is not None and self._setpoint_pub is None:
            self._setpoint_pub = self.create_publisher(Float64, topics.SETPOINT, 10)

    # Topics -----------------------------------------------------------------

    def _rejected(self, kind, value):
        """Warn about a non-finite ``kind`` sample the core refused."""
        count = self.core.counts[f'rejected_{kind}s']
        self.get_logger().warning(f'ignoring non-finite {kind} {value!r} ({count} so far)',
                                  throttle_duration_sec=WARN_PERIOD)

    def _on_measurement(self, msg):
        """Keep the latest finite measurement and when it arrived; compute on an event."""
        if self._lockstep is not None:
            self._counted[topics.MEASUREMENT].add(msg.data)
            self._lockstep.run()
        elif self.core.arrived(msg.data, self.get_clock().now().nanoseconds):
            self._tick()
        elif not finite(msg.data):
            self._rejected(topics.MEASUREMENT, msg.data)

    def _on_setpoint(self, msg):
        """Keep the latest finite setpoint (ignored while a profile is in use)."""
        if self._lockstep is not None:
            if topics.SETPOINT in self._counted:
                self._counted[topics.SETPOINT].add(msg.data)
                self._lockstep.run()
        elif not self.core.take_setpoint(msg.data):
            self._rejected(topics.SETPOINT, msg.data)

    # Lockstep ---------------------------------------------------------------

    def _needed(self, counted, elapsed):
        """Return how many samples of an input instant ``elapsed`` waits for."""
        if self.core.event and counted is self._counted[topics.MEASUREMENT]:
            return counted.stream.due(elapsed)      # event: the measurement of the instant
        return counted.needed_before(elapsed)

    def _lockstep_ready(self, elapsed):
        """Return whether the samples made before instant ``elapsed`` have all arrived."""
        return all(c.ready(self._needed(c, elapsed)) for c in self._counted.values())

    def _latest_finite(self, topic, elapsed):
        """Return ``(value, instant)`` of the latest finite sample made before ``elapsed``."""
        counted = self._counted[topic]
        for k in range(self._needed(counted, elapsed) - 1, -1, -1):
            value = counted.values[k]
            if finite(value):
                return value, counted.stream.instant(k)
        return None, None

    def _lockstep_restart(self):
        """Forget the counted samples: the clock went back, the profile starts again."""
        for counted in self._counted.values():
            counted.restart()
        if self.core.intervals is not None:
            self.core.intervals.restart()

    def _lockstep_tick(self, elapsed):
        """One lockstep sample at ``elapsed`` [ns] after the first tick."""
        if self.core.event and not self._lockstep_event_fresh(elapsed):
            return
        value, instant = self._latest_finite(topics.MEASUREMENT, elapsed)
        if value is not None:
            self.core.measure(value, instant)
        if topics.SETPOINT in self._counted:
            self.core.topic_setpoint = self._latest_finite(topics.SETPOINT, elapsed)[0]
        self._lockstep_age = self.core.age(elapsed)
        self._sample(elapsed * 1e-9, self._lockstep_age)

    def _lockstep_event_fresh(self, elapsed):
        """
        Event trigger in lockstep: return whether instant ``elapsed`` computes.

        It computes on a measurement of the instant, and before the first one
        commands failsafe at the ``sample_time`` ticks (as the node's timer
        does); otherwise (a sample the sensor did not deliver) it publishes
        NaN, so that every instant has its message, as the sensor does.
        """
        counted = self._counted[topics.MEASUREMENT]
        fresh = finite(counted.values[counted.stream.due(elapsed) - 1])
        if fresh:
            self.core.note_interval(elapsed)
        if self.core.event_computes(fresh, self.core.cadence.tick(elapsed)):
            return True
        if self.core.profile is not None:
            self._setpoint_pub.publish(Float64(data=float('nan')))
        self._command_pub.publish(Float64(data=float('nan')))
        return False

    # Sampling ---------------------------------------------------------------

    def measurement_age(self, now=None):
        """Return the age of the last measurement [s] (node clock), or None before one."""
        if self.core.measurement_ns is None:
            return None
        if self._lockstep is not None:
            return self._lockstep_age
        now = self.get_clock().now() if now is None else now
        return self.core.age(now.nanoseconds)

    def _watch(self):
        """Event trigger's timer: a sample only while no fresh measurement comes."""
        if self.core.watch_due(self.measurement_age()):
            self._tick()

    def _tick(self):
        """Timer: one sample at the node clock's time."""
        now = self.get_clock().now()
        self._sample((now - self._start).nanoseconds * 1e-9, self.measurement_age(now))

    def _sample(self, t, age):
        """Sample at ``t`` [s since start] (measurement ``age`` [s] old) and publish."""
        command = self.core.sample(t, age)
        if self.core.profile is not None:
            publish_value(self._setpoint_pub, self.core.setpoint)
        publish_value(self._command_pub, command)

    # Diagnostics --------------------------------------------------------------

    def diagnostic_status(self):
        """Return the node's current ``(level, message, values)``."""
        now = self.get_clock().now()
        return self.core.status(now.nanoseconds, self.measurement_age(now))

    def _publish_diagnostics(self):
        """Publish the status on ``/diagnostics``."""
        self._status_pub.publish(*self.diagnostic_status())


def main(args=None):
    """Run the ``controller`` node; return the exit status."""
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
