"""Sensor models (lag, noise, bias, quantization, limits, delay, dropout), ROS-free."""
