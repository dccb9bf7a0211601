"""apf against the thesis: its numbers and claims (data.yaml) beside the preset sweeps.

    data.yaml   the thesis' tables (7.1, 7.2) and claims, transcribed, with sections and quotes
    context.py  the preset sweeps under a root, verdicts, and the rank tests rules share
    series.py   per-seed measures from a run's episodes, and which runs are the same run
    claims/     one rule per claim, registered under the claim's id (`@claim`)
    verdicts.py REPORT.md's claims section and claims.json
    tables.py   the thesis' tables beside apf's numbers
    qspread.py  what the thesis' own numbers say about its implementation (Table 7.2 over q)
    report.py   REPORT.md (`apf-report --thesis ROOT`)
"""
