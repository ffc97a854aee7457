"""Discrete controllers (PID, lead-lag, transfer function), ROS-free."""
