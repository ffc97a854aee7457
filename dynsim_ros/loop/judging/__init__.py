"""
Judging a closed-loop run, without ROS.

- :mod:`~dynsim_ros.loop.judging.traces`: the recorded signals of a run.
- :mod:`~dynsim_ros.loop.judging.evaluation`: step metrics and requirement verdicts.
- :mod:`~dynsim_ros.loop.judging.health`: real-time health and latencies of an
  online run from its records.
- :mod:`~dynsim_ros.loop.judging.verdict`: ``judge()``: the trace and health of a
  finished online run, live or read back from a bag.
"""
