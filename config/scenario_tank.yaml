# Closed-loop scenario 'tank': level control of the lab-scale tank (tank_lab.yaml:
# area 0.01 m^2, R = 400 s/m^2, time constant A R = 4 s, rim 0.4 m) through an
# inflow valve that cannot go negative and opens at most 1e-3 m^3/s (1 L/s).
# The level setpoint steps from 0 (empty tank) to 0.2 m five seconds after the
# controller starts (0.5 L/s holds 0.2 m).  Spec: overshoot < 5 %, the valve stays
# within [0, 1e-3] m^3/s.
#
# Nodes run in the namespace /tank; the keys below are their fully qualified names
# (rcl and dynsim_ros.paramfile read them alike).  Topics: /tank/command (the valve,
# remapped onto the plant's inflow input), /tank/level, /tank/measurement,
# /tank/setpoint, /tank/state.  Start with `loop tank` or
# `ros2 launch dynsim_ros tank.launch.py`.
/tank/tank:
  ros__parameters:
    area: 0.01
    resistance: 400.0
    outflow_model: linear
    max_level: 0.4
    initial_level: 0.0
    integrator: rk4
    input_policy: hold
    step_size: 0.01
    input_timeout: 0.5
    diagnostics_period: 0.5
    failsafe_inputs: [0.0]
/tank/sensor:
  ros__parameters:
    # Level sensor: 0.1 s lag, 0.5 mm noise, cannot read below an empty tank.
    sample_time: 0.05
    time_constant: 0.1
    noise_stddev: 0.0005
    seed: 13
    min_value: 0.0
/tank/controller:
  ros__parameters:
    # PI with conditional integration: the integrator stands still while the valve
    # is at a limit and the error pushes it further, so filling at the full 1 L/s
    # does not wind it up.  kp [m^3/s per m], ki [m^3/s per m s].
    type: pid
    sample_time: 0.05
    kp: 0.02
    ki: 0.01
    kd: 0.0
    anti_windup: conditional
    output_min: 0.0
    output_max: 0.001
    setpoint_profile: 'step:0.0,0.2,5.0'
    measurement_timeout: 0.5
    stale_action: failsafe
    failsafe_command: 0.0
# Settings of the `loop` runner (no node has this name; ROS ignores the block).
dynsim_loop:
  ros__parameters:
    description: level control of a lab-scale tank through a 0..1 L/s inflow valve
    plant: tank
    command_input: inflow
    controlled_output: level
    duration: 12.0
    settling_threshold: 0.02
    spec:
      overshoot_max: 5.0
      command_min: 0.0
      command_max: 0.001
