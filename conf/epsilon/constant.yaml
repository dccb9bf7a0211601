# A constant exploration rate.
name: constant
kind: constant
# value: the schema's default (apfcli/config.py, EpsilonConf)
