"""
The parameter base, the bottom layer: it imports nothing of dynsim_ros.

- :mod:`dynsim_ros.params.spec`: :class:`~dynsim_ros.params.spec.Param` (one spec
  per parameter: type, range, unit, one clear error), ``lookup()`` of a
  registry entry by name, ``validate_all()``.
- :mod:`dynsim_ros.params.paramfile`: ROS 2 parameter files read the way rcl
  reads them.
"""
