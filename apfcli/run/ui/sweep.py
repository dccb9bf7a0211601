"""The end of a sweep: one table of all its jobs, the sweep directory, what to run next.

`SweepSummary` is a Hydra callback (conf/config.yaml: hydra.callbacks.apf_sweep_summary),
the supported way to see a whole sweep: `on_multirun_end` runs once in the main process
after every job has returned, whichever launcher ran them (basic, batched, joblib,
submitit). It reads what the jobs left on disk — each job directory's
`.hydra/overrides.yaml` and `summary.json` (docs/model.md §8) — so it needs nothing from
the jobs' processes. The jobs of this sweep are the job directories written since it
started (an earlier sweep into the same directory is not shown again).

Hydra calls `on_multirun_end` only when no job failed; a failed job ends the sweep with
Hydra's own message.
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback

MAX_ROWS = 100  # a larger sweep gets counts and `apf-report` instead of its whole table
MTIME_SLACK_S = 1.0  # file times may be coarser than the clock


class SweepSummary(Callback):
    """Prints the table of a sweep's jobs when the sweep ends (nothing with quiet=true)."""

    def __init__(self) -> None:
        self.started: float | None = None

    def on_multirun_start(self, config: Any, **kwargs: Any) -> None:
        """Remember when the sweep started: its jobs are the directories written since.
        An Optuna sweep's log lines follow apf's colour rules (plain_optuna_log)."""
        self.started = time.time()
        target = str((config.hydra.get("sweeper") or {}).get("_target_", ""))
        if "optuna" in target.lower():
            plain_optuna_log()

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        """One table of every job of the sweep, the sweep directory, `apf-report DIR`."""
        if config.get("quiet"):
            return
        from .console import make

        show(make(), Path(str(config.hydra.sweep.dir)), since=self.started)


OPTUNA_FORMAT = "[%(levelname)1.1s %(asctime)s] %(message)s"  # Optuna's own, without colour


def plain_optuna_log() -> bool:
    """Optuna's log lines without colour codes where apf prints none (a log file, a pipe,
    NO_COLOR; rich's rules, apfcli/run/ui/console.py): Optuna 2.x colours every line with
    colorlog whatever its stream is. Returns True if it changed Optuna's handler."""
    import logging

    from .console import make

    if make(stderr=True).color_system is not None:
        return False
    import optuna

    logger = logging.getLogger("optuna")
    if any(getattr(h, "apf_plain", False) for h in logger.handlers):
        return False
    optuna.logging.disable_default_handler()
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter(OPTUNA_FORMAT))
    handler.apf_plain = True  # type: ignore[attr-defined]
    logger.addHandler(handler)
    return True


def _job_key(d: Path) -> tuple:
    return (0, int(d.name), "") if d.name.isdigit() else (1, 0, str(d))


def job_dirs(sweep: Path, since: float | None = None) -> list[Path]:
    """The job directories of a sweep (those with .hydra/; written since `since`)."""
    found = [p.parent.parent for pattern in ("*/.hydra/overrides.yaml", "*/*/.hydra/overrides.yaml")
             for p in sweep.glob(pattern)]
    if since is not None:
        found = [d for d in found
                 if (d / ".hydra" / "overrides.yaml").stat().st_mtime >= since - MTIME_SLACK_S]
    return sorted(set(found), key=_job_key)


def job_row(d: Path, sweep: Path) -> dict[str, Any]:
    """What the table shows of one job directory."""
    import yaml

    from ..rundir import INTERRUPTED, read_summary

    try:
        overrides = [str(o) for o in yaml.safe_load((d / ".hydra" / "overrides.yaml").read_text())
                     or []]
    except (OSError, yaml.YAMLError):
        overrides = []
    s = read_summary(d)
    if s is not None:
        from ..verify import UnverifiedRun, verify_run

        try:  # what a later apf-report would refuse is not shown as a result
            verify_run(d)
            status = "complete"
        except UnverifiedRun as e:
            s, status = None, f"not verified ({e.what.split(';')[0]})"
    elif (d / INTERRUPTED).exists():
        try:
            note = json.loads((d / INTERRUPTED).read_text())
            status = f"interrupted ({note.get('reason', '?')})"
        except (OSError, ValueError):
            status = "interrupted"
    else:
        status = "no summary"
    return {"job": d.relative_to(sweep).as_posix(), "overrides": overrides,
            "metrics": (s or {}).get("metrics"), "status": status}


def show(console, sweep: Path, since: float | None = None) -> None:
    """Print the sweep's table (or, for a large sweep, its counts) and what to run next."""
    from .console import print_table
    from .tables import sweep_table

    dirs = job_dirs(sweep, since)
    if not dirs:
        return
    if len(dirs) > MAX_ROWS:
        from ..rundir import SUMMARY

        done = sum((d / SUMMARY).exists() for d in dirs)
        console.print(f"sweep: {len(dirs):,} jobs, {done:,} with a summary (a table of each: "
                      "apf-report)", soft_wrap=True, markup=False)
    else:
        rows = [job_row(d, sweep) for d in dirs]
        table, shared = sweep_table(rows)
        done = sum(r["status"] == "complete" for r in rows)
        title = f"sweep: {len(rows)} job(s), {done} complete" + (
            f" · all with {' · '.join(shared)}" if shared else "")
        print_table(console, table, title)
    console.print(f"sweep directory: {sweep}", soft_wrap=True, markup=False)
    console.print(f"report: apf-report {sweep}", soft_wrap=True, markup=False)
