# Xie et al.'s virtual water flow, as thesis §4.2 describes it (docs/model.md §6.12): at
# each decision the agent tests whether its cell is a local minimum of its (filled) potential
# among the cells its own dynamics can reach in one move, and if so pours `fill` into it; every
# level then reads the filled potential P − W. The water is the agent's own, beside its belief.
# Xie's formulation is the schema's defaults of every key (apfcli/run/config.py, EscapeConf:
# fill, neighbours, test, persist, drain, calm); `apf --cfg job escape=water` prints them.
name: water
