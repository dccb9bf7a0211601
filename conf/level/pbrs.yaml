# Level pbrs (beyond the thesis, docs/model.md §6.9): level 4 (plain epsilon-greedy Q-learning) plus
# potential-based reward shaping (Ng, Harada & Russell 1999) in the learning target only:
#     F = gamma^max(n,1) * q * P(s') - q * P(s)          (P(goal) taken as 0: terminal)
# with P the agent's P-table belief as it was when it chose the action (before the move's
# own sensing), so F is a difference of one potential. F never enters the reported reward
# (records, r_avg, every metric): those are the environment's rewards (docs/model.md §3).
# Gain: top-level `q`.
name: pbrs
