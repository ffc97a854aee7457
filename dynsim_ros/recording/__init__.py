"""
Recording runs as rosbag2 bags in MCAP storage, and reading them back.

- :mod:`dynsim_ros.recording.msgdefs`: ``ros2msg`` message definitions and
  type hashes from the ``.msg`` files of the ament index (ROS-free).
- :mod:`dynsim_ros.recording.bag`: the bag writer (a directory with
  ``metadata.yaml`` and one ``.mcap`` file) and reader (ROS-free).
- :mod:`dynsim_ros.nodes.recorder`: the rclpy node that subscribes to
  topics with ``raw=True`` and writes what arrives.
"""
