"""Sensor models (lag, noise, bias, quantization, limits, delay, dropout), ROS-free."""

from dynsim_ros.sensors.sensor_model import SensorLag, SensorModel

__all__ = ['SensorLag', 'SensorModel']
