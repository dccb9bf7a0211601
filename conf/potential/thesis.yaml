# Table 1 / 5.1: cluster potential by Chebyshev distance, 0 beyond. Merge factor m for
# cells under two or more clusters' fields (§III.C). docs/model.md §4.
name: thesis
table: {0: -10.0, 1: -5.0, 2: -3.0}
merge: 0.75
prior: sensed     # sensed: the agent discovers obstacles (docs/model.md §4.2) | full: knows the map
outside: edge     # Pnet outside the grid: edge (nearest cell) | zero
goal_attraction: {}   # optional attractive goal term {distance: value}, off by default
