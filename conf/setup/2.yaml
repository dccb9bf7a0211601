# Setup 2 (thesis ch. 8, "Setup 2"; reconstructed, docs/model.md §1): a corridor between two
# parallel walls, closed on the left by the grid's edge and open to the right. The agent
# starts inside and must leave it to reach a goal outside.
name: "2"
map:
  - "..........."
  - ".........G."
  - "..........."
  - "########..."
  - "..........."
  - ".S........."
  - "..........."
  - "########..."
  - "..........."
  - "..........."
  - "..........."
