# @package _global_
# Level shield (beyond the thesis, Fig. 21): actions whose predicted path enters a cell with
# P <= -10 (a known obstacle) are removed; epsilon-greedy on the rest.
defaults:
  - override /level: shield
level:
  cutoff: -10.0
