"""
The plant node's health as a ``diagnostic_msgs/msg/DiagnosticArray``.

The verdict comes from the ROS-free :func:`dynsim_ros.runtime.plant_health.assess`;
this module only formats values and fills in the message.
"""

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue


def text(value):
    """
    Return a diagnostics value as text.

    Floats get up to 6 significant digits (``inf`` for an infinite one),
    booleans ``true``/``false``, None ``n/a``; anything else ``str()``.
    """
    if value is None:
        return 'n/a'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return 'inf' if math.isinf(value) else f'{value:.6g}'
    return str(value)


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
        ``DiagnosticStatus`` level (OK, WARN, ERROR).
    message : str
        One-line summary.
    values : sequence of (str, object)
        Key and value pairs, formatted with :func:`text`.

    """
    status = DiagnosticStatus(
        level=bytes([level]), name=name, message=message, hardware_id=hardware_id,
        values=[KeyValue(key=key, value=text(value)) for key, value in values])
    array = DiagnosticArray(status=[status])
    array.header.stamp = stamp
    return array
