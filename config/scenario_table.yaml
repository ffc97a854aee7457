# Closed-loop scenario 'table': active isolation of the table suspension of
# Klee & Allen example 2.2 (table_example_2_2.yaml: m = 18.12907 kg,
# k = 656.7256 N/m, c = 58.37561 N s/m) against a 12 lbf = 53.37866 N step force on
# its disturbance input.  A force actuator (the plant's force input) driven by a PID
# on the measured position holds the table at its equilibrium.  Passive, the step
# gives x(inf) = 0.0813 m and a peak of 0.1153 m (zeta = 0.2675); spec: the
# controller cuts the peak displacement by at least 3x.
#
# The disturbance peaks about 0.25 s after the step, so sensor and controller run at
# 100 Hz, the plant's own rate: at 50 Hz the worst-case transport delay of the loop
# leaves too little of the reduction.
#
# Nodes run in the namespace /table: /table/command (remapped onto the plant's force
# input), /table/disturbance (the signal node, remapped from signal), /table/position,
# /table/measurement, /table/setpoint, /table/state.
/table/table:
  ros__parameters:
    mass: 18.12907
    stiffness: 656.7256
    damping: 58.37561
    initial_position: 0.0
    initial_velocity: 0.0
    integrator: rk4
    input_policy: hold
    step_size: 0.01
    input_timeout: 0.5
    diagnostics_period: 0.5
    failsafe_inputs: [0.0, 0.0]
/table/sensor:
  ros__parameters:
    # Position sensor: no lag, 10 micrometre noise.
    sample_time: 0.01
    noise_stddev: 1.0e-5
    seed: 12
/table/controller:
  ros__parameters:
    # PID on the position (setpoint 0): kp [N/m], ki [N/(m s)], kd [N s/m]; the
    # derivative acts on the measurement through a 0.01 s filter.  The actuator
    # gives at most +-300 N.
    type: pid
    sample_time: 0.01
    kp: 1500.0
    ki: 5000.0
    kd: 200.0
    derivative_time_constant: 0.01
    output_min: -300.0
    output_max: 300.0
    setpoint_profile: 'const:0.0'
    measurement_timeout: 0.5
    stale_action: failsafe
    failsafe_command: 0.0
/table/signal:
  ros__parameters:
    # The disturbance: 12 lbf five seconds after the signal node starts.
    profile: 'step:0.0,53.37866,5.0'
    sample_time: 0.01
# Settings of the `loop` runner (no node has this name; ROS ignores the block).
dynsim_loop:
  ros__parameters:
    description: active isolation of the example 2.2 table against a 12 lbf step force
    plant: table
    command_input: force
    controlled_output: position
    disturbance_input: disturbance
    duration: 5.0
    settling_threshold: 0.02
    spec:
      peak_reduction_min: 3.0
