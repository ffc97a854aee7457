# Lab-scale tank (not from the book): the example 1.2 tank has a 20-minute time
# constant, too slow to watch in real time; this one behaves alike within seconds.
# A 10 cm x 10 cm column, area 0.01 m^2, outflow resistance 400 s/m^2:
#   time constant A R = 4 s, gain R: an inflow of 0.5 L/s (5e-4 m^3/s) settles at
#   H = R F = 0.2 m.  The rim is at 0.4 m: inflows above H/R = 1e-3 m^3/s (1 L/s)
#   fill the tank to the rim and the excess leaves as the spill output.
# Starts empty.
tank:
  ros__parameters:
    area: 0.01
    resistance: 400.0
    outflow_model: linear
    max_level: 0.4
    initial_level: 0.0
