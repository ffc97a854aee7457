"""
What a run prints and writes, without ROS.

:mod:`~dynsim_ros.loop.output.report` (the text report),
:mod:`~dynsim_ros.loop.output.results` (``--csv`` and ``--json``),
:mod:`~dynsim_ros.loop.output.plots` (figures, matplotlib).
"""
