# Fig. 5.11: eps decays as Eq. 5.4; once it first falls to within `residual` of c, it is
# raised back to a + c and decays again (once).
name: restart
kind: restart  # a, b, c (Eq. 5.4) and residual: the schema's (apfcli/run/config.py, EpsilonConf)
