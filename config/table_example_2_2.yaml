# Table suspension of Klee & Allen example 2.2: m x'' + c x' + k x = f.
# Book: m = 40 lbm, k = 45 lbf/ft, c = 4 lbf s/ft, a step force f = 12 lbf.
# The book takes m = 40/32.2 slug; with 1 slug = 14.5939029 kg that is
#   mass      = 40/32.2 * 14.5939029           = 18.12907 kg (book rounding)
#   stiffness = 45 * 4.4482216152605 / 0.3048  = 656.7256 N/m
#   damping   = 4 * 4.4482216152605 / 0.3048   = 58.37561 N s/m
# giving wn = 6.0187 rad/s, zeta = 0.2675, wd = 5.7994 rad/s as in the book.
# (The exact 40 lbm = 18.1437 kg gives wn = 6.0163 rad/s.)
# The step f = 12 lbf = 53.37866 N is an input (topic force), not a parameter;
# it gives x(inf) = f/k = 0.08128 m = 0.2667 ft and a transient of about 3.1 s.
table:
  ros__parameters:
    mass: 18.12907
    stiffness: 656.7256
    damping: 58.37561
    initial_position: 0.0
    initial_velocity: 0.0
