# Setup 3 (thesis ch. 8, "Setup 3", Fig. 8.9; reconstructed, docs/model.md §1): a barrier of two
# clusters with a one-cell gap whose potential is high because both fields merge there;
# the goal lies just beyond the gap with little room to the wall; a longer route around
# the barrier also exists.
name: "3"
map:
  - "..........."
  - ".....G....."
  - "..........."
  - ".####.####."
  - ".#.......#."
  - ".#.......#."
  - ".....S....."
  - "..........."
  - "..........."
  - "..........."
  - "..........."
