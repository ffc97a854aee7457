# Interacting tanks of Klee & Allen example 2.9 (state-variable form, section 2.6):
# F12 = (H1 - H2)/R12, A1 dH1/dt = F1 - F12, A2 dH2/dt = F12 + F2 - H2/R2, output
# total volume V = A1 H1 + A2 H2.  The engineering spec has no numbers for this
# example, so these are our book-like choices, in the units and size of example 1.2:
#   A1 = 10 ft^2, A2 = 5 ft^2, R12 = 1 ft per ft^3/min, R2 = 2 ft per ft^3/min,
#   both tanks empty at start.  (They are also the two_tank plant's defaults.)
# Conversions (1 ft^2 = 0.09290304 m^2; 1 ft per ft^3/min = 645.8346 s/m^2):
#   area1 = 0.9290304 m^2, area2 = 0.4645152 m^2,
#   resistance12 = 645.8346 s/m^2, resistance2 = 1291.669 s/m^2.
# Time constants (eigenvalues of A): about 2239 s and 161 s; steady state for the
# inputs F1, F2: H2 = R2 (F1 + F2), H1 = H2 + R12 F1.  Too slow to watch live:
# see two_tank_lab.yaml.
two_tank:
  ros__parameters:
    area1: 0.9290304
    area2: 0.4645152
    resistance12: 645.8346
    resistance2: 1291.669
    coupling: interacting
    initial_level1: 0.0
    initial_level2: 0.0
