"""apf against the thesis: its numbers and claims (data.yaml) beside the preset sweeps.

    data.yaml   the thesis' tables (7.1, 7.2) and claims, transcribed, with sections and quotes
    context.py  the preset sweeps under a root, verdicts and the helpers rules share
    claims/     one rule per claim, registered under the claim's id (`@claim`)
    tables.py   the thesis' tables beside apf's numbers
    report.py   REPORT.md (`apf-report --thesis ROOT`)
"""
