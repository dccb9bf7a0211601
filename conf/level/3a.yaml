# Level 3a (Eq. 5): softmax p ~ exp((Q(s,a) + q P(s)) / tau). q P(s) is the same for every
# action, so it cancels: 3a is plain softmax on Q/tau whatever q is (docs/model.md §6.4).
name: 3a
