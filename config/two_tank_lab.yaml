# Lab-scale interacting tanks (not from the book; the example 2.9 sizes take an hour).
# Two 10 cm x 10 cm columns (0.01 m^2 each) joined at the bottom (R12 = 200 s/m^2),
# tank 2 drains through R2 = 400 s/m^2.  Time constants (eigenvalues of A): 9.1 s
# and 0.88 s.  With 0.5 L/s (5e-4 m^3/s) into tank 1 the levels settle at
# H2 = R2 F1 = 0.2 m and H1 = H2 + R12 F1 = 0.3 m.  Set coupling: non_interacting
# for tank 1 draining into the top of tank 2 (then H1 = R12 F1 = 0.1 m).
two_tank:
  ros__parameters:
    area1: 0.01
    area2: 0.01
    resistance12: 200.0
    resistance2: 400.0
    coupling: interacting
    initial_level1: 0.0
    initial_level2: 0.0
