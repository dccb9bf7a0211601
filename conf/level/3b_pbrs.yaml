# Level 3b_pbrs (beyond the thesis, docs/model.md §6.11): level 3b's softmax
#     p ~ exp(Q(s,a)/tau + q P(s))          (q P(s) is the same for every action and cancels)
# with the potential entering the learning target as level pbrs's shaping,
#     F = gamma^max(n,1) * q * P(s') - q * P(s)          (P(goal) taken as 0: terminal),
# so that q changes what is learnt. One candidate for how the thesis' 3b could depend on q
# (its Table 7.2): the report's q-spread section compares its tau x q grid with the thesis'.
# Gain: top-level `q`; temperature: `tau`.
name: 3b_pbrs
