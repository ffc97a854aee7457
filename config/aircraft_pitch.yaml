# Aircraft pitch plant (Klee & Allen example 2.8 loop; airframe from the public
# University of Michigan "Control Tutorials for MATLAB and Simulink" pitch model of a
# commercial jet, spec section 7), all in rad, rad/s and s:
#   alpha' = -0.313 alpha + 56.7 q + 0.232 delta
#   q'     = -0.0139 alpha - 0.426 q + 0.0203 delta
#   theta' = 56.7 q
#   theta/delta = (1.151 s + 0.1774) / (s^3 + 0.739 s^2 + 0.921 s)
# airframe_a is that 3x3 matrix row-major (states alpha, pitch_rate, pitch),
# airframe_b the elevator column.  Elevator actuator (our choice): a first-order lag
# of 0.05 s (20 rad/s, a typical hydraulic servo, far faster than the pitch loop)
# of the command clipped to +-0.35 rad (about 20 degrees); elevator_limit 0 = none.
# Design targets for a 0.2 rad pitch step: overshoot < 10 %, rise < 2 s,
# settling < 10 s, steady-state error < 2 %.
aircraft_pitch:
  ros__parameters:
    airframe_a: [-0.313, 56.7, 0.0, -0.0139, -0.426, 0.0, 0.0, 56.7, 0.0]
    airframe_b: [0.232, 0.0203, 0.0]
    actuator_time_constant: 0.05
    elevator_limit: 0.35
    initial_alpha: 0.0
    initial_pitch_rate: 0.0
    initial_pitch: 0.0
