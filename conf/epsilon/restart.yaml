# Fig. 5.11: eps decays as Eq. 5.4; once it first falls to within `residual` of c, it is
# raised back to a + c and decays again (once).
name: restart
kind: restart
a: 0.6
b: 1.0015
c: 0.0
residual: 0.05
