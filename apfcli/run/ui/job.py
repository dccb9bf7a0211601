"""What one job shows while it runs: its label, its progress, its result.

A single run ends with its summary table (the title on its own line) and its directory; a
job of a sweep with one line — `job 3 · κ=5 · setup 1 · level 1 · 4 seeds — r_avg … ·
safmet … · goal_rate … · 2.10 s`, the metrics on a line of their own when that is wider
than the console — since the sweep ends with one table of all its jobs
(apfcli/run/ui/sweep.py). Progress goes to stderr, results to stdout; `quiet` silences both
(apfcli/run/ui/console.py).
"""
from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from .console import make, print_table, progress
from .tables import job_label, result_line, run_title, summary_table


class JobDisplay:
    """The console side of one job (apfcli.run.cli.run_job)."""

    def __init__(self, cfg: Any, overrides: Sequence[str] = (), job: int | None = None,
                 show_progress: bool = True) -> None:
        self.quiet = bool(cfg.get("quiet", False))
        self.out = make(quiet=self.quiet)
        self.err = make(stderr=True)
        self.what = job_label(cfg, overrides)  # what it trains, from its overrides
        self.label = job_label(cfg, overrides, job)  # with its number in a sweep
        self.in_sweep = job is not None
        self.show_progress = show_progress and not self.quiet

    def note(self, text: str) -> None:
        """A line about the job (skipped, rerun), on stdout."""
        self.out.print(f"apf: {text}", markup=False, soft_wrap=True)

    @contextlib.contextmanager
    def training(self, total: int) -> Iterator[Callable[[int, int], None]]:
        """The progress display while the job trains; yields the trainer's callback."""
        with progress(self.err, enabled=self.show_progress, transient=self.in_sweep) as bar:
            task = bar.add_task(self.label, total=total, unit="episodes")

            def update(done: int, _total: int) -> None:
                bar.update(task, completed=done)
            yield update

    def done(self, run: Any, outdir: Any) -> None:
        """The job's result: a table and its directory, or one line in a sweep."""
        if self.in_sweep:
            self.out.print(result_line(self.label, run.metrics, run.train_time_s,
                                       self.out.width), markup=False, soft_wrap=True)
            return
        print_table(self.out, summary_table(run), run_title(self.label, run))
        self.out.print(f"run directory: {outdir}", style="dim", markup=False, soft_wrap=True)
