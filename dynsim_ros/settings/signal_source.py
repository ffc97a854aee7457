"""Settings of the signal node, ROS-free."""

from dynsim_ros.numerics.signals import FORMS, Signal
from dynsim_ros.params.spec import Param, ParameterError

#: Parameters of the signal node.
NODE_PARAMETERS = (
    Param('profile', 'const:0', f'Signal SPEC of the time since start: {FORMS}', kind='str'),
    Param('sample_time', 0.01, 'Publishing period', unit='s', minimum=0.0, min_exclusive=True,
          read_only=True),
)


#: Default value of each parameter.
DEFAULTS = {spec.name: spec.default for spec in NODE_PARAMETERS}


def all_parameters():
    """Return every parameter the signal node declares."""
    return NODE_PARAMETERS


def profile_signal(spec):
    """
    Return the :class:`~dynsim_ros.numerics.signals.Signal` of a ``profile`` value.

    Raises
    ------
    dynsim_ros.params.spec.ParameterError
        Naming ``profile`` when ``spec`` is not a valid SPEC.

    """
    try:
        return Signal(spec)
    except ValueError:
        raise ParameterError('profile', spec, FORMS) from None
