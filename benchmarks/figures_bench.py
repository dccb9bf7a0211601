"""What figures cost (`make bench`, `benchmarks/bench.py --figures`): four numbers.

1. the eight figures of a run: `write_figures` on a trained default run (setup 1, level 1,
   κ = 15, 2500 episodes) for 1 and 8 seeds, in a fresh process; "first" is the process's
   first call (it imports matplotlib and draws the map figures), "again" a later one
   (median of 3): wall and CPU seconds of this process (a forked helper's CPU not counted);
2. the default run, `apf` start to exit, with plots=true and plots=false;
3. the Table 7.2 sweep (common.SWEEP_GRID) with figures, `hydra/launcher=batched`;
4. `make reproduce-thesis` end to end (`python -m apfcli.report --reproduce`), every figure.

Every measurement runs in a fresh process; with `--against REV` each one alternates
between commit REV (a worktree, common.checkout_tree) and this tree, so a change in the
machine's load hits both alike. --quick: fewer repetitions, 500 episodes for the sweep and
`episodes=300 seeds=2` for reproduce-thesis.
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def _env(tree: Path) -> dict | None:
    return {**os.environ, "PYTHONPATH": str(tree)} if tree != ROOT else None


# --------------------------------------------------------------------------- 1. per run

def figures_once(seeds: int) -> dict:
    """In this process (run as --figures-one): train the default run, then time its
    figures; works with the write_figures of any apf version."""
    import inspect

    from common import train_config

    from apfcli import figures

    run = train_config(episodes=2500, seeds=seeds, progress=False)
    out = Path(tempfile.mkdtemp(prefix="apf-bench-fig-"))
    if "config" in inspect.signature(figures.write_figures).parameters:
        def draw():
            figures.write_figures(out, run.world, run.results, config=run.config)
    else:  # an apf before run figures read the config
        def draw():
            figures.write_figures(out, run.world, run.results, title="setup 1 · level 1",
                                  eval_every=100)

    def timed():
        t, c = time.perf_counter(), time.process_time()
        draw()
        return time.perf_counter() - t, time.process_time() - c
    first = timed()
    again = [timed() for _ in range(3)]
    return {"first_s": first[0], "first_cpu": first[1],
            "again_s": statistics.median(a[0] for a in again),
            "again_cpu": statistics.median(a[1] for a in again)}


def _figures(tree: Path, seeds: int) -> dict:
    p = subprocess.run([sys.executable, str(Path(__file__).with_name("bench.py")),
                        "--figures-one", str(seeds)], capture_output=True, text=True,
                       cwd=tree, env=_env(tree))
    if p.returncode:
        raise SystemExit(f"bench --figures: {seeds} seeds failed in {tree}:\n{p.stderr[-2000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


# --------------------------------------------------------------------------- 2.–4. commands

def _apf(tree: Path) -> list[str]:
    """The `apf` command of a tree (startup.apf_command): this venv's script for this one,
    the tree's bench venv's for another (on PYTHONPATH, _env)."""
    from startup import apf_command

    return apf_command(tree)


def _timed(cmd: list[str], tree: Path, what: str) -> float:
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=tree, env=_env(tree))
    wall = time.perf_counter() - t
    if p.returncode:
        raise SystemExit(f"bench --figures: {what} failed in {tree}:\n{p.stderr[-2000:]}")
    return wall


def default_run(tree: Path, plots: bool) -> float:
    with tempfile.TemporaryDirectory(prefix="apf-bench-run-") as d:
        return _timed(_apf(tree) + [f"plots={str(plots).lower()}", "progress=false",
                                    f"hydra.run.dir={d}/run"], tree, "the default run")


def sweep(tree: Path, episodes: int) -> float:
    from common import SWEEP_GRID

    with tempfile.TemporaryDirectory(prefix="apf-bench-sw-") as d:
        return _timed(_apf(tree) + ["-m", *SWEEP_GRID, f"episodes={episodes}", "plots=true",
                                    "progress=false", "hydra/launcher=batched",
                                    f"hydra.sweep.dir={d}/sweep"], tree, "the Table 7.2 sweep")


def reproduce(tree: Path, sets: list[str]) -> float:
    with tempfile.TemporaryDirectory(prefix="apf-bench-rt-") as d:
        cmd = [sys.executable, "-m", "apfcli.report", "--reproduce", f"{d}/thesis", "--quiet",
               *[x for s in sets for x in ("--set", s)]]
        return _timed(cmd, tree, "reproduce-thesis")


# --------------------------------------------------------------------------- the section

def section(args, console, other: Path | None = None) -> None:
    """Measure, print one table (two columns with --against)."""
    from common import machine_line
    from rich.table import Table

    trees = [other, ROOT] if other is not None else [ROOT]
    names = [args.against, "this tree"] if other is not None else ["this tree"]
    reps = 2 if args.quick else 3
    rows: list[tuple[str, list[float]]] = []
    load0 = os.getloadavg()[0]

    def measure(label: str, fn, n: int, key=None):
        vals = [[] for _ in trees]
        for _ in range(n):
            for i, tree in enumerate(trees):
                v = fn(tree)
                vals[i].append(v[key] if key else v)
        rows.append((label, [statistics.median(v) for v in vals]))
        console.print(f"  {label}: " + " -> ".join(f"{x:.2f}" for x in rows[-1][1]),
                      style="dim")

    for seeds in (1, 8):
        runs = {i: [] for i in range(len(trees))}
        for _ in range(reps):
            for i, tree in enumerate(trees):
                runs[i].append(_figures(tree, seeds))
        for key, label in (("first_s", "wall s, first in a process"),
                           ("again_s", "wall s, again"), ("again_cpu", "CPU s, again")):
            rows.append((f"eight run figures, {seeds} seed{'s' if seeds > 1 else ''}: {label}",
                         [statistics.median(r[key] for r in runs[i]) for i in runs]))
            console.print(f"  {rows[-1][0]}: " + " -> ".join(f"{x:.2f}" for x in rows[-1][1]),
                          style="dim")
    measure("default run, apf with plots=true: wall s", lambda t: default_run(t, True), reps)
    measure("default run, apf with plots=false: wall s", lambda t: default_run(t, False), reps)
    episodes = 500 if args.quick else 2500
    measure(f"Table 7.2 sweep with figures (batched, episodes={episodes}): wall s",
            lambda t: sweep(t, episodes), 1)
    sets = ["episodes=300", "seeds=2"] if args.quick else []
    measure("make reproduce-thesis end to end" + (f" ({' '.join(sets)})" if sets else "")
            + ": wall s", lambda t: reproduce(t, sets), 1)
    load1 = os.getloadavg()[0]
    table = Table(title="Figures: what they cost (median of repetitions; fresh process each)",
                  title_justify="left")
    table.add_column("what")
    for n in names:
        table.add_column(n, justify="right")
    if other is not None:
        table.add_column("ratio", justify="right")
    for label, vals in rows:
        table.add_row(label, *(f"{v:.2f}" for v in vals),
                      *([f"{vals[1] / vals[0]:.2f}"] if other is not None else []))
    console.print(table)
    console.print(f"repetitions: {reps} (figures, default run), 1 (sweep, reproduce-thesis); "
                  f"load average (1 min) {load0:.2f} before, {load1:.2f} after; {machine_line()}")
