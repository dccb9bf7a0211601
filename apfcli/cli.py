"""`apf`: the Hydra entry point. It validates, calls the library, writes the outputs.

    apf level=3b tau=5 q=40 setup=2
    apf -m level=1 kappa=0,5,10,15,20,25,35
"""
from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from rich.console import Console
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                           TimeElapsedColumn, TimeRemainingColumn)
from rich.table import Table

from . import metrics as mt
from .config import ConfigError, register_configs
from .rundir import write_run
from .run import prepare, train

err_console = Console(stderr=True)
console = Console()

# the summary table shows these; summary.json has every metric
TABLE_METRICS = ("r_avg", "safmet", "goal_rate", "goal_rate_last500", "first_goal_episode",
                 "obstacle_hits_per_episode", "wall_hits_per_episode",
                 "interventions_per_episode", "max_obstacle_speed_100",
                 "max_obstacle_hits_100", "max_wall_speed_100", "max_wall_hits_100",
                 "final_d1", "greedy_return", "greedy_reaches_goal")


def _fmt(x) -> str:
    if x is None:
        return "—"
    if isinstance(x, float):
        return f"{x:.4g}" if abs(x) < 1e5 else f"{x:.3e}"
    return str(x)


def summary_table(run, title: str) -> Table:
    n = len(run.seeds)
    t = Table(title=title, title_justify="left")
    t.add_column("metric", style="bold")
    t.add_column("mean", justify="right")
    t.add_column("95% CI", justify="right")
    show_seeds = n <= 8 and n > 1
    if show_seeds:
        for sd in run.seeds:
            t.add_column(f"seed {sd}", justify="right", style="dim")
    for name in TABLE_METRICS:
        m = run.metrics[name]
        lo, hi = m["ci95"]
        ci = "—" if lo is None else f"[{_fmt(lo)}, {_fmt(hi)}]"
        row = [name, _fmt(m["mean"]), ci]
        if show_seeds:
            row += [_fmt(v) for v in m["per_seed"]]
        t.add_row(*row)
    return t


def _progress_bar(enabled: bool, label: str):
    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("episodes"), TimeElapsedColumn(), TextColumn("eta"),
                    TimeRemainingColumn(), console=err_console, disable=not enabled,
                    transient=False)


def is_multirun() -> bool:
    try:
        from hydra.types import RunMode

        return HydraConfig.get().mode == RunMode.MULTIRUN
    except Exception:  # outside Hydra
        return False


def fail(msg: str) -> None:
    """Bad input: one line on stderr, exit status 2 (SPEC §9)."""
    err_console.print(f"[bold red]apf: error:[/] {msg}", highlight=False, soft_wrap=True)
    sys.exit(2)


def _remove_if_only_hydra(outdir: Path) -> None:
    """A job that failed validation leaves nothing behind (Hydra made .hydra/ already)."""
    import shutil

    if outdir.is_dir() and all(p.name == ".hydra" for p in outdir.iterdir()):
        shutil.rmtree(outdir, ignore_errors=True)


def run_job(cfg: DictConfig) -> tuple[float, float]:
    """One Hydra job: returns (r_avg, safmet) means, the objectives a sweeper optimises."""
    outdir = Path(HydraConfig.get().runtime.output_dir)
    try:
        world = prepare(cfg)
    except ConfigError as e:
        _remove_if_only_hydra(outdir)
        if is_multirun():
            raise
        fail(str(e))
    label = f"setup {cfg.setup.name} · level {cfg.level.name} · {cfg.seeds} seed(s)"
    with _progress_bar(bool(cfg.progress), label) as bar:
        task = bar.add_task(label, total=int(cfg.episodes) * int(cfg.seeds))
        run = train(cfg, world=world,
                    progress=lambda done, total: bar.update(task, completed=done))
    write_run(outdir, run, plots=bool(cfg.plots))
    console.print(summary_table(run, f"{label} — trained in {run.train_time_s:.2f} s, "
                                     f"{run.moves_total:,} moves"))
    console.print(f"[dim]run directory:[/] {outdir}", highlight=False)
    return run.metrics["r_avg"]["mean"], run.metrics["safmet"]["mean"]


@hydra.main(version_base="1.3", config_path="conf", config_name="config")
def _hydra_main(cfg: DictConfig):
    return run_job(cfg)


def main() -> None:
    from .overrides import quote_group_choices

    register_configs()
    sys.argv[1:] = quote_group_choices(sys.argv[1:])
    _hydra_main()


if __name__ == "__main__":
    main()
