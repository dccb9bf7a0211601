"""What a person sees of apf on the command line: help, console output, progress, tables.

    help.py     `apf --help` (and the README's key tables) from the schema's field docs
    console.py  consoles for a terminal or a log (NO_COLOR, quiet), progress, whole tables
    tables.py   a run's summary table, a sweep job's one line, labels from overrides
    job.py      what one job shows while it runs: its label, progress and result
    sweep.py    the Hydra callback that ends a sweep with one table of all its jobs

Nothing here trains or writes a run; apfcli/run/cli.py calls these to show what it did.
"""
