# @package _global_
# Level 4 started from Q0(s,a) = uniform noise + q P(s_a) (q_init = potential, q = 40) with
# the whole map known (potential.prior = full, so P = Φ at initialisation): level 2's
# action bias q P(s_a) written once into the initial Q instead of added at every choice.
# Level 2's twin (Wiewiora 2003); compare with L2_full.
defaults:
  - override /level: "4"
q: 40.0
q_init: potential
potential:
  prior: full
