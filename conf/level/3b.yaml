# Level 3b (Eq. 5): softmax p ~ exp(Q(s,a)/tau + q P(s)). q P(s) is the same for every
# action, so it cancels: 3b is plain softmax on Q/tau whatever q is (docs/model.md §6.4).
name: 3b
