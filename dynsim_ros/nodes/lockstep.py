"""
The lockstep side of our nodes: ``/clock`` tick by tick, inputs by count.

With ``lockstep: true`` (:data:`dynsim_ros.settings.clock.LOCKSTEP_PARAMETERS`)
a node does not act on ROS timers: it subscribes ``/clock`` itself
(reliable, so it sees every tick, the first one included), and each of its
own instants ``k * period`` after the first tick runs once, in order, as
soon as what it needs has arrived: for every input the samples its producer
made strictly before the instant (counted: the ``k``-th message of a
producer with stream ``TOPIC:PERIOD[:OFFSET]`` belongs to instant ``OFFSET +
k PERIOD``), and, for every ``lockstep_after`` stream due at the instant,
that stream's message of the instant.  Nothing blocks the executor: an
instant that cannot run yet runs from the callback of the message it was
waiting for.  A producer that feeds an external node announces each message
once it is in every reliable reader (:class:`DeliveryNotice`).  See
``doc/clock.md``.
"""

from collections import deque

from dynsim_ros.nodes.common import StartupError
from dynsim_ros.params.spec import ParameterError
from dynsim_ros.runtime.clock import CountedInput, NS, parse_streams, stamp_ns, TickQueue
from dynsim_ros.runtime.topics import CLOCK, delivered
from rclpy.clock import Clock as RclClock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

#: QoS of lockstep publishers and subscriptions: every message, in order, and the
#: history kept for a subscription that matches late (so none of the first is lost).
LOCKSTEP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: The same without the history, for a producer that keeps none (an external node).
VOLATILE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)

#: QoS of a lockstep publisher that feeds an external node: a history of one, so that
#: every message carries a heartbeat and each reader acknowledges it without waiting for
#: the writer's periodic heartbeat (Fast DDS: seconds; the reader answers after its
#: heartbeat response delay, 5 ms by default).  One message is in flight at a time.
DELIVERY_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: Wall period of the acknowledgement poll of a :class:`DeliveryNotice` [s].
DELIVERY_POLL_PERIOD = 0.0005

_NO_WAIT = Duration(nanoseconds=0)


class DurableSubscription:
    """
    A lockstep subscription: transient-local, volatile once a volatile publisher shows up.

    A transient-local subscription gets the messages a publisher of ours sent
    before the two matched; a publisher that keeps no history (an external
    node's, volatile) is incompatible with it, so on that event the
    subscription is made again volatile, which matches every publisher.
    """

    def __init__(self, node, msg_type, topic, callback):
        self._node = node
        self._args = (msg_type, topic, callback)
        self._timer = None
        self.volatile = False
        self.sub = node.create_subscription(
            msg_type, topic, callback, LOCKSTEP_QOS,
            event_callbacks=SubscriptionEventCallbacks(incompatible_qos=self._incompatible))

    def _incompatible(self, _event):
        """Schedule the switch to a volatile subscription (not inside the event)."""
        if not self.volatile and self._timer is None:
            self._timer = self._node.create_timer(
                0.0, self._switch, clock=RclClock(clock_type=ClockType.STEADY_TIME))

    def _switch(self):
        """Replace the subscription by a volatile one."""
        self._node.destroy_timer(self._timer)
        self._timer = None
        if self.volatile:
            return
        self.volatile = True
        self._node.destroy_subscription(self.sub)
        self.sub = self._node.create_subscription(*self._args, VOLATILE_QOS)


def publisher(node, msg_type, topic, qos, lockstep):
    """Return a publisher with ``qos``, or with :data:`LOCKSTEP_QOS` in lockstep."""
    return node.create_publisher(msg_type, topic, LOCKSTEP_QOS if lockstep else qos)


class DeliveryNotice:
    """
    Announce each message of a publisher once every reliable reader has it.

    After :meth:`sent` the publisher's acknowledgements are polled
    (``wait_for_all_acked`` with no wait, from a steady timer that runs only
    while a message is unacknowledged); once all are in, the message's
    instant [s after the start] goes out on ``delivered(topic)``
    (:func:`dynsim_ros.runtime.topics.delivered`), which the lockstep clock
    counts instead of ``topic``.  A reader acknowledges a message once it is
    in its history, whatever its executor is doing, so a node that takes the
    next ``/clock`` tick has the message ready to take in the same wait.

    Parameters
    ----------
    node : rclpy.node.Node
        The producer.
    pub : rclpy.publisher.Publisher
        Its publisher on ``topic`` (with :data:`DELIVERY_QOS`).
    topic : str
        The topic, as the node names it.

    """

    def __init__(self, node, pub, topic):
        self._pub = pub
        self._notice = node.create_publisher(Float64, delivered(topic), LOCKSTEP_QOS)
        self._pending = deque()
        self._timer = node.create_timer(DELIVERY_POLL_PERIOD, self._poll,
                                        clock=RclClock(clock_type=ClockType.STEADY_TIME))
        self._timer.cancel()

    def sent(self, elapsed):
        """Note a message of instant ``elapsed`` [ns after the start] just published."""
        self._pending.append(elapsed)
        if not self._poll():
            self._timer.reset()

    def restart(self):
        """Forget the unannounced messages (the clock started again)."""
        self._pending.clear()
        self._timer.cancel()

    def _poll(self):
        """Announce the pending messages if all are acknowledged; return whether they were."""
        if self._pending and not self._pub.wait_for_all_acked(_NO_WAIT):
            return False
        self._timer.cancel()
        while self._pending:
            self._notice.publish(Float64(data=self._pending.popleft() / NS))
        return True


def output(node, topic, qos, values):
    """
    Return ``(publisher, notice)`` of a node's ``Float64`` output ``topic``.

    ``values`` are the node's parameter values: with ``lockstep`` the
    publisher has :data:`LOCKSTEP_QOS`, and when ``lockstep_after`` names an
    external node's stream (the output feeds that node) :data:`DELIVERY_QOS`
    with a :class:`DeliveryNotice` (``notice``, else None); otherwise ``qos``.
    """
    if not values['lockstep']:
        return node.create_publisher(Float64, topic, qos), None
    if not values['lockstep_after']:
        return node.create_publisher(Float64, topic, LOCKSTEP_QOS), None
    pub = node.create_publisher(Float64, topic, DELIVERY_QOS)
    return pub, DeliveryNotice(node, pub, topic)


def subscription(node, msg_type, topic, callback, qos, lockstep):
    """Return a subscription with ``qos``, or a :class:`DurableSubscription` in lockstep."""
    if lockstep:
        return DurableSubscription(node, msg_type, topic, callback)
    return node.create_subscription(msg_type, topic, callback, qos)


def clock_ns(msg):
    """Return a ``rosgraph_msgs/Clock`` message's time [ns]."""
    return stamp_ns(msg.clock)


def _streams(values, name):
    """Return ``{topic: Stream}`` of a stream-list parameter, as a StartupError if bad."""
    try:
        return {s.topic: s for s in parse_streams(values[name], name)}
    except ValueError as err:
        raise StartupError(str(err)) from None


def lockstep_inputs(node, values, topics, every=True):
    """
    Return ``{topic: CountedInput}`` for a lockstep node's input ``topics``.

    With ``every`` false an input may have no stream: it has no producer in
    the loop (a plant input nobody drives) and is left out of the result.

    Raises
    ------
    StartupError
        Without ``use_sim_time``, or when ``lockstep_inputs`` lacks one of
        ``topics`` (with ``every``) or names another topic.

    """
    if not node.get_parameter('use_sim_time').value:
        raise StartupError(str(ParameterError(
            'lockstep', True, 'true only together with use_sim_time true')))
    streams = _streams(values, 'lockstep_inputs')
    for topic in topics if every else ():
        if topic not in streams:
            raise StartupError(str(ParameterError(
                'lockstep_inputs', list(values['lockstep_inputs']),
                f"a TOPIC:PERIOD[:OFFSET] for every input topic ({', '.join(topics)}); "
                f"'{topic}' is missing")))
    for topic in streams:
        if topic not in topics:
            raise StartupError(str(ParameterError(
                'lockstep_inputs', list(values['lockstep_inputs']),
                f"streams of the node's input topics only ({', '.join(topics) or 'none'})")))
    return {topic: CountedInput(streams[topic]) for topic in topics if topic in streams}


def take_over_time_source(node):
    """
    Remove rclpy's own ``/clock`` subscription of a node; return ``set_time(msg)``.

    rclpy's time source subscribes ``/clock`` (best effort, depth 1) for a
    node with ``use_sim_time``.  A lockstep node has a reliable ``/clock``
    subscription of its own that gets every tick; it calls ``set_time`` with
    each, which sets the node's clock, so that no tick is delivered twice.
    """
    for sub in list(node.subscriptions):
        if sub.topic_name == CLOCK and sub.qos_profile.reliability == \
                ReliabilityPolicy.BEST_EFFORT:
            node.destroy_subscription(sub)
    clock = node.get_clock()
    return lambda msg: clock.set_ros_time_override(Time.from_msg(msg.clock))


class Follower:
    """
    Run a node's own instants under a lockstep ``/clock``.

    Parameters
    ----------
    node : rclpy.node.Node
        The node.
    values : dict
        Its parameter values (``lockstep_after`` is read).
    period : int
        The node's own sample period [ns].
    ready : callable
        ``ready(elapsed)``: whether the instant ``elapsed`` [ns after the
        first tick] has what it needs (the node's counted inputs).
    act : callable
        ``act(elapsed)``: do the instant (sample, compute, publish).
    on_restart : callable, optional
        Called when the clock went backwards (the node starts again).

    """

    def __init__(self, node, values, period, ready, act, on_restart=None):
        self.node = node
        node.events_executor_ok = True
        self.queue = TickQueue(period)
        self._ready = ready
        self._act = act
        self._on_restart = on_restart
        self.after = {topic: CountedInput(stream)
                      for topic, stream in _streams(values, 'lockstep_after').items()}
        self._subs = [DurableSubscription(node, Float64, topic,
                                          lambda _msg, c=counted: self._seen(c))
                      for topic, counted in self.after.items()]
        self._subs.append(DurableSubscription(node, Clock, CLOCK, self._on_clock))
        self._set_time = take_over_time_source(node)

    @property
    def start(self):
        """Return the first tick's time [ns], or None before it."""
        return self.queue.start

    def _seen(self, counted):
        """Count an external node's output."""
        counted.add(None)
        self.run()

    def _on_clock(self, msg):
        """Set the node's time, queue the instants a tick makes due, run what can run."""
        self._set_time(msg)
        if self.queue.clock(clock_ns(msg)):
            for counted in self.after.values():
                counted.restart()
            if self._on_restart is not None:
                self._on_restart()
            self.node.get_logger().warning(
                f'the clock went back to {clock_ns(msg) * 1e-9:.9g} s: starting again')
        self.run()

    def run(self):
        """Run every pending instant whose inputs are in, in order."""
        while True:
            elapsed = self.queue.pending()
            if elapsed is None or not self._ready(elapsed):
                return
            if any(c.count < c.stream.due(elapsed) for c in self.after.values()
                   if c.stream.is_due(elapsed)):
                return
            self._act(elapsed)
            self.queue.finish()
