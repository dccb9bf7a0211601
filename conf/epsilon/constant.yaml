# A constant exploration rate.
name: constant
kind: constant
value: 0.1
