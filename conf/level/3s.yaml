# Level 3s (beyond the thesis, docs/model.md §6.7; the thesis' own future work, §V): softmax
# p ~ exp(Q(s,a)/tau + q P(s_a)), with s_a the cell the agent's own dynamics predict for
# action a (pos + v', clipped to the grid; obstacles unknown) and P its P-table. Unlike
# 3a/3b the potential term differs between actions, so it does not cancel: actions heading
# into a known field become less likely. Gain: top-level `q`; temperature: `tau`.
name: 3s
