# Level 4: plain epsilon-greedy Q-learning; the potential acts only through the rewards
# (level 1 with kappa = infinity).
name: "4"
