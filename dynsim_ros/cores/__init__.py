"""ROS-free cores: the whole behaviour of each node kind, which its node adapts to ROS."""
