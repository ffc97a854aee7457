"""Console entry points that need no ROS graph (``simulate``, ``loop``)."""
