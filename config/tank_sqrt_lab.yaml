# Lab-scale tank with square-root outflow F0 = c sqrt(H) (Klee & Allen exercises 1.6,
# 1.8; values ours, not the book's).  Area 0.01 m^2, c = 1.5e-3 m^2.5/s
# (1 ft^3/min per ft^0.5 = 8.5484e-4 m^2.5/s, so c is about 1.75 of those units).
# Steady state H = (F/c)^2: 0.5 L/s (5e-4 m^3/s) gives 0.111 m, 1 L/s gives 0.444 m.
# Linearised time constant 2 A sqrt(H)/c: 6.7 s at H = 0.25 m.  Rim at 0.5 m
# (spill above c sqrt(0.5) = 1.06e-3 m^3/s).  Starts at 0.3 m, so with no inflow it
# drains to empty (the level never goes negative).
tank:
  ros__parameters:
    area: 0.01
    outflow_model: sqrt
    discharge_coefficient: 1.5e-3
    max_level: 0.5
    initial_level: 0.3
