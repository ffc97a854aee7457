"""Real-time runtime, ROS-free: frame scheduling, input streams, timing statistics, health."""
