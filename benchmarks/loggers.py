"""What each logger costs a default run: the logging time against the run's own time.

    make bench-loggers              # or: .venv/bin/python benchmarks/loggers.py
    .venv/bin/python benchmarks/loggers.py --reps 3 --loggers csv mlflow

Every repetition is a fresh process that runs the default experiment (setup 1, level 1,
κ = 15, 2500 episodes, one seed, figures on: compose, train, write the run directory) and
times it (wall and CPU), then logs that run with each logger twice: "first" is what a process pays for
its first job (importing the backend's package, opening its store, writing), "later" what
every further job of a sweep in the same process pays (the basic and batched launchers run
a sweep's jobs in one process). Both times are in the same process as the run, one after
the other; the percentages compare CPU times, which hold on a loaded machine too. MLflow's sqlite store is created
before the first repetition, as a lab's store exists already. The run's time leaves out
what `apf` adds around it (interpreter start, Hydra, the console table), so the percentages
are upper bounds. Loggers whose package is not installed are left out.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LOGGERS = ("csv", "tensorboard", "mlflow", "wandb")
NEEDS = {"tensorboard": "tensorboard", "mlflow": "mlflow", "wandb": "wandb"}


def installed(name: str) -> bool:
    import importlib.util

    return name not in NEEDS or importlib.util.find_spec(NEEDS[name]) is not None


def one(names: list[str], tmp: Path) -> dict:
    """One repetition in this process (run as --one): the run's time and each logger's."""
    t0, c0 = time.perf_counter(), time.process_time()
    from apfcli import from_dict
    from apfcli.loggers import log_job
    from apfcli.run.rundir import write_run
    from apfcli.run.training import train_config

    cfg = from_dict(progress=False)
    run = train_config(cfg)
    out = tmp / f"run-{os.getpid()}"
    write_run(out, run, plots=True)
    run_s, run_cpu = time.perf_counter() - t0, time.process_time() - c0
    times: dict[str, list[float]] = {}
    cpu: dict[str, list[float]] = {}
    for name in names:
        settings = {"tracking_uri": f"sqlite:///{tmp / 'mlflow.db'}"} if name == "mlflow" else {}
        for _ in range(2):
            t, c = time.perf_counter(), time.process_time()
            assert log_job({"logger": {name: settings}}, run, out) == [name]
            times.setdefault(name, []).append(time.perf_counter() - t)
            cpu.setdefault(name, []).append(time.process_time() - c)
    return {"run_s": run_s, "run_cpu": run_cpu, "times": times, "cpu": cpu}


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reps", type=int, default=5, help="repetitions (default 5)")
    p.add_argument("--loggers", nargs="+", default=list(LOGGERS), choices=LOGGERS)
    p.add_argument("--write-doc", metavar="PAGE", help="also write the table into PAGE's "
                   "generated block (docs/tracking.md)")
    p.add_argument("--one", metavar="TMP", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    names = [n for n in args.loggers if installed(n)]
    if args.one:
        print(json.dumps(one(names, Path(args.one))))
        return
    from rich.console import Console
    from rich.table import Table

    console = Console(width=max(Console().width, 110), record=bool(args.write_doc))
    progress = Console(stderr=True)  # not recorded: a wrapped line would leak into the doc
    load0 = os.getloadavg()[0]
    reps = []
    env = {**os.environ, "WANDB_SILENT": "true", "MLFLOW_DISABLE_TELEMETRY": "true"}
    with tempfile.TemporaryDirectory(prefix="apf-bench-loggers-") as d:
        if "mlflow" in names:  # the store exists, as a lab's does
            from mlflow.tracking import MlflowClient

            MlflowClient(tracking_uri=f"sqlite:///{Path(d) / 'mlflow.db'}").search_experiments()
        for rep in range(args.reps):
            out = subprocess.run([sys.executable, __file__, "--one", d, "--loggers", *names],
                                 capture_output=True, text=True, env=env)
            if out.returncode:
                raise SystemExit(f"bench: repetition {rep + 1} failed:\n{out.stderr[-3000:]}")
            r = json.loads(out.stdout.strip().splitlines()[-1])
            reps.append(r)
            progress.print(f"  rep {rep + 1}/{args.reps}: run {r['run_s']:.2f} s ({r['run_cpu']:.2f} CPU); "
                          + ", ".join(f"{n} {r['times'][n][0]:.2f}/{r['times'][n][1]:.2f} s"
                                      for n in names), style="dim")
    load1 = os.getloadavg()[0]
    run_s = statistics.median(r["run_s"] for r in reps)
    run_cpu = statistics.median(r["run_cpu"] for r in reps)
    t = Table(title=f"Logging a default run (median of {args.reps} processes; the run — compose, "
                    f"train, write — took {run_s:.2f} s, {run_cpu:.2f} s CPU)")
    for col in ("logger", "first job s", "CPU s", "% of run", "later job s", "CPU s", "% of run"):
        t.add_column(col, justify="left" if col == "logger" else "right")
    med = statistics.median
    for n in names:
        row = [n]
        for k in (0, 1):
            row += [f"{med(r['times'][n][k] for r in reps):.2f}", f"{med(r['cpu'][n][k] for r in reps):.2f}",
                    f"{100 * med(r['cpu'][n][k] / r['run_cpu'] for r in reps):.1f}"]
        t.add_row(*row)
    console.print(t)
    console.print("% of run: CPU time of the logging / CPU time of the run, in the same process "
                  "(the median over the processes; wall times swing with the machine's load). "
                  "W&B's CPU leaves out its wandb-core service process. Defaults: every = 1 "
                  "(csv, tensorboard), 10 (mlflow, wandb). Load average (1 min) "
                  f"{load0:.2f} before, {load1:.2f} after, {os.cpu_count()} CPUs.")
    if args.write_doc:
        from apfcli.report.docblock import replace_block

        text = console.export_text(clear=False)
        replace_block(args.write_doc, "make bench-loggers",
                      f"`benchmarks/loggers.py --reps {args.reps}`, {time.strftime('%Y-%m-%d')}:"
                      f"\n\n```\n{text.strip()}\n```")
        console.print(f"wrote the table into {args.write_doc}")


if __name__ == "__main__":
    main()
