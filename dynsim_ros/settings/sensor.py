"""Settings of the sensor node besides the sensor model's own parameters, ROS-free."""

from dynsim_ros.params.spec import Param
from dynsim_ros.sensors.sensor_model import SensorModel
from dynsim_ros.settings.trigger import trigger_parameter

#: Parameters of the node itself (the sensor model's come first).
NODE_PARAMETERS = (
    Param('stale_timeout', 0.0, 'input older than this is reported stale '
          '(0 = three sample times)', unit='s', minimum=0.0),
    trigger_parameter('a sample', 'each new input sample, e.g. each plant frame'),
)


def all_parameters():
    """Return every parameter the sensor node declares: the model's, then the node's."""
    return tuple(SensorModel.parameters) + NODE_PARAMETERS
