"""dynsim_ros: real-time simulated plants for ROS 2 with a ROS-free core."""
