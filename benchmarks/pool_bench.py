"""The workloads the training pool feeds (`make bench`), beside the same commands on an
earlier commit: wall and CPU seconds, peak memory, the load.

    .venv/bin/python benchmarks/pool_bench.py --against 31995e8       # the commit before the pool
    .venv/bin/python benchmarks/pool_bench.py --against 31995e8 --reps 3 --write-doc docs/performance.md

Workloads (each a fresh command in a fresh directory; `--against REV` runs REV's apf from a
worktree of REV with its own PYTHONPATH, common.checkout_tree):
1. `make reproduce-thesis`, scaled down to 500 episodes (`--thesis-episodes`; 2500 is the
   real size): the six sweeps with every figure and report, the three 12-map studies and
   REPORT.md; a tree without `--robustness-maps` runs the studies after the sweeps, one by
   one, as its Makefile did;
2. `apf-robustness family=setup1 maps=2 seeds=4 episodes=500` (plots=false);
3. the Table 7.2 sweep (common.SWEEP_GRID, 2500 episodes) with `hydra/launcher=batched`,
   plots=false and plots=true.
The trees alternate (REV, this tree, REV, ...) and every row is the median of its --reps
(default 1, 3, 3, 1: the reproduction and the sweep with figures cost minutes).
"pool ns / agent-move": this tree's whole pool (its end line: wall seconds of the pool over
its agent-moves, tails and refills included; median). CPU seconds are user + system of the
command and every process it waited for; peak RSS is
the largest single process's (ru_maxrss of the children). The machine is shared: the load
average is printed with the table. The Table 7.2 sweep's outputs of the two trees are
compared (summary.json but for times, episodes.npz bit for bit).
"""
from __future__ import annotations

import argparse
import os
import re
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))


def _env(tree: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("APF_POOL", "APF_POOL_KEY")}
    if tree != ROOT:
        env["PYTHONPATH"] = str(tree)
    return env


# runs a command and prints what it and the processes it waited for used: a fresh process,
# so that ru_maxrss (the largest process's peak, kept for the life of the waiting process)
# is this command's alone
WRAP = ("import json, resource, subprocess, sys; r = subprocess.run(sys.argv[1:]); "
        "u = resource.getrusage(resource.RUSAGE_CHILDREN); "
        "print(json.dumps([r.returncode, u.ru_utime + u.ru_stime, u.ru_maxrss]), file=sys.stderr)")


def run(cmd: list[str], tree: Path, cwd: Path) -> dict:
    """One command: wall, CPU (its own and every process it waited for), peak RSS of its
    largest process."""
    import json

    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", WRAP, *cmd], cwd=cwd, env=_env(tree),
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    code, cpu, rss = json.loads(proc.stderr.strip().splitlines()[-1])
    if code:
        raise SystemExit(f"pool_bench: {' '.join(cmd)} failed ({tree}):\n{proc.stderr[-3000:]}")
    return {"wall": wall, "cpu": cpu, "rss": rss / 1024, "stdout": proc.stdout,
            "stderr": proc.stderr}


POOL_LINE = re.compile(r"([\d,]+) agent-moves in ([\d.]+) s, (\d+) ns per agent-move")


def pool_ns(stderr: str) -> float | None:
    """The whole pool's ns per agent-move from a command's end line (apfcli.run.feed.rate_line;
    a tree before it prints none)."""
    found = POOL_LINE.findall(stderr)
    return float(found[-1][2]) if found else None


def workloads(episodes_thesis: int, seeds_thesis: int, maps: int, episodes_robust: int,
              thesis_maps: int = 12, seeds_robust: int = 4) -> list[tuple[str, callable]]:
    from common import SWEEP_GRID, tree_bin

    def thesis(d: Path, tree: Path) -> list[str]:
        """`make reproduce-thesis`: the six sweeps and the three 12-map studies; a tree
        whose reproduction cannot feed the studies to its pool runs them after it, one
        study after another (its Makefile's thesis-robustness)."""
        sweeps = [str(tree_bin(tree) / "python"), "-m", "apfcli.report", "--reproduce", str(d / "thesis"),
                  "--quiet", "--set", f"episodes={episodes_thesis}",
                  *(("--set", f"seeds={seeds_thesis}") if seeds_thesis else ())]
        study = [f"episodes={episodes_thesis}", f"seeds={seeds_robust}"]
        if "--robustness-maps" in (tree / "apfcli" / "report" / "cli.py").read_text():
            return [*sweeps, "--robustness-maps", str(thesis_maps),
                    *(x for s in study for x in ("--robustness-set", s))]
        steps = [" ".join(shlex.quote(x) for x in sweeps)] + [
            " ".join([str(tree_bin(tree) / "apf-robustness"), f"family={f}", f"maps={thesis_maps}",
                      "resume=true", "progress=false", f"out={d / 'thesis' / 'robustness' / f}",
                      *study]) for f in ("setup1", "setup2", "setup3")]
        return ["sh", "-c", " && ".join(steps)]

    def robustness(d: Path, tree: Path) -> list[str]:
        return [str(tree_bin(tree) / "apf-robustness"), "family=setup1", f"maps={maps}", "seeds=4",
                f"episodes={episodes_robust}", "plots=false", "progress=false",
                f"out={d / 'study'}"]

    def t72(plots: bool):
        def cmd(d: Path, tree: Path) -> list[str]:
            return [str(tree_bin(tree) / "apf"), "-m", *SWEEP_GRID, "hydra/launcher=batched",
                    f"plots={str(plots).lower()}", "progress=false", f"hydra.sweep.dir={d / 'sweep'}"]
        return cmd

    sweep_set = f"episodes={episodes_thesis}" + (f" seeds={seeds_thesis}" if seeds_thesis else "")
    return [(f"make reproduce-thesis THESIS_SET='{sweep_set}' "
             f"THESIS_ROBUST_SET='episodes={episodes_thesis} seeds={seeds_robust}' "
             f"({thesis_maps} maps a family)", thesis),
            (f"apf-robustness family=setup1 maps={maps} seeds=4 episodes={episodes_robust}",
             robustness),
            ("Table 7.2 sweep, batched launcher, plots=false", t72(False)),
            ("Table 7.2 sweep, batched launcher, plots=true", t72(True))]


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--against", default="31995e8", metavar="REV", help="the commit to compare with")
    p.add_argument("--reps", type=int, nargs="+", default=[1, 3, 3, 1], help="repetitions per "
                   "tree (median), one number for all workloads or one per workload (1-4)")
    p.add_argument("--thesis-episodes", type=int, default=500)
    p.add_argument("--thesis-seeds", type=int, default=4, help="seeds of every thesis sweep "
                   "(0: each preset's own, as make reproduce-thesis)")
    p.add_argument("--thesis-robust-seeds", type=int, default=4, help="seeds of the "
                   "reproduction's map-family studies")
    p.add_argument("--thesis-maps", type=int, default=12, help="maps of each family's study")
    p.add_argument("--maps", type=int, default=2)
    p.add_argument("--robust-episodes", type=int, default=500)
    p.add_argument("--only", nargs="*", type=int, help="workload numbers (1-4) to run")
    p.add_argument("--write-doc", metavar="PAGE", help="write the table into PAGE's generated "
                   "block `make bench: pool`")
    args = p.parse_args(argv)

    from common import checkout_tree, machine_line, same_sweeps, write_console_doc
    from rich.console import Console
    from rich.table import Table

    console = Console(width=max(Console().width, 120), record=bool(args.write_doc))
    other = checkout_tree(args.against)
    trees = [(args.against, other), ("this tree", ROOT)]
    loads = [os.getloadavg()]
    todo = workloads(args.thesis_episodes, args.thesis_seeds, args.maps, args.robust_episodes,
                     args.thesis_maps, args.thesis_robust_seeds)
    reps = {name: (args.reps[i] if len(args.reps) > 1 else args.reps[0])
            for i, (name, _) in enumerate(todo)}
    if args.only:
        todo = [todo[i - 1] for i in args.only]
    got: dict[tuple[str, str], list[dict]] = {}
    same: list[bool] = []
    with tempfile.TemporaryDirectory(prefix="apf-bench-pool-") as tmp:
        for rep in range(max(reps[name] for name, _ in todo)):
            for name, cmd in todo:
                if rep >= reps[name]:
                    continue
                dirs = {}
                for tname, tree in trees:
                    d = Path(tmp) / f"{rep}-{len(got)}-{tname.replace(' ', '_')}"
                    d.mkdir()
                    r = run(cmd(d, tree), tree, d)
                    got.setdefault((name, tname), []).append(r)
                    dirs[tname] = d
                    console.print(f"  {name} · {tname}: {r['wall']:.1f} s wall, {r['cpu']:.1f} s "
                                  f"CPU, {r['rss']:.0f} MiB (load {os.getloadavg()[0]:.2f})",
                                  style="dim")
                if "Table 7.2" in name and "plots=false" in name:
                    same.append(same_sweeps(*(dirs[t] / "sweep" for t, _ in trees)))
                for d in dirs.values():
                    shutil.rmtree(d, ignore_errors=True)
                loads.append(os.getloadavg())
    table = Table(title=f"The pool's workloads: {args.against} against this tree (median of "
                        "reps, interleaved; wall s, CPU s in brackets, peak RSS MiB of the "
                        "largest process)", title_justify="left")
    table.add_column("workload")
    for tname, _ in trees:
        table.add_column(tname, justify="right")
    table.add_column("wall ×", justify="right")
    table.add_column("pool ns / agent-move", justify="right")
    table.add_column("reps", justify="right")
    for name, _ in todo:
        cells, walls = [], []
        for tname, _ in trees:
            rs = got[(name, tname)]
            w, c = statistics.median(r["wall"] for r in rs), statistics.median(r["cpu"] for r in rs)
            walls.append(w)
            cells.append(f"{w:.1f} ({c:.1f}) · {max(r['rss'] for r in rs):.0f} MiB")
        ns = [x for r in got[(name, trees[-1][0])] if (x := pool_ns(r["stderr"])) is not None]
        table.add_row(name, *cells, f"{walls[0] / walls[1]:.2f}",
                      f"{statistics.median(ns):,.0f}" if ns else "—", str(reps[name]))
    console.print(table)
    console.print(f"Table 7.2 sweep outputs of both trees identical (summary.json but for times, "
                  f"episodes.npz bit for bit): {all(same) if same else 'not compared'}; load "
                  f"average (1, 5, 15 min) " + " → ".join(f"{a:.2f}/{b:.2f}/{c:.2f}"
                                                         for a, b, c in (loads[0], loads[-1]))
                  + f" (start → end); {machine_line()}")
    if args.write_doc:
        write_console_doc(args.write_doc, "make bench: pool", "benchmarks/pool_bench.py", argv,
                          console)


if __name__ == "__main__":
    main()
