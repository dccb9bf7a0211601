# Eq. 5.4: eps(n) = a * b^(-n) + c, episodes numbered from 1.
name: thesis
kind: decay
a: 0.6
b: 1.0015
c: 0.0
