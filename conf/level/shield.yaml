# Level shield (beyond the thesis, docs/model.md §6.8; thesis Fig. 21): before choosing, remove every
# action whose predicted path - the sub-step cells of the agent's own kinematics (docs/model.md §2),
# cells outside the grid left out (walls carry no potential) - enters a cell whose P-table
# value is <= cutoff (default -10: a known obstacle). Then epsilon-greedy on Q over the
# actions left: the greedy action is the best allowed one, and exploration is uniform among
# the allowed actions. If none is left, take the action whose predicted cell (pos + v') has
# the highest P (ties: lowest index). The shield reads only the agent's belief, never the
# map, so an obstacle it has not sensed yet can still be hit. interventions_per_episode
# counts the moves at which the shield removed at least one action.
name: shield  # cutoff: the schema's default (apfcli/run/config.py, LevelConf)
