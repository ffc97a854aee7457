"""Fault injection, ROS-free: actuator faults (plant inputs) and sensor faults."""

from dynsim_ros.faults.actuator import ACTUATOR_FAULTS, actuator_parameters, ActuatorFault
from dynsim_ros.faults.sensor import SENSOR_FAULT_PARAMETERS, SENSOR_FAULTS, SensorFault

__all__ = ['ACTUATOR_FAULTS', 'ActuatorFault', 'actuator_parameters', 'SENSOR_FAULTS',
           'SENSOR_FAULT_PARAMETERS', 'SensorFault']
