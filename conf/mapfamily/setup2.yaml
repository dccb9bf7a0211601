# The setup-2 family (thesis ch. 8 "Setup 2", Figs. 8.1-8.6; docs/model.md §1.4): a corridor
# of two parallel walls, closed by the grid's edge on one side and open on the other; S
# inside, G outside, so the agent must leave the corridor ("as it searches for a way out of
# the 'corridor'"). Every corridor cell feels a wall's field (Fig. 8.1: "it will have to
# interact with a potential field in the corridor"), and both walls' fields reach inside it
# ("repelled by one set of obstacles, only to get repelled back by the other"), so the
# corridor is 3 or 4 rows wide. conf/setup/2.yaml is a member (tested).
name: setup2
setup: "2"
size: [11, 11]
vars:
  width: [3, 4]               # corridor rows between the walls
  top: [2, "H - width - 2"]   # the upper wall's row: free rows above it and below the lower wall
  length: [6, "W - 2"]        # the walls run from the closed edge (x = 1) to x = length
  sx: [1, "length - 3"]       # S inside, at least 3 cells from the open end
  sy: ["top + 1", "top + width"]
  gx: [1, W]                  # G outside: above the upper wall (the symmetries give the rest)
  gy: [1, "top - 1"]
obstacles:
  - [1, top, length, 1]
  - [1, "top + width + 1", length, 1]
start: [sx, sy]
goal: [gx, gy]
symmetries: all
field_range: 2
constraints:
  clusters: 2           # the two walls
  start_in_field: true  # S feels the walls
  route_blocked: true   # the straight route runs into a wall: the way out is the open end
