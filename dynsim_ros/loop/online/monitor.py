"""
The loop monitor: an rclpy node that records a scenario's topics and statuses.

:class:`Monitor` lives in the scenario's namespace as ``loop_monitor`` and
keeps every sample with its arrival time (the record keeping itself,
:class:`LoopRecords`, makes no ROS calls, so a bag can be read back with
it); :class:`MonitorThread` spins it in its own rclpy context on a
background thread, with a recorder when the run is recorded;
:func:`lacking` says what a just-started node has not yet shown in the ROS
graph or on its topics.
"""

import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from dynsim_ros.nodes.common import shutdown
from dynsim_ros.nodes.lockstep import DurableSubscription, take_over_time_source
from dynsim_ros.runtime.clock import stamp_ns
from dynsim_ros.runtime.diagnostics import CONTROLLER, PLANT, SENSOR, SIGNAL, status_name
from dynsim_ros.runtime.topics import CLOCK, COMMAND, DIAGNOSTICS, MEASUREMENT, SETPOINT, STATE
import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

#: The record that keeps each role's statuses.
STATUS_RECORDS = {PLANT: 'diagnostics', SENSOR: 'sensor', CONTROLLER: 'controller',
                  SIGNAL: 'signal'}


class LoopRecords:
    """
    The samples of a loop's topics, as the monitor keeps them (no ROS calls).

    Each record is ``(arrival [s], value)``; the plant's state records are
    ``(stamp [s], value of the controlled output, arrival [s])``; the status
    records (``diagnostics`` for the plant, ``sensor``, ``controller``,
    ``signal``) are ``(arrival [s], level, message, {key: value})``.  Times
    are seconds since ``origin`` (system clock, ns).  :meth:`handlers` says
    which callback takes which topic: the monitor node subscribes them, and
    :mod:`dynsim_ros.loop.online.replay` feeds them the messages of a bag.
    """

    def __init__(self, scenario, origin):
        self.origin = origin
        self.scenario = scenario
        self.records = {'setpoint': [], 'measurement': [], 'command': [], 'output': [],
                        'disturbance': [], 'state': []}
        self.records.update({key: [] for key in STATUS_RECORDS.values()})
        self._statuses = {status_name(scenario.fqn(n.name), n.role): STATUS_RECORDS[n.role]
                          for n in scenario.nodes()}
        self._state_index = None

    def handlers(self):
        """Return ``{topic: (message type, callback(msg, info))}``, topics fully qualified."""
        scenario = self.scenario
        topics = {'setpoint': SETPOINT, 'measurement': MEASUREMENT, 'command': COMMAND,
                  'output': scenario.controlled_output}
        if scenario.disturbance_input:
            topics['disturbance'] = scenario.disturbance_input
        out = {f'{scenario.namespace}/{topic}': (
            'std_msgs/msg/Float64', lambda msg, info, key=key: self._on_value(key, msg, info))
            for key, topic in topics.items()}
        out[f'{scenario.namespace}/{STATE}'] = ('sensor_msgs/msg/JointState', self._on_state)
        out[DIAGNOSTICS] = ('diagnostic_msgs/msg/DiagnosticArray', self._on_diagnostics)
        return out

    def _arrival(self, info):
        """Return a message's reception time [s since origin]."""
        stamp = info.get('received_timestamp') if isinstance(info, dict) else None
        if not stamp:
            stamp = time.time_ns()
        return (stamp - self.origin) * 1e-9

    def now(self):
        """Return the current time [s since origin]."""
        return (time.time_ns() - self.origin) * 1e-9

    def _on_value(self, key, msg, info):
        """Keep one Float64 sample."""
        self.records[key].append((self._arrival(info), float(msg.data)))

    def _on_state(self, msg, info):
        """Keep the controlled output from the plant's stamped state."""
        if self._state_index is None:
            names = list(msg.name)
            if self.scenario.controlled_output not in names:
                self._state_index = -1
            else:
                self._state_index = names.index(self.scenario.controlled_output)
        stamp = stamp_ns(msg.header.stamp)
        value = (float(msg.position[self._state_index]) if self._state_index >= 0
                 else math.nan)
        self.records['state'].append(((stamp - self.origin) * 1e-9, value, self._arrival(info)))

    def _on_diagnostics(self, msg, info):
        """Keep the statuses of the scenario's nodes."""
        for status in msg.status:
            key = self._statuses.get(status.name)
            if key is None:
                continue
            level = status.level[0] if isinstance(status.level, bytes) else int(status.level)
            values = {kv.key: kv.value for kv in status.values}
            self.records[key].append((self._arrival(info), level, status.message, values))


class Monitor(LoopRecords, Node):
    """
    The recorder: subscribes to the loop's topics and keeps every sample.

    See :class:`LoopRecords`.  With a ``recorder``
    (:class:`dynsim_ros.nodes.recorder.Recorder`) the monitor takes its
    messages from the recorder's subscriptions, so a bag holds exactly the
    messages and reception times that the live report is computed from.

    With ``sim_time`` the times are the monitor's simulated clock
    (``/clock``, from 0).  With ``lockstep`` the value topics are durable
    subscriptions of its own (:mod:`dynsim_ros.nodes.lockstep`), so no early
    message is lost and the loop can give each one its instant by count;
    :attr:`wall` keeps their wall arrivals and those of the ticks.
    """

    def __init__(self, scenario, context, origin, recorder=None, sim_time=False,
                 lockstep=False):
        Node.__init__(self, 'loop_monitor', namespace=scenario.namespace, context=context,
                      parameter_overrides=[Parameter('use_sim_time', value=sim_time)])
        LoopRecords.__init__(self, scenario, 0 if sim_time else origin)
        self.sim_time = sim_time
        #: Lockstep: when each tick and message was sent [s, system clock, from its source
        #: timestamp: the monitor's own delays do not count], for the hops.
        self.wall = {'clock': []}
        self._durable = []
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        types = {'std_msgs/msg/Float64': Float64, 'sensor_msgs/msg/JointState': JointState,
                 'diagnostic_msgs/msg/DiagnosticArray': DiagnosticArray}
        # The controlled output's own topic when the state messages carry it: the trace
        # takes it from those (online._trace), so in lockstep it is not taken twice.
        redundant = (f'{scenario.namespace}/{scenario.controlled_output}'
                     if lockstep and recorder is None
                     and scenario.controlled_output in scenario.plant_model().state_names
                     else None)
        for topic, (type_name, callback) in self.handlers().items():
            if topic == redundant:
                continue
            counted = lockstep and topic != '/diagnostics'
            if recorder is not None:
                recorder.add(topic, type_name)
                if not counted:
                    recorder.listen(topic, callback)
            if counted:
                key = topic.rsplit('/', 1)[1]
                self.wall[key] = []
                self._durable.append(DurableSubscription(
                    self, types[type_name], topic,
                    lambda msg, info, key=key, callback=callback: self._on_counted(
                        key, msg, info, callback)))
            elif recorder is None:
                self.create_subscription(types[type_name], topic, callback, qos)
        if lockstep:
            set_time = take_over_time_source(self)

            def on_tick(msg, info):
                self.wall['clock'].append(_sent(info))
                set_time(msg)
            self._durable.append(DurableSubscription(self, Clock, CLOCK, on_tick))

    def _on_counted(self, key, msg, info, callback):
        """Keep a lockstep message and when it was sent."""
        self.wall[key].append(_sent(info))
        callback(msg, None)

    def _arrival(self, info):
        """Return a message's arrival [s]: simulated time when clocked."""
        if self.sim_time:
            return self.get_clock().now().nanoseconds * 1e-9
        return LoopRecords._arrival(self, info)

    def now(self):
        """Return the current time [s]: simulated time when clocked."""
        if self.sim_time:
            return self.get_clock().now().nanoseconds * 1e-9
        return LoopRecords.now(self)

    def has(self, kind, topic, node_name):
        """Return whether the graph shows ``node_name`` of the scenario on ``topic``."""
        full = topic if topic.startswith('/') else f'{self.scenario.namespace}/{topic}'
        infos = (self.get_publishers_info_by_topic(full) if kind == 'pub'
                 else self.get_subscriptions_info_by_topic(full))
        return any(i.node_name == node_name and i.node_namespace == self.scenario.namespace
                   for i in infos)


def _sent(info):
    """Return when a message was published [s, system clock] (its arrival if unknown)."""
    stamp = info.get('source_timestamp') if info else None
    return stamp * 1e-9 if stamp else time.time()


def lacking(monitor, scenario, launch, clock_paused=False):
    """
    Return what a just-started node still lacks ('' when it is connected).

    Under a paused clock nothing is published yet: only the graph counts,
    the node's ``/clock`` subscription included.
    """
    rec = monitor.records
    output = scenario.controlled_output
    checks = {
        PLANT: [('pub', STATE), ('pub', output), ('sub', COMMAND)]
        + ([('sub', scenario.disturbance_input)] if scenario.disturbance_input else []),
        SENSOR: [('sub', output), ('pub', MEASUREMENT)],
        CONTROLLER: [('sub', MEASUREMENT), ('pub', COMMAND)],
        SIGNAL: [('pub', scenario.disturbance_input)],
    }[launch.role]
    if clock_paused:
        checks.append(('sub', '/clock'))
    for kind, topic in checks:
        if not monitor.has(kind, topic, launch.name):
            return f"its {'publisher' if kind == 'pub' else 'subscription'} on '{topic}'"
    if clock_paused:
        return ''
    first = {PLANT: ['state'], SENSOR: ['measurement'],
             CONTROLLER: ['command', 'setpoint'], SIGNAL: ['disturbance']}[launch.role]
    for key in first:
        if not rec[key]:
            return f"its first '{key}' message"
    return ''


class MonitorThread:
    """
    A :class:`Monitor` in its own rclpy context, spun on a daemon thread.

    Parameters
    ----------
    scenario : dynsim_ros.loop.scenario.Scenario
        What to record.
    origin : int
        System-clock time [ns] that the records' times count from.
    writer : dynsim_ros.recording.bag.BagWriter, optional
        Also record every topic of the scenario's namespace, ``/diagnostics``
        and ``/clock`` into this bag, through a
        :class:`~dynsim_ros.nodes.recorder.Recorder` that feeds the monitor.
    sim_time, lockstep : bool
        Record in simulated time; count every lockstep message (see :class:`Monitor`).
    extra : callable, optional
        ``extra(context)`` returns another node of the runner to spin with
        the monitor (the external controller's setpoint source).

    """

    def __init__(self, scenario, origin, writer=None, sim_time=False, lockstep=False,
                 extra=None):
        self.context = Context()
        # No rclpy signal handlers: they would shut this context down under the
        # runner, which needs it to stop the nodes; the runner handles the signals.
        rclpy.init(args=[], context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.recorder = None
        if writer is not None:
            from dynsim_ros.nodes.recorder import Recorder
            self.recorder = Recorder(writer, [DIAGNOSTICS], scenario.namespace,
                                     context=self.context, name='loop_recorder')
        self.monitor = Monitor(scenario, self.context, origin, self.recorder, sim_time,
                               lockstep)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.monitor)
        self.extra = extra(self.context) if extra is not None else None
        if self.extra is not None:
            self.executor.add_node(self.extra)
        if self.recorder is not None:
            self.executor.add_node(self.recorder)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        """Spin the monitor until shutdown."""
        try:
            self.executor.spin()
        except (ExternalShutdownException, KeyboardInterrupt):
            pass

    def shutdown(self):
        """Stop spinning, destroy the monitor and shut its context down."""
        try:
            self.executor.shutdown(timeout_sec=2.0)
        finally:
            self.thread.join(timeout=2.0)
            if self.recorder is not None:
                self.recorder.destroy_node()
            if self.extra is not None:
                self.extra.destroy_node()
            self.monitor.destroy_node()
            shutdown(self.context)
