"""
The loop online: the nodes as processes, over ROS 2 topics.

- :mod:`~dynsim_ros.loop.online.runner`: ``run()``: start, watch, stop (rclpy).
- :mod:`~dynsim_ros.loop.online.monitor`: the recorder node of a run (rclpy);
  its record keeping ``LoopRecords`` makes no ROS calls.
- :mod:`~dynsim_ros.loop.online.replay`: a run recorded in a bag, judged again (rclpy).
- :mod:`~dynsim_ros.loop.online.processes`: node executables as child processes.
- :mod:`~dynsim_ros.loop.online.external`: the setpoint source and the user's controller.
- :mod:`~dynsim_ros.loop.online.launching`: what a launch file starts, and its
  arguments (imports launch and launch_ros on use).
- :mod:`~dynsim_ros.loop.online.domains`: free ROS domains taken with lock files.
- :mod:`~dynsim_ros.loop.online.loop_run`: one ``loop`` run as a child process,
  its ``--json`` and ``--csv`` read back (``dynsim_ros.testing.run_loop``).

This file imports nothing, so the ROS-free modules here load without rclpy.
"""
