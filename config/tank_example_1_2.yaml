# Liquid tank of Klee & Allen, example 1.2 (table 1.3), converted to SI.
# Book: A = 10 ft^2, R = 2 ft per ft^3/min, H(0) = 4 ft, linear outflow F0 = H/R,
# inflow F1 = 5 ft^3/min, explicit Euler with T = 0.25 min.
# Conversions (1 ft = 0.3048 m, 1 ft^3 = 0.028316846592 m^3, 1 min = 60 s):
#   area          = 10 * 0.3048^2                       = 0.9290304 m^2
#   resistance    = 2 * 0.3048 m / (0.028316846592/60 m^3/s) = 1291.669 s/m^2
#   initial_level = 4 * 0.3048                          = 1.2192 m
#   time constant A R = 1200 s (20 min), steady state R F1 = 10 ft = 3.048 m.
# Not parameters of the plant: the inflow F1 = 5 ft^3/min = 2.359737e-3 m^3/s is its
# input (topic inflow), and the book's step T = 0.25 min = 15 s is a node setting.
# The book's tank has no rim (max_level 0); too slow to watch live: see tank_lab.yaml.
tank:
  ros__parameters:
    area: 0.9290304
    resistance: 1291.669
    outflow_model: linear
    discharge_coefficient: 8.5484e-4
    max_level: 0.0
    initial_level: 1.2192
