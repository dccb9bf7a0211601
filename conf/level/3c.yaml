# Level 3c (Eq. 5): softmax p ~ exp(q P(s) Q(s,a) / tau). With q = 0 (or P(s) = 0) it is
# uniformly random.
name: 3c
