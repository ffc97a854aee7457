"""
Closed-loop scenarios: configuration, offline runner, online runner, report.

- :mod:`dynsim_ros.loop.scenario`: load ``config/scenario_<name>.yaml`` (the
  nodes' parameters and the runner's ``dynsim_loop`` settings), the nodes,
  namespace and remaps of a scenario, its step.
- :mod:`dynsim_ros.loop.offline`: the same loop with the core objects and no
  ROS, as fast as possible, with a stated transport model.
- :mod:`dynsim_ros.loop.online`: the nodes as processes in real time,
  recorded over topics (imports rclpy), with
  :mod:`dynsim_ros.loop.processes` (the node processes) and
  :mod:`dynsim_ros.loop.monitor` (the rclpy recorder).
- :mod:`dynsim_ros.loop.health`: real-time health and latencies of an
  online run from its records (numpy only).
- :mod:`dynsim_ros.loop.traces`: the recorded signals of a run.
- :mod:`dynsim_ros.loop.evaluation`: step metrics and requirement verdicts.
- :mod:`dynsim_ros.loop.report`: the text report.
- :mod:`dynsim_ros.loop.plots`: figures of a run (matplotlib, no ROS).
- :mod:`dynsim_ros.loop.replay`: a run recorded in a bag, judged again with the
  online runner's code (deserialises with rclpy).

Only :mod:`dynsim_ros.loop.online`, :mod:`dynsim_ros.loop.monitor` and
:mod:`dynsim_ros.loop.replay` need ROS;
nothing here imports them.
"""
