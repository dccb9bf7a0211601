"""Start-up and the speed aims of a run (`bench.py --startup`, `bench.py --aims --against
REV`): the shortest commands against the import floor, and the three aims of a run's speed
(the shortest run, a run's figures, the Table 7.2 sweep with figures) beside a base commit.
docs/performance.md explains the tables."""
from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from common import SWEEP_GRID, machine_line, tree_bin

ROOT = Path(__file__).resolve().parents[1]

# --------------------------------------------------------------------------- start-up
# (the owner of the command line keeps this section)

FLOOR = "import numpy, hydra, omegaconf, rich"
STARTUP = [  # (name, what runs: a Python statement, or apf's arguments)
    ("floor: " + FLOOR, ("python", FLOOR)),
    ("floor + matplotlib.pyplot", ("python", FLOOR + ", matplotlib.pyplot")),
    ("apf --help", ("apf", ["--help"])),
    ("apf episodes=1 plots=false", ("apf", ["episodes=1", "plots=false"])),
]
STARTUP_AIMS = {"apf --help": 0.4, "apf episodes=1 plots=false": 0.45}  # s, median


def _startup_once(what: tuple, tree: Path | None, cwd: Path) -> tuple[float, float]:
    """(wall, CPU) seconds of one fresh process: a Python statement, or `apf ARGS` — the
    installed console script for this tree, `python -c 'apfcli.run.cli.main()'` on a checkout.
    CPU time (user + system) moves less than wall time on a loaded machine."""
    kind, arg = what
    env = {k: v for k, v in os.environ.items() if k not in ("APF_NO_PREFLIGHT", "COLUMNS")}
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    if kind == "python":
        cmd = [sys.executable, "-c", arg]
    else:
        cmd = [*apf_command(tree), *arg]
    if kind == "apf" and "--help" not in arg:
        cmd.append(f"hydra.run.dir={cwd / 'run'}")
    return _timed(cmd, cwd, env, f"bench start-up: {' '.join(cmd)}")


def apf_command(tree: Path | None) -> list[str]:
    """`apf` of a tree: the installed console script for this one (None or ROOT), else the
    script of the tree's own bench venv (common.tree_bin; the tree on PYTHONPATH)."""
    return [str(tree_bin(ROOT if tree is None else tree) / "apf")]


def _timed(cmd: list[str], cwd: Path, env: dict | None, what: str) -> tuple[float, float]:
    """(wall, CPU) seconds of a command and every process it started (user + system); exits
    with `what` and the command's error if it fails."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode:
        raise SystemExit(f"{what} failed:\n{proc.stderr[-2000:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def startup(args, console, other: Path | None = None) -> None:
    """Start-up (on by default; --no-startup skips it): wall time of `apf --help` and of the
    shortest run, beside the import floor they cannot go below (the packages every apf
    process imports, and matplotlib for a run that draws figures). Fresh processes, the
    commands interleaved (A B C D A B C D ...), median of --reps (default 5; 3 --quick).
    With --against REV: REV's apf and this tree's, interleaved too."""
    import tempfile

    from rich.table import Table

    reps = args.reps or (3 if args.quick else 5)
    trees = [("this tree", None)] if other is None else [(args.against, other), ("this tree", ROOT)]
    times: dict[tuple[str, str], list[tuple[float, float]]] = {}
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="apf-bench-startup-") as tmp:
        for _ in range(reps):
            for name, what in STARTUP:
                for tree_name, tree in trees:
                    if what[0] == "python" and tree_name != trees[-1][0]:
                        continue  # the floors do not depend on the tree
                    times.setdefault((name, tree_name), []).append(
                        _startup_once(what, tree, Path(tmp)))
    load1 = os.getloadavg()[0]
    table = Table(title=f"Start-up: a fresh process, median of {reps} (interleaved); wall "
                        "seconds, CPU seconds in brackets", title_justify="left")
    table.add_column("command", no_wrap=True)
    for tree_name, _ in trees:
        table.add_column(tree_name, justify="right")
    table.add_column("× floor", justify="right")
    table.add_column("aim", justify="right")

    def med(name: str, tree_name: str, i: int) -> float:
        return statistics.median(x[i] for x in times[(name, tree_name)])

    mine = trees[-1][0]
    floor = med(STARTUP[0][0], mine, 0)
    for name, _ in STARTUP:
        cells = [f"{med(name, t, 0):.3f} ({med(name, t, 1):.3f})" if (name, t) in times else "—"
                 for t, _ in trees]
        aim = STARTUP_AIMS.get(name)
        table.add_row(name, *cells, f"{med(name, mine, 0) / floor:.2f}",
                      f"≤ {aim:.2f}" if aim else "—")
    console.print(table)
    console.print(f"The aims are for a quiet machine, where the floor takes about 0.24 s; here "
                  f"it takes {floor:.3f} s. Load average (1 min) {load0:.2f} before, "
                  f"{load1:.2f} after; {machine_line()}")


# --------------------------------------------------------------------------- the aims

TINY = ["episodes=1", "plots=false"]
AIMS = {"tiny": 0.45, "figures": 0.4, "sweep": 30.0}  # s, wall, median (issue 27)


def _sweep_figures_once(tree: Path, episodes: int, tmp: Path) -> tuple[float, float]:
    """(wall, CPU) seconds of the Table 7.2 sweep with figures on the batched launcher, the
    apf of `tree` (figures_bench.sweep's command); CPU: the command and every process it
    started (user + system)."""
    d = tmp / f"sweep-{time.monotonic_ns()}"
    cmd = [*apf_command(tree), "-m", *SWEEP_GRID, f"episodes={episodes}",
           "plots=true", "progress=false", "hydra/launcher=batched", f"hydra.sweep.dir={d}"]
    env = {**os.environ, "PYTHONPATH": str(tree)} if tree != ROOT else None
    times = _timed(cmd, tree, env, f"bench --aims: the sweep in {tree}")
    shutil.rmtree(d, ignore_errors=True)
    return times


def aims(args, console, other: Path) -> None:
    """The speed aims of issue 27 (`--aims --against REV`), each beside the same command on
    commit REV, the trees alternating (REV, this tree, REV, ...), medians: the shortest run
    (`apf episodes=1 plots=false`, --reps, default 5), the eight figures of a run drawn
    again in a process (1 and 8 seeds; benchmarks/figures_bench.py, 3 processes each) and
    the Table 7.2 sweep with figures on the batched launcher (--aims-sweep-reps, default 1).
    Wall seconds, CPU seconds in brackets (the figures': this process only, the forked
    helper's share not in it)."""
    import tempfile

    import figures_bench
    from rich.table import Table

    reps = args.reps or (3 if args.quick else 5)
    fig_reps = 2 if args.quick else 3
    episodes = 500 if args.quick else 2500
    trees = [(args.against, other), ("this tree", ROOT)]
    got: dict[tuple[str, str], list[tuple[float, float]]] = {}
    load0 = os.getloadavg()[0]

    def add(row: str, tree_name: str, value: tuple[float, float]) -> None:
        got.setdefault((row, tree_name), []).append(value)

    with tempfile.TemporaryDirectory(prefix="apf-bench-aims-") as tmp:
        for _ in range(reps):
            for name, tree in trees:
                add("tiny", name, _startup_once(("apf", TINY), tree, Path(tmp)))
        console.print("  the shortest run: done", style="dim")
        for seeds in (1, 8):
            for _ in range(fig_reps):
                for name, tree in trees:
                    r = figures_bench._figures(tree, seeds)
                    add(f"figures{seeds}", name, (r["again_s"], r["again_cpu"]))
            console.print(f"  the run figures, {seeds} seed(s): done", style="dim")
        for _ in range(args.aims_sweep_reps):
            for name, tree in trees:
                add("sweep", name, _sweep_figures_once(tree, episodes, Path(tmp)))
        console.print("  the Table 7.2 sweep with figures: done", style="dim")
    load1 = os.getloadavg()[0]
    rows = [("tiny", f"apf {' '.join(TINY)}", AIMS["tiny"]),
            ("figures1", "the 8 run figures, 1 seed, drawn again in a process", AIMS["figures"]),
            ("figures8", "the 8 run figures, 8 seeds, drawn again in a process", AIMS["figures"]),
            ("sweep", f"Table 7.2 sweep with figures, batched, episodes={episodes}", AIMS["sweep"])]
    table = Table(title=f"The speed aims: {args.against} and this tree, interleaved; median "
                        "wall seconds, CPU seconds in brackets", title_justify="left")
    for col in ("command", args.against, "this tree", "ratio", "aim"):
        table.add_column(col, justify="left" if col == "command" else "right", no_wrap=True)

    def med(row: str, name: str, i: int) -> float:
        return statistics.median(x[i] for x in got[(row, name)])

    for key, label, aim in rows:
        a, b = (med(key, t, 0) for t, _ in trees)
        table.add_row(label, *(f"{med(key, t, 0):.3f} ({med(key, t, 1):.3f})" for t, _ in trees),
                      f"{b / a:.2f}", f"≤ {aim:g}")
    console.print(table)
    console.print(f"repetitions: {reps} (the shortest run), {fig_reps} processes (figures), "
                  f"{args.aims_sweep_reps} (sweep); load average (1 min) {load0:.2f} before, "
                  f"{load1:.2f} after; {machine_line()}")
