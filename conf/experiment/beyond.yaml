# @package _global_
# Beyond the thesis (docs/model.md §6.7–§6.10): every level - 1 (κ = 15), 2, 3b, 3c, 3s, shield,
# pbrs, 4 - on setups 1, 2 and 3, 8 seeds each, and level 2's twin: level 2 against level 4
# started from Q0 = noise + q P(s_a) (q_init = potential), both with the whole map known
# (potential.prior = full, so that the potential is fixed and known at initialisation).
# τ = 5 and q = 40 wherever a level reads them (the thesis' Table 7.1 values).
#     apf -m +experiment=beyond hydra/launcher=batched      then  apf-report outputs/beyond
# The points are not a grid, so each is one option of the `variant` group (conf/variant/),
# swept against the setup; apf-report recognises the sweep and writes one table and one
# safety-performance scatter per setup, with each level's distance to the optimal return
# (value iteration / finite-horizon DP, apfcli/world/optimal.py).
seeds: 8
episodes: 2500
plots: true

hydra:
  sweep:
    dir: outputs/beyond
  sweeper:
    params:
      setup: '"1","2","3"'
      +variant: L1_kappa15,L2,L3b,L3c,L3s,Lshield,Lpbrs,L4,L2_full,L4_qinit_full
