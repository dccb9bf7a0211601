# A variant of the water flow beyond the thesis' formulation (docs/model.md §6.12, why it is
# needed: docs/escape.md). A level-1 agent is trapped where its potential action holds it
# still, and Xie's test cannot see such a cell (it has a higher neighbour); water poured on a
# cell never changes that cell's own P_act either. So the agent pours water where its own last
# move left it on its cell (test: stuck), and the water it stands in calms the field it feels
# there: the override fires where |P_act| - calm*W >= kappa, so a field that keeps holding the
# agent lets go of it after about (|P_act| - kappa)/(calm*fill) such moves.
# fill, neighbours (not read by the stuck test), persist, drain: the schema's defaults
# (apfcli/run/config.py, EscapeConf)
name: water_stuck
test: stuck
calm: 0.25
