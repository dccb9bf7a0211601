# A constant exploration rate.
name: constant
kind: constant
# value: the schema's default (apfcli/run/config.py, EpsilonConf)
