# The setup-3 family (thesis ch. 8 "Setup 3", Figs. 8.7-8.11; docs/model.md §1.4): a barrier
# of two clusters with a one-cell gap whose potential is high because both fields merge
# there ("despite it having a relatively high negative potential due to interference from
# both obstacle clusters"); G just beyond the gap near the grid's edge ("there is not much
# room (between the obstacle and the wall) to slow down after the gap"); S on the other side,
# near the gap, where arms of the barrier may form a cup ("get out of a highly undesirable
# potential region"); both ends of the barrier stay open, so a longer route around it
# exists (Fig. 8.9: "the decision taken is different but equally effective").
# The barrier stays a row (no transposing symmetry): the setup-3 claims read a greedy
# path's route by the gap's row. conf/setup/3.yaml is a member (tested).
name: setup3
setup: "3"
size: [11, 11]
vars:
  row: [3, 4]                      # the barrier's row; G two rows beyond it, 0-1 rows from the edge
  gap: [4, "W - 3"]                # the gap's column
  left: [2, 3]                     # the barrier's ends: column 1 and column W stay open
  right: ["W - 2", "W - 1"]
  larm: [0, 3]                     # arms down from each end (cells below the barrier row)
  rarm: [0, 3]
  gx: ["gap - 1", "gap + 1"]       # G just beyond the gap
  sx: ["gap - 1", "gap + 1"]       # S below the gap
  sy: ["row + 2", "row + 4"]
obstacles:
  - [left, row, "gap - left", 1]
  - ["gap + 1", row, "right - gap", 1]
  - [left, "row + 1", 1, larm]
  - [right, "row + 1", 1, rarm]
start: [sx, sy]
goal: [gx, "row - 2"]
marks:
  gap: [gap, row]                  # the claims' `gap` parameter on each map
symmetries: [identity, flip_x, flip_y, rot180]
field_range: 2
constraints:
  clusters: 2
  mark_free: gap
  mark_between_clusters: gap
  goal_near_edge: 1
