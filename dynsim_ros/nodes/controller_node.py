"""
The ``controller`` node: a discrete controller between a measurement and a command.

Runs a :mod:`dynsim_ros.control` controller once per ``sample_time`` on the
latest ``measurement`` and the setpoint (topic or profile), publishes
``command``, holds or goes to failsafe when the measurement is stale, and
reports on ``/diagnostics``.  User manual: ``doc/controller.md``.
"""

from dynsim_ros.control import controller_class, CONTROLLER_TYPES
from dynsim_ros.nodes.common import (
    finite, ParameterBinding, refuse_unknown_overrides, run_node, WARN_PERIOD)
from dynsim_ros.nodes.diagnostics import StatusPublisher
from dynsim_ros.nodes.lockstep import Follower, lockstep_inputs, publisher, subscription
from dynsim_ros.nodes.on_demand import publish_value
from dynsim_ros.runtime import topics
from dynsim_ros.runtime.clock import to_ns
from dynsim_ros.runtime.diagnostics import (
    CONTROLLER, ControllerKeys, ERROR, OK, STATUS_PERIOD, WARN)
from dynsim_ros.runtime.event_interval import EventIntervals, status_values
from dynsim_ros.settings.clock import LOCKSTEP_PARAMETERS
from dynsim_ros.settings.controller import NODE_PARAMETERS, setpoint_signal, TYPE_PARAMETER
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64


class ControllerNode(Node):
    """
    The ``controller`` node; see the module docstring.

    Raises
    ------
    dynsim_ros.nodes.common.StartupError
        When a parameter given at start is not allowed.

    """

    def __init__(self, **kwargs):
        super().__init__('controller', **kwargs)
        self._type = ParameterBinding(self, (TYPE_PARAMETER,))['type']
        self._cls = controller_class(self._type)
        self._names = tuple(p.name for p in self._cls.parameters)
        foreign = self._warn_foreign_parameters()
        self._binding = ParameterBinding(self, self._cls.parameters + NODE_PARAMETERS
                                         + LOCKSTEP_PARAMETERS, check=self._check,
                                         on_change=self._on_change)
        refuse_unknown_overrides(self, f'the {self._type} controller node', foreign)
        values = self._binding.values
        self.controller = self._cls(**{n: values[n] for n in self._names})
        self._profile = setpoint_signal(values['setpoint_profile'])

        self._measurement = None
        self._measurement_time = None
        self._topic_setpoint = None
        self.setpoint = values['initial_setpoint']
        self.command = values['failsafe_command']
        self.action = 'waiting'
        self.counts = {'commands': 0, 'saturated': 0, 'rejected_measurements': 0,
                       'rejected_setpoints': 0}

        lockstep = values['lockstep']
        self._command_pub = publisher(self, Float64, topics.COMMAND, 10, lockstep)
        self._setpoint_pub = None
        if self._profile is not None:
            self._setpoint_pub = publisher(self, Float64, topics.SETPOINT, 10, lockstep)
        self._status_pub = StatusPublisher(self, CONTROLLER,
                                           hardware_id=self.get_fully_qualified_name())
        self._subs = [subscription(self, Float64, topics.MEASUREMENT, self._on_measurement,
                                   10, lockstep),
                      subscription(self, Float64, topics.SETPOINT, self._on_setpoint, 10,
                                   lockstep)]

        self._start = self.get_clock().now()
        self._diag_last = (self._start, 0)
        event = values['trigger'] == 'event'
        self._event = event and not values['lockstep']
        # Event trigger: the interval between the measurements computed on, checked
        # against sample_time (runtime/event_interval.py).
        self._intervals = EventIntervals(self.controller.sample_time, CONTROLLER) \
            if event else None
        self._lockstep = None
        self._lockstep_age = None
        if values['lockstep']:
            inputs = (topics.MEASUREMENT,) + (() if self._profile is not None
                                              else (topics.SETPOINT,))
            self._counted = lockstep_inputs(self, values, inputs)
            # Event trigger in lockstep: one instant per measurement, on the instant's own.
            period = self._counted[topics.MEASUREMENT].stream.period if event else \
                to_ns(self.controller.sample_time)
            self._lockstep = Follower(self, values, period,
                                      self._lockstep_ready, self._lockstep_tick,
                                      self._lockstep_restart)
        else:
            self.create_timer(self.controller.sample_time,
                              self._watch if self._event else self._tick)
        self.create_timer(STATUS_PERIOD, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f'{self._type} controller, sample time {self.controller.sample_time:g} s, '
            'setpoint from ' + (f"profile '{self._profile.spec}'" if self._profile
                                else 'the setpoint topic'))

    # Parameters -----------------------------------------------------------

    def _warn_foreign_parameters(self):
        """Warn about given parameters of other controller types only; return their names."""
        given = set(getattr(self, '_parameter_overrides', {}))
        own = set(self._names)
        foreign = set()
        for name, cls in CONTROLLER_TYPES.items():
            for spec in cls.parameters:
                if spec.name in given and spec.name not in own:
                    self.get_logger().warning(
                        f"parameter '{spec.name}' belongs to controller type '{name}', not "
                        f"'{self._type}'; it is ignored (this type has: {', '.join(self._names)})")
                    given.discard(spec.name)
                    foreign.add(spec.name)
        return foreign

    def _check(self, values):
        """Reject a set of values the controller or the profile would refuse."""
        self._cls.check({n: values[n] for n in self._names})
        setpoint_signal(values['setpoint_profile'])

    def _on_change(self, changed):
        """Apply accepted run-time changes: retune the controller, switch the profile."""
        tuning = {n: v for n, v in changed.items() if n in self._names}
        if tuning:
            self.controller.retune(**tuning)
            self.get_logger().info('retuned: ' + ', '.join(
                f'{n}={v!r}' for n, v in sorted(tuning.items())))
        if 'setpoint_profile' in changed:
            self._profile = setpoint_signal(changed['setpoint_profile'])
            if self._profile is not None and self._setpoint_pub is None:
                self._setpoint_pub = self.create_publisher(Float64, topics.SETPOINT, 10)

    # Topics -----------------------------------------------------------------

    def _accept(self, kind, value):
        """Return whether a ``kind`` sample is finite; count and warn about one that is not."""
        if finite(value):
            return True
        key = f'rejected_{kind}s'
        self.counts[key] += 1
        self.get_logger().warning(
            f'ignoring non-finite {kind} {value!r} ({self.counts[key]} so far)',
            throttle_duration_sec=WARN_PERIOD)
        return False

    def _on_measurement(self, msg):
        """Keep the latest finite measurement and when it arrived."""
        if self._lockstep is not None:
            self._counted[topics.MEASUREMENT].add(msg.data)
            self._lockstep.run()
        elif self._accept(topics.MEASUREMENT, msg.data):
            self._measurement = msg.data
            self._measurement_time = self.get_clock().now()
            if self._event:
                self._note_interval(self._measurement_time.nanoseconds)
                self._tick()

    def _on_setpoint(self, msg):
        """Keep the latest finite setpoint (ignored while a profile is in use)."""
        if self._lockstep is not None:
            if topics.SETPOINT in self._counted:
                self._counted[topics.SETPOINT].add(msg.data)
                self._lockstep.run()
        elif self._profile is None and self._accept(topics.SETPOINT, msg.data):
            self._topic_setpoint = msg.data

    # Lockstep ---------------------------------------------------------------

    def _note_interval(self, t_ns):
        """Event trigger: note a measurement computed on at ``t_ns``; say a mismatch once."""
        mismatch = self._intervals.add(t_ns)
        if mismatch:
            self.get_logger().warning(mismatch)

    def _needed(self, counted, elapsed):
        """Return how many samples of an input instant ``elapsed`` waits for."""
        if self._intervals is not None and counted is self._counted[topics.MEASUREMENT]:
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
        if self._intervals is not None:
            self._intervals.restart()

    def _lockstep_tick(self, elapsed):
        """One lockstep sample at ``elapsed`` [ns] after the first tick."""
        if self._intervals is not None and not self._lockstep_event_fresh(elapsed):
            return
        value, instant = self._latest_finite(topics.MEASUREMENT, elapsed)
        if value is not None:
            self._measurement = value
            self._measurement_time = instant
        if topics.SETPOINT in self._counted:
            self._topic_setpoint = self._latest_finite(topics.SETPOINT, elapsed)[0]
        age = None if self._measurement_time is None else \
            (elapsed - self._measurement_time) * 1e-9
        self._lockstep_age = age
        self._sample(elapsed * 1e-9, age)

    def _lockstep_event_fresh(self, elapsed):
        """
        Event trigger in lockstep: return whether instant ``elapsed`` computes.

        It computes on a measurement of the instant, and before the first one
        commands failsafe at the ``sample_time`` ticks (as the node's timer
        does); otherwise (a sample the sensor did not deliver) it publishes
        NaN, so that every instant has its message, as the sensor does.
        """
        counted = self._counted[topics.MEASUREMENT]
        value = counted.values[counted.stream.due(elapsed) - 1]
        if finite(value):
            self._note_interval(elapsed)
            return True
        if self._measurement is None and elapsed % to_ns(self.controller.sample_time) == 0:
            return True
        if self._profile is not None:
            self._setpoint_pub.publish(Float64(data=float('nan')))
        self._command_pub.publish(Float64(data=float('nan')))
        return False

    # Sampling ---------------------------------------------------------------

    def measurement_age(self, now=None):
        """Return the age of the last measurement [s] (node clock), or None before one."""
        if self._measurement_time is None:
            return None
        if self._lockstep is not None:
            return self._lockstep_age
        now = self.get_clock().now() if now is None else now
        return (now - self._measurement_time).nanoseconds * 1e-9

    def _watch(self):
        """Event trigger's timer: a sample only while no fresh measurement comes."""
        age = self.measurement_age()
        timeout = self._binding['measurement_timeout']
        if age is None or (timeout > 0.0 and age > timeout):
            self._tick()

    def _tick(self):
        """Timer: one sample at the node clock's time."""
        now = self.get_clock().now()
        self._sample((now - self._start).nanoseconds * 1e-9, self.measurement_age(now))

    def _sample(self, t, age):
        """Sample at ``t`` [s since start]: choose the setpoint, run the controller, publish."""
        values = self._binding.values
        if self._profile is not None:
            self.setpoint = self._profile(t)
            publish_value(self._setpoint_pub, self.setpoint)
        elif self._topic_setpoint is not None:
            self.setpoint = self._topic_setpoint
        else:
            self.setpoint = values['initial_setpoint']

        timeout = values['measurement_timeout']
        if age is None:
            action, command = 'waiting', values['failsafe_command']
        elif timeout > 0.0 and age > timeout:
            action = values['stale_action']
            command = self.command if action == 'hold' else values['failsafe_command']
        else:
            action = 'control'
            command = self.controller.update(self.setpoint, self._measurement)
            if self.controller.saturated:
                self.counts['saturated'] += 1
        if action != self.action:
            self._log_transition(action, age)
        self.action = action
        self.command = command
        publish_value(self._command_pub, float(command))
        self.counts['commands'] += 1

    def _log_transition(self, action, age):
        """Log when the node starts or stops controlling."""
        log = self.get_logger()
        if action == 'control':
            log.info('measurement received: controlling')
        elif action != 'waiting':
            values = self._binding.values
            what = ('holding the last command' if action == 'hold'
                    else f"publishing failsafe_command {values['failsafe_command']:g}")
            log.warning(f'measurement stale ({age:.3f} s old > measurement_timeout '
                        f"{values['measurement_timeout']:g} s): {what}")

    # Diagnostics --------------------------------------------------------------

    def diagnostic_status(self):
        """Return the node's current ``(level, message, values)``."""
        values = self._binding.values
        now = self.get_clock().now()
        last_time, last_count = self._diag_last
        elapsed = (now - last_time).nanoseconds * 1e-9
        rate = (self.counts['commands'] - last_count) / elapsed if elapsed > 0.0 else 0.0
        self._diag_last = (now, self.counts['commands'])
        age = self.measurement_age(now)
        stale = self.action in ('hold', 'failsafe')
        if self.action == 'waiting':
            level = WARN
            message = ('no measurement yet: publishing failsafe_command '
                       f"{values['failsafe_command']:g}")
        elif stale:
            level = ERROR
            message = (f'measurement stale ({age:.3f} s old): '
                       + ('holding the last command' if self.action == 'hold'
                          else f"publishing failsafe_command {values['failsafe_command']:g}"))
        else:
            level = OK
            message = 'controlling' + (' (command saturated)'
                                       if self.controller.saturated else '')
        if self._intervals is not None and self._intervals.mismatch:
            level = max(level, WARN)
            message = f'{message}; {self._intervals.message()}'
        k = ControllerKeys
        fields = {
            k.TYPE: self._type,
            k.SAMPLE_TIME: f'{self.controller.sample_time:g}',
            k.COMMAND_RATE: f'{rate:.3f}',
            k.COMMANDS_PUBLISHED: self.counts['commands'],
            k.COMMAND: f'{self.command:.9g}',
            k.SETPOINT: f'{self.setpoint:.9g}',
            k.SETPOINT_SOURCE: 'profile' if self._profile is not None else 'topic',
            k.MEASUREMENT_AGE: 'none' if age is None else f'{age:.3f}',
            k.MEASUREMENT_TIMEOUT: f"{values['measurement_timeout']:g}",
            k.STALE: stale,
            k.STALE_ACTION: values['stale_action'],
            k.ACTION: self.action,
            k.SATURATED_COMMANDS: self.counts['saturated'],
            k.REJECTED_MEASUREMENTS: self.counts['rejected_measurements'],
            k.REJECTED_SETPOINTS: self.counts['rejected_setpoints'],
            **status_values(self._intervals, k),
        }
        return level, message, fields

    def _publish_diagnostics(self):
        """Publish the status on ``/diagnostics``."""
        self._status_pub.publish(*self.diagnostic_status())


def main(args=None):
    """Run the ``controller`` node; return the exit status."""
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
