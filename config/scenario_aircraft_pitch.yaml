# Closed-loop scenario 'aircraft_pitch': pitch attitude hold of the jet of
# aircraft_pitch.yaml (University of Michigan linearised longitudinal model,
# theta/delta = (1.151 s + 0.1774) / (s^3 + 0.739 s^2 + 0.921 s)) with its elevator
# actuator (0.05 s lag, +-0.35 rad) and an attitude sensor in the loop.  The pitch
# command steps by 0.2 rad five seconds after the controller starts.  Spec (the
# tutorial's): overshoot < 10 %, rise time < 2 s, settling time < 10 s (2 % band),
# steady-state error < 2 %.
#
# Nodes run in the namespace /aircraft_pitch: /aircraft_pitch/command (remapped onto
# the plant's elevator_cmd input), /aircraft_pitch/pitch, /aircraft_pitch/measurement,
# /aircraft_pitch/setpoint, /aircraft_pitch/state.
/aircraft_pitch/aircraft_pitch:
  ros__parameters:
    airframe_a: [-0.313, 56.7, 0.0, -0.0139, -0.426, 0.0, 0.0, 56.7, 0.0]
    airframe_b: [0.232, 0.0203, 0.0]
    actuator_time_constant: 0.05
    elevator_limit: 0.35
    initial_alpha: 0.0
    initial_pitch_rate: 0.0
    initial_pitch: 0.0
    integrator: rk4
    input_policy: hold
    step_size: 0.01
    input_timeout: 0.5
    diagnostics_period: 0.5
    failsafe_inputs: [0.0]
/aircraft_pitch/sensor:
  ros__parameters:
    # Attitude sensor: 0.02 s lag, 0.2 mrad noise.
    sample_time: 0.02
    time_constant: 0.02
    noise_stddev: 0.0002
    seed: 11
/aircraft_pitch/controller:
  ros__parameters:
    # 2-DOF PID tuned offline (loop --offline aircraft_pitch): the derivative acts on
    # the measured pitch through a 0.05 s filter, and the proportional term sees only
    # 0.2 of the setpoint, so a step does not saturate the elevator and the slow mode
    # of the airframe's zero at -0.154 rad/s is not excited much.  Small-signal phase
    # margin about 42 degrees with 0.04 s of loop delay.
    type: pid
    sample_time: 0.02
    kp: 3.8
    ki: 3.2
    kd: 2.2
    derivative_time_constant: 0.05
    setpoint_weight_p: 0.2
    setpoint_weight_d: 0.0
    output_min: -0.35
    output_max: 0.35
    setpoint_profile: 'step:0.0,0.2,5.0'
    measurement_timeout: 0.5
    stale_action: failsafe
    failsafe_command: 0.0
# Settings of the `loop` runner (no node has this name; ROS ignores the block).
dynsim_loop:
  ros__parameters:
    description: pitch attitude hold with elevator actuator and attitude sensor
    plant: aircraft_pitch
    command_input: elevator_cmd
    controlled_output: pitch
    duration: 15.0
    settling_threshold: 0.02
    spec:
      overshoot_max: 10.0
      rise_time_max: 2.0
      settling_time_max: 10.0
      steady_state_error_max: 2.0
