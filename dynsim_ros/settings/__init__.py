"""Settings: parameter specifications, ROS parameters files, and every node's settings."""
