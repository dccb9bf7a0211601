"""`apf-robustness`: the thesis' claims measured across a map family (docs/robustness.md).

    plan.py        the study: the family's maps, the claims, the apf configs they need
    adapter.py     in-memory runs -> the report's Jobs; each claim's rule from the registry
                   apfcli/report/thesis/claims (the rules REPORT.md uses), its statistic
    runner.py      per map: one trainer batch, the verdicts; maps over worker processes,
                   DIR/maps/<i>.json per map (resume)
    outputs.py     DIR/robustness.json and DIR/ROBUSTNESS.md
    figures.py     the gallery of maps by verdict, each claim's statistic across maps
    cli.py         the Hydra entry point; link.py puts the studies into REPORT.md
"""
