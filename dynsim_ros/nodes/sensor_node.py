"""
The ``sensor`` node: a :class:`dynsim_ros.sensors.SensorModel` on topics.

Samples the latest ``input`` once per ``sample_time`` and publishes the
model's ``measurement``; reports rate, input age and counts on
``/diagnostics``.  User manual: ``doc/sensor.md``.
"""

from dynsim_ros.nodes.common import (
    finite, ParameterBinding, refuse_unknown_overrides, run_node, WARN_PERIOD)
from dynsim_ros.nodes.diagnostics import StatusPublisher
from dynsim_ros.nodes.lockstep import Follower, lockstep_inputs, output, subscription
from dynsim_ros.nodes.on_demand import publish_value
from dynsim_ros.runtime import topics
from dynsim_ros.runtime.clock import to_ns
from dynsim_ros.runtime.diagnostics import (
    NOT_AVAILABLE, OK, SENSOR, SensorKeys, STATUS_PERIOD, WARN)
from dynsim_ros.runtime.event_interval import EventIntervals, status_values
from dynsim_ros.sensors import SensorModel
from dynsim_ros.settings.clock import LOCKSTEP_PARAMETERS
from dynsim_ros.settings.sensor import all_parameters
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64

_MODEL_NAMES = tuple(p.name for p in SensorModel.parameters)


def _model_values(values):
    """Return the sensor model's share of the node's parameter values."""
    return {k: v for k, v in values.items() if k in _MODEL_NAMES}


class SensorNode(Node):
    """
    Sample a ``Float64`` input through a sensor model and publish the measurement.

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
            self, all_parameters() + LOCKSTEP_PARAMETERS,
            check=lambda values: SensorModel.validate(_model_values(values)),
            on_change=self._changed)
        refuse_unknown_overrides(self, 'the sensor node')
        self.sensor = SensorModel(**_model_values(self._binding.values))
        self._fault_since = None
        self._note_fault('none')
        self._latest = None
        self._last_input = None
        self.received = 0
        self.rejected = 0
        self.published = 0
        self._report = None
        self._rejected_reported = 0
        lockstep = self._binding['lockstep']
        self._publisher, self._delivery = output(self, topics.MEASUREMENT, 10,
                                                 self._binding.values)
        self._status_pub = StatusPublisher(self, SENSOR, hardware_id='dynsim_ros sensor')
        self._input_sub = subscription(self, Float64, topics.SENSOR_INPUT,
                                       self._on_input_message, 10, lockstep)
        event = self._binding['trigger'] == 'event'
        self._event = event and not lockstep
        # Event trigger: the interval between input samples, checked against sample_time
        # (runtime/event_interval.py).
        self._intervals = EventIntervals(self._binding['sample_time'], SENSOR) \
            if event else None
        self._lockstep = None
        if self._binding['lockstep']:
            self._counted = lockstep_inputs(self, self._binding.values, (topics.SENSOR_INPUT,))[
                topics.SENSOR_INPUT]
            # Event trigger in lockstep: one instant per input sample, on the instant's own.
            period = self._counted.stream.period if event else \
                to_ns(self._binding['sample_time'])
            self._lockstep = Follower(self, self._binding.values, period,
                                      self._lockstep_ready, self._lockstep_sample,
                                      self._lockstep_restart)
        elif not self._event:
            self.create_timer(self._binding['sample_time'], self._on_sample)
        self.create_timer(STATUS_PERIOD, self._on_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _changed(self, changed):
        """Apply accepted run-time changes to the sensor model (next sample on)."""
        before = self.sensor.params['fault']
        values = _model_values(changed)
        if values:
            self.sensor.update(**values)
        self._note_fault(before)

    def _note_fault(self, before):
        """Log a change of the sensor fault once and note when it began."""
        kind = self.sensor.params['fault']
        if kind == before:
            return
        now = self.get_clock().now().nanoseconds * 1e-9
        self._fault_since = None if kind == 'none' else now
        if kind == 'none':
            self.get_logger().info(f"sensor fault '{before}' cleared at t = {now:.6g} s")
        else:
            self.get_logger().warning(f'sensor fault: {self.fault_description()}')

    def fault_description(self):
        """Return the sensor fault in force, e.g. ``drift 0.01/s since t = 3 s``, or ``none``."""
        p = self.sensor.params
        kind = p['fault']
        if kind == 'none':
            return 'none'
        detail = {'offset': f" {p['fault_offset']:g}",
                  'drift': f" {p['fault_drift_rate']:g}/s", 'gain': f" x{p['fault_gain']:g}",
                  'noise': f" stddev {p['fault_noise_stddev']:g}",
                  'spike': f" {p['fault_spike']:g}"}.get(kind, '')
        return f'{kind}{detail} since t = {self._fault_since:.6g} s'

    def _on_input(self, msg):
        """Keep the latest finite input; count and warn about the others."""
        if not finite(msg.data):
            self.rejected += 1
            self.get_logger().warning(
                f'ignored a non-finite input sample ({msg.data!r}) on '
                f"'{self.resolve_topic_name(topics.SENSOR_INPUT)}'; {self.rejected} so far",
                throttle_duration_sec=WARN_PERIOD)
            return
        self._latest = float(msg.data)
        self._last_input = self.get_clock().now()
        self.received += 1
        if self._event:
            self._note_interval(self._last_input.nanoseconds)
            self._on_sample()

    def _note_interval(self, t_ns):
        """Event trigger: note an input sample taken at ``t_ns``; say a mismatch once."""
        mismatch = self._intervals.add(t_ns)
        if mismatch:
            self.get_logger().warning(mismatch)

    def _on_input_message(self, msg):
        """Input subscription: in lockstep count every message, then take it as usual."""
        if self._lockstep is not None:
            self._counted.add(msg.data)
        self._on_input(msg)
        if self._lockstep is not None:
            self._lockstep.run()

    def _lockstep_restart(self):
        """Start the lockstep books again (the clock went back)."""
        self._counted.restart()
        if self._delivery is not None:
            self._delivery.restart()
        if self._intervals is not None:
            self._intervals.restart()

    def _lockstep_needed(self, elapsed):
        """Return how many input samples the lockstep instant ``elapsed`` waits for."""
        stream = self._counted.stream
        if self._intervals is not None:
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
        value = None
        if needed:
            sample = self._counted.values[needed - 1]
            if finite(sample):
                if self._intervals is not None:
                    self._note_interval(elapsed)
                value = self.sensor.sample(float(sample))
        publish_value(self._publisher, float('nan') if value is None else value)
        if self._delivery is not None:
            self._delivery.sent(elapsed)
        if value is not None:
            self.published += 1

    def _on_sample(self):
        """Take one sample of the latest input and publish the measurement, if any."""
        if self._latest is None:
            return
        value = self.sensor.sample(self._latest)
        if value is not None:
            publish_value(self._publisher, value)
            self.published += 1

    def stale_timeout(self):
        """Return the input age [s] beyond which the input is stale."""
        timeout = self._binding['stale_timeout']
        return timeout if timeout > 0.0 else 3.0 * self._binding['sample_time']

    def _on_diagnostics(self):
        """Publish the node's status on ``/diagnostics``."""
        now = self.get_clock().now()
        rate = None
        if self._report is not None:
            elapsed = (now - self._report[0]).nanoseconds * 1e-9
            if elapsed > 0.0:
                rate = (self.published - self._report[1]) / elapsed
        self._report = (now, self.published)

        age = None
        if self._last_input is not None:
            age = max((now - self._last_input).nanoseconds * 1e-9, 0.0)
        timeout = self.stale_timeout()
        stale = age is None or age > timeout
        new_rejected = self.rejected - self._rejected_reported
        self._rejected_reported = self.rejected

        problems = []
        if age is None:
            problems.append('no input received yet')
        elif stale:
            problems.append(f'input stale ({age:.3g} s old)')
        if new_rejected:
            problems.append(f'{new_rejected} non-finite input sample(s) ignored')
        if self.sensor.params['fault'] != 'none':
            problems.insert(0, f'sensor fault: {self.fault_description()}')
        if self._intervals is not None and self._intervals.mismatch:
            problems.append(self._intervals.message())
        level = WARN if problems else OK
        message = '; '.join(problems) or 'measuring'

        period = self._binding['sample_time']
        k = SensorKeys
        values = {
            k.PUBLISH_RATE: NOT_AVAILABLE if rate is None else f'{rate:.4g}',
            k.EXPECTED_RATE: f'{1.0 / period:.4g}',
            k.INPUT_AGE: NOT_AVAILABLE if age is None else f'{age:.4g}',
            k.STALE: stale,
            k.STALE_TIMEOUT: f'{timeout:.4g}',
            k.INPUTS_RECEIVED: self.received,
            k.SAMPLES: self.sensor.samples,
            k.PUBLISHED: self.published,
            k.DROPPED: self.sensor.dropped,
            k.REJECTED: self.rejected,
            k.FAULT: self.fault_description(),
            k.SUPPRESSED: self.sensor.fault.suppressed,
            **status_values(self._intervals, k),
        }
        self._status_pub.publish(level, message, values)


def main(args=None):
    """Run the ``sensor`` node; return the exit status."""
    return run_node(SensorNode, args)
