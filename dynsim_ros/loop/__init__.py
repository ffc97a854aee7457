"""
Closed-loop scenarios, one subpackage per concern, in import order.

- :mod:`dynsim_ros.loop.scenario`: scenario files (the nodes' parameters and the
  runner's ``dynsim_loop`` settings), their scheduled faults, the clock plan of
  a run (``clocked``).
- :mod:`dynsim_ros.loop.judging`: the recorded signals, step metrics and
  requirement verdicts, real-time health, the verdict of an online run.
- :mod:`dynsim_ros.loop.output`: the text report, ``--csv``/``--json``, figures.
- :mod:`dynsim_ros.loop.offline`: the loop with the core objects and no ROS, as
  fast as it can run, with a stated transport model.
- :mod:`dynsim_ros.loop.online`: the nodes as processes over ROS 2 topics, and
  a recorded run judged again, what a launch file starts (the only subpackage
  that imports ROS).
"""
