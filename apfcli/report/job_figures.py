"""Each job's own figures, drawn after the sweep (`apf-report --job-figures DIR...`).

A sweep run with `plots=false` writes everything but the eight PNGs of docs/model.md §8; they are
drawn here from the job's episodes.npz and summary.json (the same arrays write_figures gets
at run time, so the same pictures), several jobs at a time in forked processes. A job
whose figures are all there is left alone; summary.json's file list is updated last.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import time
from collections.abc import Sequence
from pathlib import Path

from ..figures import FIGURES
from ..run import rundir
from .jobs import job_dirs


def missing(outdir: Path) -> bool:
    """A complete job without all its figures (listed in summary.json and on disk)."""
    s = rundir.read_summary(outdir)
    if s is None:
        return False
    files = set(s.get("files", []))
    return not all(f"figures/{n}" in files and (outdir / "figures" / n).exists()
                   for n in FIGURES)


def draw(outdir: Path | str) -> tuple[str, str | None]:
    """Draw one job's figures; (dir, None) or (dir, the one-line reason it could not)."""
    from ..figures import write_figures

    outdir = Path(outdir)
    try:
        config, world, results = rundir.load_results(outdir)
        paths = write_figures(outdir, world, results, config=config)
        rundir.add_files(outdir, [str(p.relative_to(outdir)) for p in paths])
    except (ValueError, KeyError, OSError) as e:
        return str(outdir), str(e)
    return str(outdir), None


def _one_process() -> None:
    """In a worker of the pool: one of several processes, it renders its figures alone."""
    from ..figures import run_figures

    run_figures.PROCESSES = 1


def draw_all(jobs: Sequence[Path], processes: int = 0, progress=None) -> list[tuple[str, str]]:
    """Draw the figures of `jobs` with `processes` forked workers (0: one per CPU, at most
    the number of jobs); progress(done, total) after each. Returns [(dir, reason)] of the
    jobs that failed."""
    jobs = [Path(j) for j in jobs]
    n = processes or (os.cpu_count() or 1)
    n = max(1, min(n, len(jobs)))
    failed, done = [], 0
    if n == 1:
        outcomes = map(draw, jobs)
        pool = None
    else:
        import importlib

        run_figures = importlib.import_module("apfcli.figures.run_figures")  # once, before the fork
        run_figures.load()
        pool = mp.get_context("fork").Pool(n, initializer=_one_process)
        outcomes = pool.imap_unordered(draw, jobs)
    try:
        for d, err in outcomes:
            done += 1
            if err is not None:
                failed.append((d, err))
            if progress is not None:
                progress(done, len(jobs))
    finally:
        if pool is not None:
            pool.terminate()
            pool.join()
    return failed


def job_figures(dirs: Sequence[Path | str], processes: int = 0, console=None) -> dict:
    """`apf-report --job-figures`: every job under `dirs` without its figures gets them.
    Returns {"drawn": n, "skipped": n, "failed": [(dir, reason)], "seconds": s}."""
    found = [j for d in dirs for j in job_dirs(Path(d))]
    todo = [j for j in found if missing(j)]
    t0 = time.perf_counter()
    if console is not None and todo:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

        with Progress("[progress.description]{task.description}", BarColumn(),
                      MofNCompleteColumn(), TimeElapsedColumn(), console=console,
                      transient=True) as bar:
            task = bar.add_task("drawing job figures", total=len(todo))
            failed = draw_all(todo, processes, lambda k, n: bar.update(task, completed=k))
    else:
        failed = draw_all(todo, processes) if todo else []
    out = {"drawn": len(todo) - len(failed), "skipped": len(found) - len(todo),
           "failed": failed, "seconds": time.perf_counter() - t0}
    if console is not None:
        console.print(f"job figures: {out['drawn']} drawn in {out['seconds']:.1f} s, "
                      f"{out['skipped']} already had them or are incomplete"
                      + (f", {len(failed)} failed" if failed else ""))
    return out
