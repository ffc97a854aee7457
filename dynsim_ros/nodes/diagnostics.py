"""
A node's status on ``/diagnostics``, by the contract of :mod:`dynsim_ros.runtime.diagnostics`.

Every dynsim_ros node publishes through :class:`StatusPublisher`: one
``diagnostic_msgs/msg/DiagnosticArray`` with one status named
``<node fqn>: <role>``, values formatted by :func:`dynsim_ros.runtime.diagnostics.text`.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from dynsim_ros.runtime.diagnostics import status_name, text
from dynsim_ros.runtime.topics import DIAGNOSTICS as TOPIC


def diagnostic_array(stamp, name, hardware_id, level, message, values):
    """
    Return a DiagnosticArray with one status.

    Parameters
    ----------
    stamp : builtin_interfaces.msg.Time
        The array's header stamp.
    name, hardware_id : str
        Status name and hardware id.
    level : int
        Level (``OK``, ``WARN``, ``ERROR`` of :mod:`dynsim_ros.runtime.diagnostics`).
    message : str
        One-line summary.
    values : dict or sequence of (str, object)
        Keys and values, formatted with :func:`dynsim_ros.runtime.diagnostics.text`.

    """
    pairs = values.items() if isinstance(values, dict) else values
    status = DiagnosticStatus(
        level=bytes([int(level)]), name=name, message=message, hardware_id=hardware_id,
        values=[KeyValue(key=key, value=text(value)) for key, value in pairs])
    array = DiagnosticArray(status=[status])
    array.header.stamp = stamp
    return array


class StatusPublisher:
    """
    A node's one status on ``/diagnostics``.

    Parameters
    ----------
    node : rclpy.node.Node
        The publishing node; its fully qualified name names the status.
    role : str
        One of :data:`dynsim_ros.runtime.diagnostics.ROLES`.
    hardware_id : str, optional
        The status's hardware id (default: the node name).

    """

    def __init__(self, node, role, hardware_id=None):
        self._node = node
        self.name = status_name(node.get_fully_qualified_name(), role)
        self.hardware_id = node.get_name() if hardware_id is None else hardware_id
        self.publisher = node.create_publisher(DiagnosticArray, TOPIC, 10)

    def publish(self, level, message, values):
        """Publish one status stamped with the node clock's time."""
        stamp = self._node.get_clock().now().to_msg()
        self.publisher.publish(diagnostic_array(stamp, self.name, self.hardware_id, level,
                                                message, values))
