"""
The recorder: an rclpy node that writes the topics it hears to a bag.

It subscribes with ``raw=True`` (the bytes as the publisher serialised
them), writes the reception time as ``log_time`` and the send time as
``publish_time``, finds its topics in the ROS graph as they appear
(:meth:`Recorder.wants` says which), and hands messages to listeners
(:meth:`Recorder.listen`), so an in-process monitor sees exactly what is
recorded.  Manual: ``doc/recording.md``.
"""

import importlib
import time

from dynsim_ros.nodes import service_calls
from dynsim_ros.recording.bag import qos_dict
from dynsim_ros.runtime import topics
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

#: How often the ROS graph is searched for new topics [s].
DISCOVERY_PERIOD = 0.2
#: Subscription queue depth.
DEPTH = 1000
#: The simulated-time topic, recorded whenever it exists.
CLOCK_TOPIC = topics.CLOCK


def fetch_parameters(node, fqn, timeout=2.0):
    """
    Return ``{name: value}`` of every parameter of the node ``fqn``, as it applies them.

    Asks the node's ``list_parameters`` and ``get_parameters`` services from
    ``node`` (whose executor must be spinning in another thread).  Returns
    None when the node does not answer within ``timeout`` seconds per call.
    """
    from rcl_interfaces.srv import GetParameters, ListParameters
    from rclpy.parameter import parameter_value_to_python

    def call(srv, name, request):
        """Call one service and wait for its answer, or return None."""
        client = node.create_client(srv, f'{fqn}/{name}')
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                return None
            try:
                return service_calls.call(lambda: client.call_async(request), time.sleep,
                                          timeout, f'{fqn}/{name}', resend=timeout / 4)
            except TimeoutError:
                return None
        finally:
            node.destroy_client(client)
    listed = call(ListParameters, 'list_parameters', ListParameters.Request())
    if listed is None:
        return None
    names = sorted(listed.result.names)
    got = call(GetParameters, 'get_parameters', GetParameters.Request(names=names))
    if got is None:
        return None
    return {name: parameter_value_to_python(value) for name, value in zip(names, got.values)}


def message_class(type_name):
    """
    Return the Python class of ``pkg/msg/Name``.

    Raises
    ------
    LookupError
        When the package or the type is not installed.

    """
    parts = type_name.split('/')
    if len(parts) != 3:
        raise LookupError(f"'{type_name}' is not a message type name (pkg/msg/Name)")
    try:
        module = importlib.import_module(f'{parts[0]}.{parts[1]}')
        return getattr(module, parts[2])
    except (ImportError, AttributeError):
        raise LookupError(f"message type '{type_name}' is not installed") from None


def _policy_name(value):
    """Return a QoS policy value as rosbag2 spells it (``reliable``, ``best_effort``)."""
    return getattr(value, 'name', str(value)).lower()


def resolve(topic, namespace):
    """Return ``topic`` fully qualified, a relative one within ``namespace``."""
    if topic.startswith('/'):
        return topic
    base = namespace.rstrip('/') if namespace else ''
    return f'{base}/{topic}'


class Recorder(Node):
    """
    Record topics into a :class:`dynsim_ros.recording.bag.BagWriter`.

    Parameters
    ----------
    writer : dynsim_ros.recording.bag.BagWriter
        Where the messages go.
    topics : sequence of str, optional
        Topics to record (relative ones within ``namespace``).
    namespace : str, optional
        Record every topic under it.
    context : rclpy.context.Context, optional
        The rclpy context.
    name : str, optional
        Node name.

    """

    def __init__(self, writer, topics=(), namespace=None, context=None, name='recorder'):
        super().__init__(name, context=context, start_parameter_services=False)
        self.writer = writer
        self.namespace = namespace.rstrip('/') if namespace else None
        self.wanted = {resolve(t, self.namespace) for t in topics}
        self._recorded = {}
        self._listeners = {}
        self.failed = {}
        self.discover()
        self.create_timer(DISCOVERY_PERIOD, self.discover)
        self.create_timer(writer.flush_period, self._flush_due)

    def wants(self, topic):
        """Return whether ``topic`` is to be recorded."""
        if topic == CLOCK_TOPIC or topic in self.wanted:
            return True
        if self.namespace:
            return topic.startswith(self.namespace + '/')
        if self.wanted:
            return False
        return not any(part.startswith('_') for part in topic.split('/'))

    def listen(self, topic, callback):
        """Call ``callback(msg, info)`` for every message recorded on ``topic``."""
        self._listeners.setdefault(resolve(topic, self.namespace), []).append(callback)

    def add(self, topic, type_name):
        """Subscribe to ``topic`` of ``type_name`` now (before its publisher exists)."""
        self._subscribe(resolve(topic, self.namespace), type_name)

    def discover(self):
        """Subscribe to every wanted topic in the graph not yet recorded."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or topic in self.failed or not self.wants(topic):
                continue
            if len(types) != 1:
                self._fail(topic, f'it has {len(types)} types ({", ".join(types)})')
                continue
            self._subscribe(topic, types[0])

    def _fail(self, topic, why):
        """Note (and log once) a topic that cannot be recorded."""
        self.failed[topic] = why
        self.get_logger().warning(f"not recording '{topic}': {why}")

    def _qos(self, topic):
        """Return the subscription QoS and the offered profiles of the publishers."""
        infos = self.get_publishers_info_by_topic(topic)
        offered = [qos_dict(_policy_name(i.qos_profile.reliability),
                            _policy_name(i.qos_profile.durability),
                            int(i.qos_profile.depth), _policy_name(i.qos_profile.history))
                   for i in infos]
        best_effort = any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
                          for i in infos)
        latched = bool(infos) and all(
            i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
            reliability=(ReliabilityPolicy.BEST_EFFORT if best_effort
                         else ReliabilityPolicy.RELIABLE),
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                        else DurabilityPolicy.VOLATILE))
        return qos, offered

    def _subscribe(self, topic, type_name):
        """Create the raw subscription of one topic and its channel in the bag."""
        if topic in self._recorded:
            return
        try:
            cls = message_class(type_name)
            qos, offered = self._qos(topic)
            self.writer.add_topic(topic, type_name, offered)
        except LookupError as err:
            self._fail(topic, str(err))
            return
        self._recorded[topic] = self.create_subscription(
            cls, topic, lambda data, info, topic=topic, cls=cls: self._on_message(
                topic, cls, data, info), qos, raw=True)

    def _on_message(self, topic, cls, data, info):
        """Write one message; hand it to the topic's listeners."""
        received = info.get('received_timestamp') or time.time_ns()
        sent = info.get('source_timestamp') or received
        self.writer.write(topic, data, received, sent)
        listeners = self._listeners.get(topic)
        if listeners:
            msg = deserialize_message(data, cls)
            for callback in listeners:
                callback(msg, info)

    def _flush_due(self):
        """Flush the chunk in progress (so a quiet bag is on disk too)."""
        if not self.writer.closed:
            self.writer.flush()
