# Level 2 (Eq. 3): epsilon-greedy on Q(s,a) + q * P(s_a), s_a the cell the agent's own
# dynamics predict for action a. The shaping is not written into Q. Gain: top-level `q`.
name: "2"
