"""`apf-report`: tables and figures of sweeps, and apf against the thesis.

    apf-report outputs/multirun/2025-01-01/12-00-00      # a multirun directory
    apf-report RUN_A RUN_B SWEEP_C --out cmp/            # run dirs and/or several sweeps
    apf-report --thesis outputs/thesis                   # REPORT.md from the preset sweeps
    apf-report --reproduce outputs/thesis                # run every preset, report, REPORT.md

    jobs.py         run directories -> Jobs; what was swept; labels
    numbers.py      means with 95% intervals: printing and comparing them
    render.py       Markdown and console tables, text files
    charts.py       figures several sections share
    sections/       one module per analysis a sweep may hold (a registry, `@section`)
    sweep.py        a sweep's report.md, table.csv, report_figures/
    thesis/         the thesis' data and claims, REPORT.md
    reproduce.py    every preset sweep, then REPORT.md (make reproduce-thesis)
    job_figures.py  job figures drawn after a sweep run with plots=false
    pareto.py       the Pareto front of an Optuna sweep beside a grid sweep
    cli.py          the command line
"""
from .jobs import Job, ReportError, load_jobs
from .sweep import report

__all__ = ["report", "load_jobs", "Job", "ReportError"]
