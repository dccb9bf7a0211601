# Footnote b: halving the potential with each step of distance.
name: doubling
table: {0: -10.0, 1: -5.0, 2: -2.5, 3: -1.25}
merge: 0.75
prior: sensed
outside: edge
goal_attraction: {}
