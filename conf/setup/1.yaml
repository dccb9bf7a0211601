# Setup 1 (thesis Fig. 7.4 / 10; reconstructed from the text, docs/model.md §1).
# Two 2x2 clusters between S (bottom-left) and G (top-right): the straight route crosses
# both fields, which overlap between the clusters (§5.2.2, Fig. 7.1). S feels no potential,
# so kappa = 0 can still explore from it (§7.2). The simplest map on which all of the
# thesis' setup-1 observations hold (docs/model.md §1); do not change it without a reason here.
name: "1"
map:
  - "..........G"
  - "..........."
  - ".....##...."
  - ".....##...."
  - "..##......."
  - "..##......."
  - "..........."
  - "..........."
  - "..........."
  - "..........."
  - "S.........."
