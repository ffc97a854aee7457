"""What starts a sample of the sensor node or a computation of the controller node."""

from dynsim_ros.params.spec import Param

#: ``timer``: every ``sample_time`` on the node clock; ``event``: each new input sample.
TRIGGERS = ('timer', 'event')


def trigger_parameter(action, event):
    """
    Return the spec of a node's read-only ``trigger`` parameter.

    Parameters
    ----------
    action : str
        What the trigger starts, e.g. ``'a sample'``.
    event : str
        What ``event`` reacts to, e.g. ``'each input sample'``.

    """
    return Param('trigger', TRIGGERS[0], f"what starts {action}: 'timer' (every sample_time "
                 f"on the node clock) or 'event' ({event}; sample_time must then be that "
                 'period: the node measures it and warns when it is not)', kind='str',
                 choices=TRIGGERS, read_only=True)


def event_triggered(values) -> bool:
    """Return whether a node's parameter values (a scenario block) set ``trigger: event``."""
    return values.get('trigger', TRIGGERS[0]) == TRIGGERS[1]
