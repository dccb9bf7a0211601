"""Experiment tracking: the `logger` config group (none, csv, tensorboard, mlflow, wandb).

    apf -m level=1 kappa=0,10,20 seeds=2 logger=mlflow
    apf logger=[csv,tensorboard]

After a job has written its run directory, `log_job` hands it to every chosen backend: its
config as parameters, its per-episode series and evaluations as step metrics, the metrics
of summary.json with their intervals, and its figures (record.py has the names). Logging
reads what training left and never feeds back into it. A backend's package is imported
only when that backend is chosen; one that fails prints a warning and leaves the run — which
is complete on disk already — as it is. docs/tracking.md is the user's page.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from .record import JobContext, JobRecord, describe, record_of
from .registry import BACKENDS, backend, check_config, probe_config

BACKENDS.discover()  # each to_<name>.py registers its backend


def _first_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[0]}" if text else type(e).__name__


def log_job(cfg: Any, run: Any, job_dir: Path, *, console=None, err_console=None) -> list[str]:
    """Log a written run with every logger `cfg.logger` chooses; returns those that succeeded.

    A failing backend costs a warning on stderr, never the run or the other backends."""
    chosen = check_config(cfg.get("logger"))
    if not chosen:
        return []
    from rich.markup import escape

    from .context import context_of

    job_dir = Path(job_dir)
    rec = record_of(run, job_dir, context_of(job_dir))
    done = []
    for name, opts in chosen.items():
        t0 = time.perf_counter()
        try:
            where = BACKENDS[name].write(rec, opts)
        except Exception as e:  # noqa: BLE001 — the run is on disk; say so and go on
            if err_console is not None:
                err_console.print("[bold yellow]apf: warning:[/] " + escape(
                    f"logger {name} failed ({_first_line(e)}); the run itself is complete "
                    f"in {job_dir}"), highlight=False, soft_wrap=True)
            continue
        done.append(name)
        if console is not None:
            console.print(f"[dim]logged to {name} in {time.perf_counter() - t0:.2f} s:[/] "
                          + escape(where), highlight=False, soft_wrap=True)
    return done


__all__ = ["BACKENDS", "JobContext", "JobRecord", "backend", "check_config", "describe",
           "log_job", "probe_config", "record_of"]
