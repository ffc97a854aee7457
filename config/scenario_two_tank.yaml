# Closed-loop scenario 'two_tank': level control of tank 2 of the lab-scale interacting
# tanks (two_tank_lab.yaml: two 0.01 m^2 columns, R12 = 200 s/m^2, R2 = 400 s/m^2, time
# constants 9.1 s and 0.88 s) through the inflow valve of tank 1 (0..1 L/s).  Tank 2
# has no valve of its own, so the controller acts through tank 1: a second-order lag
# with a steady-state gain H2/F1 = R2 = 400 m per m^3/s.  The level setpoint of tank 2
# steps from 0 (both tanks empty) to 0.1 m five seconds after the controller starts;
# 0.25 L/s holds it (then H1 = 0.15 m).  Spec: overshoot < 5 %, settling time < 25 s
# (2 % band), steady-state error < 2 %, the valve within [0, 1e-3] m^3/s.
#
# Nodes run in the namespace /two_tank: /two_tank/command (remapped onto the plant's
# inflow1 input), /two_tank/level2 (a state, also in /two_tank/state),
# /two_tank/measurement, /two_tank/setpoint.  Start with `loop two_tank`; reference of
# every key: doc/scenario.md.
/two_tank/two_tank:
  ros__parameters:
    area1: 0.01
    area2: 0.01
    resistance12: 200.0
    resistance2: 400.0
    coupling: interacting
    initial_level1: 0.0
    initial_level2: 0.0
    integrator: rk4
    input_policy: hold
    step_size: 0.01
    input_timeout: 0.5
    diagnostics_period: 0.5
    failsafe_inputs: [0.0, 0.0]
/two_tank/sensor:
  ros__parameters:
    # Level sensor on tank 2: 0.1 s lag, 0.5 mm noise, cannot read below empty.
    sample_time: 0.05
    time_constant: 0.1
    noise_stddev: 0.0005
    seed: 17
    min_value: 0.0
/two_tank/controller:
  ros__parameters:
    # PI with conditional integration (the valve saturates while filling), tuned offline
    # (loop two_tank --offline): about 2 % overshoot, settled within 2 % in about 12 s.
    # kp [m^3/s per m], ki [m^3/s per m s].
    type: pid
    sample_time: 0.05
    kp: 0.015
    ki: 0.0025
    kd: 0.0
    anti_windup: conditional
    output_min: 0.0
    output_max: 0.001
    setpoint_profile: 'step:0.0,0.1,5.0'
    measurement_timeout: 0.5
    stale_action: failsafe
    failsafe_command: 0.0
# Settings of the `loop` runner (no node has this name; ROS ignores the block).
dynsim_loop:
  ros__parameters:
    description: level control of tank 2 of two interacting tanks through the inflow to tank 1
    plant: two_tank
    command_input: inflow1
    controlled_output: level2
    duration: 30.0
    settling_threshold: 0.02
    spec:
      overshoot_max: 5.0
      settling_time_max: 25.0
      steady_state_error_max: 2.0
      command_min: 0.0
      command_max: 0.001
