# Xie et al.'s virtual water flow, as thesis §4.2 describes it (docs/model.md §6.12): at
# each decision the agent tests whether its cell is a local minimum of its (filled) potential
# among the cells its own dynamics can reach in one move, and if so pours `fill` into it; every
# level then reads the filled potential P − W. The water is the agent's own, beside its belief.
name: water
fill: 1.0            # water added at a detected minimum (Xie's "speed of filling")
neighbours: reachable  # reachable: the cells of the 9 actions' own-dynamics moves | adjacent: 3x3
test: strict         # strict: below every neighbour (Xie) | level: not above any | stuck: did not leave its cell
persist: true        # the water stays from one episode to the next
drain: 0.0           # fraction drained at each episode start
calm: 0.0            # the field felt in a wet cell is |P_act| - calm*W (0: the whole field)
