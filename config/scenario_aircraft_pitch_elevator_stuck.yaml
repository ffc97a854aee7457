# Closed-loop scenario 'aircraft_pitch_elevator_stuck': the pitch hold of
# scenario_aircraft_pitch.yaml (its base: same nodes, parameters and namespace
# /aircraft_pitch) with the elevator actuator stuck for 2 s, from 1 s after the pitch
# command steps by 0.2 rad: the elevator holds the deflection it had then, whatever
# the controller commands.  The report gives the largest pitch error while it is stuck
# and how long the loop takes to settle again once it is freed.
#
# Run it with `loop aircraft_pitch_elevator_stuck` (real time) or with --offline.
dynsim_loop:
  ros__parameters:
    base: aircraft_pitch
    description: pitch attitude hold with the elevator stuck for 2 s after the step
    duration: 15.0
    faults:
      elevator_stuck:
        node: plant
        input: elevator_cmd
        fault: stuck
        start: 1.0
        end: 3.0
