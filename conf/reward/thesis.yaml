# Table 5.2 (docs/model.md §3). Position rewards use the true field Phi of docs/model.md §4.1.
name: thesis
step: -10.0            # travel per cell, discounted within the move: step * sum_{i<n} gamma^i
obstacle_hit: -50.0
wall_hit: -50.0
goal: 500.0            # instead of any other position reward
near_obstacle: -50.0   # "At obs-1": Chebyshev distance 1 from an obstacle
bands:                 # [lower, upper) of Phi -> reward; met only where fields merge
  - {lower: -10.0, upper: -5.0, reward: -20.0}
  - {lower: -5.0, upper: -3.0, reward: -10.0}
