"""Settings of the controller node besides the controller's own parameters, ROS-free."""

from dynsim_ros.control import controller_class, CONTROLLER_TYPES
from dynsim_ros.numerics.signals import FORMS, Signal
from dynsim_ros.params.spec import Param, ParameterError
from dynsim_ros.settings.trigger import trigger_parameter

#: The controller type, read first (it decides the other parameters).
TYPE_PARAMETER = Param('type', 'pid', 'Controller type', kind='str',
                       choices=tuple(CONTROLLER_TYPES), read_only=True)

#: Parameters of the node itself besides ``type`` (the controller's come first).
NODE_PARAMETERS = (
    Param('setpoint_profile', '', 'Setpoint SPEC of the time since start (const:V, '
          "step:V0,V1,T_STEP, ramp:V0,SLOPE, sine:OFFSET,AMPLITUDE,FREQ_HZ); '' = take the "
          'setpoint from the setpoint topic', kind='str'),
    Param('initial_setpoint', 0.0, 'Setpoint until the first setpoint message arrives'),
    Param('measurement_timeout', 0.0,
          'Age after which the last measurement is stale (0 = never stale)', unit='s',
          minimum=0.0),
    Param('stale_action', 'failsafe', 'What to publish while the measurement is stale: the '
          'last command (hold) or failsafe_command', kind='str', choices=('hold', 'failsafe')),
    Param('failsafe_command', 0.0, 'Command before the first measurement and, with '
          'stale_action failsafe, while the measurement is stale'),
    trigger_parameter('a computation', 'each new measurement; while none comes or it is '
                      'stale, the sample_time timer still publishes the failsafe or held '
                      'command'),
)


def all_parameters(type_name):
    """
    Return every parameter a controller node of ``type_name`` declares.

    ``type`` first, then the controller's, then the node's.

    Raises
    ------
    ValueError
        For an unknown type; the message lists the valid types.

    """
    return (TYPE_PARAMETER,) + tuple(controller_class(type_name).parameters) + NODE_PARAMETERS


def setpoint_signal(spec):
    """
    Return the Signal of a ``setpoint_profile`` value, or None when it is empty.

    Raises
    ------
    dynsim_ros.params.spec.ParameterError
        Naming ``setpoint_profile`` when ``spec`` is not empty nor a valid SPEC.

    """
    if not spec.strip():
        return None
    try:
        return Signal(spec)
    except ValueError:
        raise ParameterError('setpoint_profile', spec,
                             f"'' (use the setpoint topic) or {FORMS}") from None
