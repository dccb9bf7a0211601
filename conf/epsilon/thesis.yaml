# Eq. 5.4: eps(n) = a * b^(-n) + c, episodes numbered from 1.
name: thesis
kind: decay  # a, b, c: the schema's defaults are the thesis' (apfcli/run/config.py, EpsilonConf)
