"""Start-up, trainer throughput (ns per agent-move as the batch grows) and the default run.

    make bench                      # or: .venv/bin/python benchmarks/bench.py
    .venv/bin/python benchmarks/bench.py --startup-only --against REV   # start-up, REV vs here
    .venv/bin/python benchmarks/bench.py --aims --against f1eaae7   # the speed aims, REV vs here
    .venv/bin/python benchmarks/bench.py --quick          # fewer episodes and repetitions
    .venv/bin/python benchmarks/bench.py --sizes 1 8 64   # some batch sizes only
    make bench-compare REV=<commit>                       # this tree against REV, interleaved

Every measurement runs in a fresh subprocess (so its peak memory, ru_maxrss, is its own)
and trains through the library (`apfcli.run.training.train_config`, setup 1): B agents = B seeds in one
batch. Time is the trainer's own (`train_time_s`: setup, learning, no metrics or plots);
ns per agent-move = time / moves summed over the B agents. The median of the repetitions
is shown. The machine is shared: the load average is printed with the table.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from common import SWEEP_GRID, checkout_tree, machine_line, same_sweeps, write_console_doc
from startup import aims, startup

ROOT = Path(__file__).resolve().parents[1]
LEVELS = {"1": {"level": "1", "kappa": 15.0}, "3b": {"level": "3b", "tau": 5.0, "q": 40.0}}
# the other levels of the thesis presets' mix, for the pool's reference at B = 1024 only
MIX_LEVELS = {**LEVELS, "4": {"level": "4"}, "3c": {"level": "3c", "tau": 5.0, "q": 40.0}}
SIZES = (1, 8, 64, 256, 1024)


def plan(quick: bool) -> dict[int, tuple[int, int]]:
    """B -> (episodes, repetitions). The lock-step sizes (B ≥ 64) all run the same episodes:
    a move early in training (exploring, long episodes) costs more than a late one, and the
    fixed set-up weighs more in a short run, so only equal runs compare per move."""
    if quick:
        return {1: (2500, 3), 8: (500, 3), 64: (200, 3), 256: (200, 3), 1024: (200, 1)}
    return {1: (2500, 5), 8: (2500, 3), 64: (1000, 3), 256: (1000, 3), 1024: (1000, 3)}


# --------------------------------------------------------------------------- one measurement

def one(level: str, batch: int, episodes: int) -> dict:
    """Train once in this process; returns times, moves and peak RSS (run as --one)."""
    import resource

    from common import train_config

    t0 = time.perf_counter()
    run = train_config(**MIX_LEVELS[level], seeds=batch, episodes=episodes, seed=0)
    wall = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    return {"train_s": run.train_time_s, "call_s": wall, "moves": run.moves_total,
            "peak_rss_mib": rss / 1024}


def measure(level: str, batch: int, episodes: int, tree: Path = ROOT) -> dict:
    """One measurement in a fresh process, with the apfcli of `tree` (a checkout)."""
    env = {**os.environ, "PYTHONPATH": str(tree)} if tree != ROOT else None
    out = subprocess.run([sys.executable, __file__, "--one", level, str(batch), str(episodes)],
                         capture_output=True, text=True, cwd=tree, env=env)
    if out.returncode:
        raise SystemExit(f"bench: B={batch} level {level} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


# --------------------------------------------------------------------------- the table

def throughput(args, console) -> list[dict]:
    from rich.table import Table

    steps = plan(args.quick)
    rows = []
    load0 = os.getloadavg()[0]
    for level in args.levels:
        for batch in args.sizes:
            episodes, reps = steps.get(batch, (500, 3))
            if args.reps:
                reps = args.reps
            runs = [measure(level, batch, episodes) for _ in range(reps)]
            ns = statistics.median(r["train_s"] / r["moves"] * 1e9 for r in runs)
            rows.append({"level": level, "B": batch, "episodes": episodes, "reps": reps,
                         "moves": runs[0]["moves"], "ns": ns,
                         "train_s": statistics.median(r["train_s"] for r in runs),
                         "rss": max(r["peak_rss_mib"] for r in runs)})
            console.print(f"  level {level:>2}  B={batch:<5} {ns:9.0f} ns/agent-move", style="dim")
    load1 = os.getloadavg()[0]

    table = Table(title="Trainer throughput, setup 1 (median of reps; time = trainer only)")
    for name, just in (("level", "left"), ("B", "right"), ("episodes", "right"),
                       ("agent-moves", "right"), ("ns / agent-move", "right"),
                       ("agent-moves / s", "right"), ("train s", "right"),
                       ("peak RSS MiB", "right"), ("reps", "right")):
        table.add_column(name, justify=just, no_wrap=True)
    for r in rows:
        table.add_row("1 (κ=15)" if r["level"] == "1" else "3b (τ=5, q=40)", str(r["B"]),
                      str(r["episodes"]), f"{r['moves']:,}", f"{r['ns']:,.0f}",
                      f"{1e9 / r['ns']:,.0f}", f"{r['train_s']:.2f}", f"{r['rss']:,.0f}",
                      str(r["reps"]))
    console.print(table)
    console.print(f"load average (1 min) {load0:.2f} before, {load1:.2f} after; {machine_line()}")
    return rows


def default_run(args, console) -> None:
    """The default experiment (setup 1, level 1, κ = 15, 2500 episodes, one seed)."""
    reps = args.reps or (3 if args.quick else 5)
    runs = [measure("1", 1, 2500) for _ in range(reps)]
    t = statistics.median(r["train_s"] for r in runs)
    mv = runs[0]["moves"]
    every = ", ".join(f"{r['train_s']:.3f}" for r in runs)
    console.print(f"default run (setup 1, level 1, κ=15, 2500 episodes, seed 0): "
                  f"[bold]{t:.3f} s[/bold] training, {mv:,} moves, "
                  f"{t / mv * 1e6:.1f} µs/move (median of {reps}; all: {every})")


# --------------------------------------------------------------------------- sweep timing
# (the owner of hydra_plugins/ keeps this section)

def _sweep_once(outdir: Path, args: list[str]) -> dict:
    """`apf -m SWEEP_GRID args` into outdir: wall time, and the phases the batched
    launcher reports on stderr (compose, train, write)."""
    import re

    t0 = time.perf_counter()
    proc = subprocess.run([str(Path(sys.executable).with_name("apf")), "-m", *SWEEP_GRID,
                           *args, f"hydra.sweep.dir={outdir}"],
                          capture_output=True, text=True, cwd=outdir.parent)
    wall = time.perf_counter() - t0
    if proc.returncode:
        raise SystemExit(f"bench --sweep: {' '.join(args)} failed:\n{proc.stderr[-2000:]}")
    err = " ".join(proc.stderr.split())
    phases = {k: float(v) for k, v in re.findall(r"(compose|train|write) ([\d.]+) s", err)}
    return {"wall_s": wall, "jobs": sum(p.is_dir() for p in outdir.iterdir()), **phases}


def sweep(args, console) -> None:
    """Table 7.2 sweep timing (`--sweep`): the thesis grid (level 3b on setup 1, τ ∈
    {1,5,15,20,30} × q ∈ {0,1,20,40,60,100}, 4 seeds, 2500 episodes: 30 jobs, 120 agents)
    through `apf -m` in a fresh directory, with the basic launcher and with
    `hydra/launcher=batched`, plots=false; then the cost of the figures: drawn by the jobs
    (plots=true, n_plot_jobs=1), and drawn afterwards by `apf-report --job-figures` with one
    process and one per core (these rows include apf-report's own report). --quick: 500
    episodes. The wall time includes what
    every sweep pays before a launcher starts: process start, apf's preflight (every job
    composed and validated) and Hydra's sweep check (every job composed once more)."""
    import tempfile

    from rich.table import Table

    episodes = 500 if args.quick else 2500
    cores = os.cpu_count() or 1
    runs = [("basic", ["plots=false"]),
            ("batched", ["hydra/launcher=batched", "plots=false"]),
            ("batched, plots=true", ["hydra/launcher=batched", "plots=true",
                                     "hydra.launcher.n_plot_jobs=1"])]
    load0 = os.getloadavg()[0]
    out = {}
    with tempfile.TemporaryDirectory(prefix="apf-bench-sweep-") as tmp:
        for i, (name, extra) in enumerate(runs):
            d = Path(tmp) / str(i)
            out[name] = _sweep_once(d, [*extra, f"episodes={episodes}"])
            out[name]["dir"] = d
        same = same_sweeps(out["basic"]["dir"], out["batched"]["dir"])
        # the figures drawn afterwards, on copies of the batched plots=false sweep
        for n in sorted({1, cores}):
            d = Path(tmp) / f"figures{n}"
            shutil.copytree(out["batched"]["dir"], d)
            t0 = time.perf_counter()
            proc = subprocess.run([str(Path(sys.executable).with_name("apf-report")), "--quiet",
                                   "--job-figures", "--parallel", str(n), str(d)],
                                  capture_output=True, text=True)
            if proc.returncode:
                raise SystemExit(f"bench --sweep: apf-report --job-figures failed:\n{proc.stderr[-2000:]}")
            out[f"+ apf-report --job-figures --parallel {n} (figures, then the report)"] = {
                "wall_s": time.perf_counter() - t0}
        load1 = os.getloadavg()[0]
    table = Table(title=f"Table 7.2 sweep ({' '.join(SWEEP_GRID)} episodes={episodes}; "
                        f"{out['basic']['jobs']} jobs)", title_justify="left")
    for col in ("launcher", "wall s", "× basic", "compose s", "train s", "write s"):
        table.add_column(col, justify="left" if col == "launcher" else "right")
    base = out["basic"]["wall_s"]
    for name, r in out.items():
        table.add_row(name, f"{r['wall_s']:.1f}",
                      f"{base / r['wall_s']:.1f}" if "figures" not in name else "—",
                      *(f"{r[k]:.2f}" if k in r else "—" for k in ("compose", "train", "write")))
    console.print(table)
    console.print(f"batched outputs identical to basic (summary.json but for times, "
                  f"episodes.npz bit for bit): {same}; load average (1 min) {load0:.2f} "
                  f"before, {load1:.2f} after; {machine_line()}")


# --------------------------------------------------------------------------- the pool

# the thesis presets' jobs (conf/experiment/*.yaml; +variant spelled out): name -> [overrides]
POOL_PRESETS = {
    "table7_1": [{"setup": "1", **v} for v in (
        {"level": "1", "kappa": 0.0}, {"level": "1", "kappa": 15.0}, {"level": "4"},
        {"level": "3b", "tau": 5.0, "q": 40.0}, {"level": "3c", "tau": 5.0, "q": 40.0})],
    "table7_2": [{"setup": "1", "level": "3b", "tau": t, "q": q}
                 for t in (1, 5, 15, 20, 30) for q in (0, 1, 20, 40, 60, 100)],
    "kappa_tradeoff": [{"setup": "1", "level": "1", "kappa": k} for k in (1, 5, 10, 15, 20, 25, 30, 35)],
    "setup2": [{"setup": "2", "level": "1", "kappa": k} for k in (2, 12, 20, 25)],
    "setup3": [{"setup": "3", "level": "1", "kappa": k} for k in (14, 18, 25)],
}
POOL_SEEDS = 8


def pool_agents(episodes: int):
    """The presets' agents (8 seeds per job, `episodes` each instead of 2500) as PoolAgents,
    one World per setup; and the presets' jobs grouped as the batched launcher does."""
    import dataclasses

    from common import apf_module

    from apfcli.learn.pool import PoolAgent

    from_dict = apf_module("config").from_dict
    training = apf_module("training")
    agent_specs, shared_of, world_from_config = (training.agent_specs, training.shared_of,
                                                 training.world_from_config)

    worlds, agents, batches, base = {}, [], {}, {}
    for preset, jobs in POOL_PRESETS.items():
        for j, over in enumerate(jobs):
            # one composed config per setup and level (composing is slow); the job's κ, τ,
            # q set on its specs, as agent_specs reads them from a config that sets them
            key = (over["setup"], over["level"])
            if key not in base:
                base[key] = from_dict({"setup": over["setup"], "level": over["level"],
                                       "seeds": POOL_SEEDS, "episodes": episodes,
                                       "plots": False})
            cfg = base[key]
            w = worlds.setdefault(over["setup"], world_from_config(cfg))
            sh = shared_of(cfg)
            params = {k: float(v) for k, v in over.items() if k in ("kappa", "tau", "q")}
            for spec in (dataclasses.replace(x, **params) for x in agent_specs(cfg)):
                agents.append(PoolAgent((preset, j, spec.seed), w, spec, sh))
                batches.setdefault(preset, []).append(agents[-1])
    return agents, batches


def pool_one(episodes: int, width: int, mode: str) -> dict:
    """Train the presets' agents once in this process (run as --pool-one): `pool` in one
    training pool of `width` slots (0: pool_width), or `presets` one lock-step batch per
    preset (what the batched launcher trains). Wall and CPU seconds, moves, peak RSS."""
    import resource

    from common import train_agents

    from apfcli.learn.pool import PoolStats, pool_width, train_pool

    agents, batches = pool_agents(episodes)
    got = {}
    stats = PoolStats()
    w = width or pool_width(agents)
    t0, c0 = time.perf_counter(), time.process_time()
    by_level: dict[str, int] = {}
    if mode == "pool":
        train_pool(agents, on_result=got.__setitem__, width=w, stats=stats)
        moves = stats.moves
        for a in agents:
            m = int(got[a.key].records[:, 2].sum())
            by_level[a.spec.level] = by_level.get(a.spec.level, 0) + m
    else:
        moves = 0
        for group in batches.values():
            rs = train_agents(group[0].world, [a.spec for a in group], group[0].shared)
            moves += int(sum(r.records[:, 2].sum() for r in rs))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {"wall_s": wall, "cpu_s": cpu, "moves": moves, "agents": len(agents),
            "width": w if mode == "pool" else max(len(g) for g in batches.values()),
            "occupancy": stats.occupancy if mode == "pool" else None,
            "moves_by_level": by_level, "peak_rss_mib": rss / 1024}


def pool_section(args, console) -> None:
    """The training pool (`--pool`) on the thesis presets' agent mix (table7_1, table7_2,
    kappa_tradeoff, setup2, setup3: 50 jobs × 8 seeds), episodes scaled from 2500 to
    --pool-episodes: one batch per preset (the batched launcher's grouping, before the
    pool), the pool at its memory-budget width and at a narrow width that refills; beside
    lock-step at B = 1024 for levels 1 and 3b (the throughput table's rows). Fresh
    processes, interleaved repetitions, medians."""
    from rich.table import Table

    eps = args.pool_episodes
    runs = [("one batch per preset (before)", 0, "presets"), ("pool, budget width", 0, "pool"),
            ("pool, 128 slots (refilled)", 128, "pool")]
    reps = args.reps or 1
    load0 = os.getloadavg()[0]
    out: dict = {name: [] for name, _, _ in runs}
    for _ in range(reps):
        for name, width, mode in runs:
            proc = subprocess.run([sys.executable, __file__, "--pool-one", str(eps), str(width),
                                   mode], capture_output=True, text=True, cwd=ROOT)
            if proc.returncode:
                raise SystemExit(f"bench --pool: {name} failed:\n{proc.stderr[-2000:]}")
            out[name].append(json.loads(proc.stdout.strip().splitlines()[-1]))
    ref = {}
    mix = out["pool, budget width"][0]["moves_by_level"]
    if not args.no_pool_reference:
        for level in sorted(mix, key=lambda lv: -mix[lv]):
            r = measure(level, 1024, 200)
            ref[level] = r["train_s"] / r["moves"] * 1e9
    load1 = os.getloadavg()[0]
    table = Table(title=f"Training pool: the thesis presets' agents ({POOL_SEEDS} seeds × "
                        f"{sum(len(j) for j in POOL_PRESETS.values())} jobs), {eps} episodes "
                        f"each (2500 / {2500 / eps:.3g}); median of {reps}", title_justify="left")
    for col in ("run", "width", "agent-moves", "wall s", "CPU s", "ns / agent-move",
                "mean busy slots", "peak RSS MiB"):
        table.add_column(col, justify="left" if col == "run" else "right")
    for name, rs in out.items():
        r = rs[0]
        wall = statistics.median(x["wall_s"] for x in rs)
        cpu = statistics.median(x["cpu_s"] for x in rs)
        table.add_row(name, str(r["width"]), f"{r['moves']:,}", f"{wall:.2f}", f"{cpu:.2f}",
                      f"{wall / r['moves'] * 1e9:,.0f}",
                      f"{r['occupancy']:.0f}" if r["occupancy"] is not None else "—",
                      f"{max(x['peak_rss_mib'] for x in rs):,.0f}")
    for level, ns in ref.items():
        table.add_row(f"lock-step, level {level}, B = 1024, 200 episodes "
                      f"({mix[level] / sum(mix.values()):.0%} of the pool's moves)", "1024",
                      "—", "—", "—", f"{ns:,.0f}", "1024", "—")
    lines = []
    if ref:  # the same levels at full width, weighted by the pool's moves of each (the aim: 1.5x)
        same = sum(mix[lv] * ns for lv, ns in ref.items()) / sum(mix[lv] for lv in ref)
        rs = out["pool, budget width"]
        pool_ns = statistics.median(x["wall_s"] for x in rs) / rs[0]["moves"] * 1e9
        lines.append(f"pool (budget width) {pool_ns:,.0f} ns per agent-move against "
                     f"{same:,.0f} ns at B = 1024 for the same levels (weighted by the pool's "
                     f"moves of each): {pool_ns / same:.2f}x (aim: at most 1.5x)")
    from rich.console import Console

    sub = Console(width=console.width, record=True, file=open(os.devnull, "w"))
    for c in (console, sub):
        c.print(table)
        for line in lines:
            c.print(line)
        c.print(f"load average (1 min) {load0:.2f} before, {load1:.2f} after; {machine_line()}")
    page = args.pool_doc or args.write_doc
    if page:  # the pool's own block of the page too (docs/performance.md, "The training pool")
        from apfcli.report.docblock import replace_block

        replace_block(page, "bench --pool", f"`benchmarks/bench.py {' '.join(sys.argv[1:])}`, "
                      f"{time.strftime('%Y-%m-%d %H:%M')}:\n\n```\n"
                      f"{sub.export_text().rstrip()}\n```")


# --------------------------------------------------------------------------- A/B

def compare(args, console) -> None:
    """This tree against commit args.against, on the same machine in one run: for every
    size, the repetitions alternate between the two trees (A B A B ...), so a change in the
    machine's speed hits both alike; medians side by side."""
    from rich.table import Table

    other = checkout_tree(args.against)
    steps = plan(args.quick)
    table = Table(title=f"this tree against {args.against} (median ns per agent-move; "
                        "repetitions interleaved)", title_justify="left")
    for col in ("level", "B", "episodes", f"{args.against}", "this tree", "ratio", "reps"):
        table.add_column(col, justify="left" if col == "level" else "right")
    load0 = os.getloadavg()[0]
    for level in args.levels:
        for batch in args.sizes:
            episodes, reps = steps.get(batch, (500, 3))
            reps = args.reps or max(reps, 3)
            a, b = [], []
            for _ in range(reps):
                for tree, out in ((other, a), (ROOT, b)):
                    r = measure(level, batch, episodes, tree)
                    out.append(r["train_s"] / r["moves"] * 1e9)
            ma, mb = statistics.median(a), statistics.median(b)
            console.print(f"  level {level:>2}  B={batch:<5} {ma:9.0f} -> {mb:9.0f} ns",
                          style="dim")
            table.add_row(level, str(batch), str(episodes), f"{ma:,.0f}", f"{mb:,.0f}",
                          f"{mb / ma:.3f}", str(reps))
    console.print(table)
    console.print(f"load average (1 min) {load0:.2f} before, {os.getloadavg()[0]:.2f} after; "
                  f"{machine_line()}")


# --------------------------------------------------------------------------- main

def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="fewer episodes and repetitions")
    p.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), help="batch sizes B")
    p.add_argument("--levels", nargs="+", default=list(LEVELS), choices=list(LEVELS))
    p.add_argument("--reps", type=int, default=0, help="repetitions (default: by B)")
    p.add_argument("--no-default", action="store_true", help="skip the default-run timing")
    p.add_argument("--no-throughput", action="store_true", help="skip the batch-size table")
    p.add_argument("--sweep", action="store_true", help="also time the Table 7.2 sweep")
    p.add_argument("--no-startup", action="store_true", help="skip the start-up timing (apf "
                   "--help, the shortest run, the import floors)")
    p.add_argument("--startup-only", action="store_true", help="only the start-up timing "
                   "(with --against REV: REV's and this tree's)")
    p.add_argument("--write-doc", metavar="PAGE", help="also write everything printed into "
                   "PAGE's generated block (`make bench`: docs/performance.md)")
    p.add_argument("--against", metavar="REV", help="compare the trainer with commit REV "
                   "(interleaved repetitions) instead of the usual tables")
    p.add_argument("--aims", action="store_true", help="only the speed aims (the shortest "
                   "run, a run's figures, the Table 7.2 sweep with figures), with --against "
                   "REV beside REV's")
    p.add_argument("--aims-sweep-reps", type=int, default=1, help="--aims: repetitions of "
                   "the sweep (default 1)")
    p.add_argument("--figures", action="store_true", help="also time the figures: per run, "
                   "the default run with and without, the Table 7.2 sweep with them, "
                   "make reproduce-thesis (benchmarks/figures_bench.py); with --against, "
                   "side by side with REV")
    p.add_argument("--pool", action="store_true", help="also time the training pool on the "
                   "thesis presets' agents, beside lock-step at B = 1024")
    p.add_argument("--pool-episodes", type=int, default=250, help="--pool: episodes per agent "
                   "(the presets run 2500)")
    p.add_argument("--no-pool-reference", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--pool-doc", metavar="PAGE", help="--pool: write its table into PAGE's "
                   "`bench --pool` block only")
    p.add_argument("--pool-one", nargs=3, help=argparse.SUPPRESS)
    p.add_argument("--one", nargs=3, metavar=("LEVEL", "B", "EPISODES"), help=argparse.SUPPRESS)
    p.add_argument("--figures-one", type=int, metavar="SEEDS", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.one:
        level, batch, episodes = args.one
        print(json.dumps(one(level, int(batch), int(episodes))))
        return
    if args.pool_one:
        eps, width, mode = args.pool_one
        print(json.dumps(pool_one(int(eps), int(width), mode)))
        return
    if args.figures_one:
        import figures_bench

        print(json.dumps(figures_bench.figures_once(args.figures_one)))
        return

    from rich.console import Console

    console = Console(width=max(Console().width, 120), record=bool(args.write_doc))
    if args.aims:
        if not args.against:
            raise SystemExit("bench --aims: give --against REV (the commit to compare with)")
        console.rule("apf speed aims")
        aims(args, console, checkout_tree(args.against))
        if args.write_doc:
            write_console_doc(args.write_doc, "make bench: aims", "benchmarks/bench.py", argv,
                              console)
        return
    console.rule("apf trainer benchmark")
    if args.startup_only:
        startup(args, console, checkout_tree(args.against) if args.against else None)
    elif args.against:
        if not args.no_startup:
            startup(args, console, checkout_tree(args.against))
        if not args.no_throughput:
            compare(args, console)
    else:
        if not args.no_startup:
            startup(args, console)
        if not args.no_default:
            default_run(args, console)
        if not args.no_throughput:
            throughput(args, console)
        if args.sweep:
            sweep(args, console)
        if args.pool:
            pool_section(args, console)
    if args.figures:  # what figures cost (benchmarks/figures_bench.py)
        import figures_bench

        console.rule("figures")
        figures_bench.section(args, console, checkout_tree(args.against) if args.against else None)
    if args.write_doc:
        write_console_doc(args.write_doc, "make bench", "benchmarks/bench.py", argv, console)


if __name__ == "__main__":
    main()
