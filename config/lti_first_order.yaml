# First-order system of Klee & Allen example 1.1: dy/dt = -2 y + u, y(0) = 1
# (the book drives it with u(t) = 3 t; exact y(t) = 1.75 exp(-2t) + 1.5 t - 0.75).
# As an lti plant: the book's y is the state x, the output y = x, the input u.
# Matrices are flat row-major lists (1 state, 1 input, 1 output): A = [-2] 1/s,
# B = [1], C = [1], D = [0].  Time in seconds (the book's time is unitless).
# 'y' is quoted: rcl (and YAML 1.1) reads a bare y, n, yes, on, ... as a boolean.
lti:
  ros__parameters:
    a: [-2.0]
    b: [1.0]
    c: [1.0]
    d: [0.0]
    state_names: [x]
    input_names: [u]
    output_names: ['y']
    initial_state: [1.0]
