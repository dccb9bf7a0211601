# @package _global_
# Escaping local minima (docs/escape.md, docs/model.md §6.12): level 1 on setups 2 and 3 at
# κ from 0 to the maps' largest |P_act| (21 on both; κ = 22 lies above it, so without water
# those jobs are level 4 — the filled field of a wet map can be steeper), without water (escape=none), with Xie et al.'s water flow as the thesis describes
# it (escape=water) and with the variant that frees a level-1 agent its field holds still
# (escape=water_stuck); 8 seeds each, 72 jobs.
#     apf -m +experiment=escape hydra/launcher=batched      then  apf-report outputs/escape
# apf-report writes the goal rate of the last 500 episodes, r_avg, safmet and obstacle hits
# per setup and κ with and without water, and says where the water frees the agent, what it
# costs in safety and where it does not help (apfcli/report/sections/escape.py).
defaults:
  - override /level: "1"

seeds: 8
episodes: 2500
plots: false

hydra:
  sweep:
    dir: outputs/escape
  sweeper:
    params:
      setup: '"2","3"'
      kappa: 0,2,4,6,8,10,12,14,16,18,21,22
      escape: none,water,water_stuck
