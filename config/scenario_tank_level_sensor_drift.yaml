# Closed-loop scenario 'tank_level_sensor_drift': the level control of
# scenario_tank.yaml (its base: same nodes, parameters and namespace /tank) with a
# level sensor that drifts by +5 mm/s for 4 s, from 6 s after the setpoint step (when
# the loop has settled at 0.2 m).  The controller believes the level rises and closes
# the valve, so the true level sinks by up to about 2 cm; once the sensor is repaired
# the loop returns to 0.2 m.  The report gives the largest level error while the
# sensor drifts and the time back into the settling band after it ends.
#
# Run it with `loop tank_level_sensor_drift` (real time) or with --offline.
dynsim_loop:
  ros__parameters:
    base: tank
    description: level control of the lab tank with its level sensor drifting for 4 s
    duration: 20.0
    faults:
      level_drift:
        node: sensor
        fault: drift
        params:
          fault_drift_rate: 0.005
        start: 6.0
        end: 10.0
