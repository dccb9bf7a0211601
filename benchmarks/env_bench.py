"""Gymnasium env throughput: env-steps per second of apf/Grid-v0, one env, SyncVectorEnv
and the native vector env, with random actions; what gym.make costs; the safety layers.

    .venv/bin/python benchmarks/env_bench.py            # `make bench` runs it too
    .venv/bin/python benchmarks/env_bench.py --write-doc docs/gymnasium.md

Actions are drawn before timing (uniform over the 9 actions), so the figures are the env's
own cost; an env that ends is reset (the single env by hand, vector envs by autoreset).
Every figure is the median of the repetitions; each repetition runs for about `--seconds`.
Steps per CPU-second (this process's CPU time) are printed beside the wall-clock figures:
on a loaded machine they are the closer estimate of what a quiet one gives.
Setup 1, obs_mode multidiscrete. The machine is shared: the load average is printed.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time


def _steps_per_s(step_fn, actions, seconds: float) -> tuple[float, float]:
    """Run step_fn over `actions` (cycled) for about `seconds`: steps per second of wall
    time and of this process's CPU time (the latter is what a quiet machine would show as
    wall time, near enough, when other processes take the cores)."""
    n, t0, c0 = 0, time.perf_counter(), time.process_time()
    while True:
        for a in actions:
            step_fn(a)
        n += len(actions)
        dt = time.perf_counter() - t0
        if dt >= seconds:
            return n / dt, n / max(time.process_time() - c0, 1e-9)


def _cpu_name() -> str:
    """The CPU's model name (Linux's /proc/cpuinfo; platform.processor() is often empty)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "(CPU model unknown)"


def single(env, rng, seconds: float) -> tuple[float, float]:
    """One env, reset by hand at the end of an episode."""
    env.reset(seed=0)
    acts = rng.integers(0, 9, 4096).tolist()

    def step(a):
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return _steps_per_s(step, acts, seconds)


def vector(envs, rng, seconds: float) -> tuple[float, float]:
    """A vector env (autoreset); env-steps per second = steps × num_envs."""
    envs.reset(seed=0)
    acts = list(rng.integers(0, 9, (64, envs.num_envs)))
    wall, cpu = _steps_per_s(envs.step, acts, seconds)
    return wall * envs.num_envs, cpu * envs.num_envs


def make_times(gym, reps: int) -> tuple[float, float]:
    """(seconds of the first gym.make of a map in this process, median of the next)."""
    t0 = time.perf_counter()
    gym.make("apf/Grid-v0", setup="2")
    first = time.perf_counter() - t0
    later = []
    for _ in range(reps):
        t0 = time.perf_counter()
        gym.make("apf/Grid-v0", setup="2")
        later.append(time.perf_counter() - t0)
    return first, statistics.median(later)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--seconds", type=float, default=0.3, help="per repetition")
    p.add_argument("--sizes", type=int, nargs="+", default=[16, 256, 1024])
    p.add_argument("--write-doc", metavar="PAGE", help="also write the table into PAGE's "
                   "generated block `benchmarks/env_bench.py`")
    a = p.parse_args(argv)
    import gymnasium as gym
    import numpy as np
    from rich.console import Console
    from rich.table import Table

    import apfcli.gym as ag

    console = Console(width=120, record=bool(a.write_doc))
    load0 = os.getloadavg()[0]
    first, later = make_times(gym, 20)
    kw = {"setup": "1"}
    rows = []

    def measure(name, n_envs, fn, make):
        vals = [fn(make(), np.random.default_rng(r), a.seconds) for r in range(a.reps)]
        rows.append((name, n_envs, statistics.median(v[0] for v in vals),
                     statistics.median(v[1] for v in vals)))
        console.print(f"  {name:<40} N={n_envs:<5} {rows[-1][2]:>12,.0f} env-steps/s", style="dim")

    measure("ApfGridEnv (env.unwrapped)", 1, single, lambda: gym.make("apf/Grid-v0", **kw).unwrapped)
    measure("gym.make (with Gymnasium's checks)", 1, single, lambda: gym.make("apf/Grid-v0", **kw))
    measure("Shield(gym.make(...))", 1, single, lambda: ag.Shield(gym.make("apf/Grid-v0", **kw)))
    measure("all three safety layers", 1, single, lambda: ag.PotentialShaping(
        ag.Shield(ag.PotentialAction(gym.make("apf/Grid-v0", **kw)))))
    measure("SyncVectorEnv", 16, vector, lambda: gym.make_vec(
        "apf/Grid-v0", num_envs=16, vectorization_mode="sync", **kw))
    for n in a.sizes:
        measure("native vector env (vector_entry_point)", n, vector, lambda n=n: gym.make_vec(
            "apf/Grid-v0", num_envs=n, vectorization_mode="vector_entry_point", **kw))
    load1 = os.getloadavg()[0]

    table = Table(title=f"apf/Grid-v0 throughput, setup 1, random actions (median of {a.reps})",
                  title_justify="left")
    for col, just in (("env", "left"), ("N", "right"), ("env-steps / s", "right"),
                      ("µs / env-step", "right"), ("env-steps / CPU-s", "right")):
        table.add_column(col, justify=just)
    for name, n, v, c in rows:
        table.add_row(name, str(n), f"{v:,.0f}", f"{1e6 / v:.2f}", f"{c:,.0f}")
    console.print(table)
    console.print(f"gym.make('apf/Grid-v0', setup='2'): first {first * 1e3:.0f} ms (builds the "
                  f"world), then {later * 1e3:.2f} ms (median of 20, the world cached)")
    cpu = _cpu_name()
    console.print(f"load average (1 min) {load0:.2f} before, {load1:.2f} after; "
                  f"{os.cpu_count()} CPUs ({cpu}); Python {platform.python_version()}")
    if a.write_doc:
        from apfcli.report.docblock import replace_block

        cmd = " ".join(["benchmarks/env_bench.py", *(argv if argv is not None else sys.argv[1:])])
        replace_block(a.write_doc, "benchmarks/env_bench.py",
                      f"`{cmd}`, {time.strftime('%Y-%m-%d %H:%M')}:\n\n"
                      f"```\n{console.export_text(clear=False).rstrip()}\n```")


if __name__ == "__main__":
    main()
