"""`apf`: the Hydra entry point. It validates, calls the library, writes the outputs.

    apf level=3b tau=5 q=40 setup=2
    apf -m level=1 kappa=0,5,10,15,20,25,35
    apf -m level=1 kappa=0,5,10 hydra.sweep.dir=outputs/multirun/X resume=true

Failing cleanly (docs/model.md §9): `main` checks the whole command line first (apfcli.preflight:
every job of a sweep composed and validated), so bad input costs one line on stderr and
exit status 2 before Hydra makes any directory. SIGINT/SIGTERM during a run stop it
between moves; the job directory gets interrupted.json instead of summary.json and apf
exits 130/143. `resume=true` skips jobs whose directory holds a complete run of the same
config.
"""
from __future__ import annotations

import signal
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Optional

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.errors import CompactHydraException
from omegaconf import DictConfig
from rich.console import Console
from rich.markup import escape
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                           TimeRemainingColumn)
from rich.table import Table

from .config import ConfigError, register_configs, to_plain, validate

if TYPE_CHECKING:
    from .run import Run

err_console = Console(stderr=True)
console = Console()

# the summary table shows these; summary.json has every metric
TABLE_METRICS = ("r_avg", "safmet", "goal_rate", "goal_rate_last500", "first_goal_episode",
                 "obstacle_hits_per_episode", "wall_hits_per_episode",
                 "interventions_per_episode", "max_obstacle_speed_100",
                 "max_obstacle_hits_100", "max_wall_speed_100", "max_wall_hits_100",
                 "final_d1", "greedy_return", "greedy_reaches_goal")
# with escape on (docs/model.md §6.11), also these
ESCAPE_TABLE_METRICS = ("detections_per_episode", "first_goal_after_detection")


def _fmt(x) -> str:
    if x is None:
        return "—"
    if isinstance(x, float):
        return f"{x:.4g}" if abs(x) < 1e5 else f"{x:.3e}"
    return str(x)


def summary_table(run, title: str) -> Table:
    """The run's headline metrics as a rich table: mean, 95% interval, and each seed."""
    n = len(run.seeds)
    t = Table(title=title, title_justify="left")
    t.add_column("metric", style="bold")
    t.add_column("mean", justify="right")
    t.add_column("95% CI", justify="right")
    show_seeds = n <= 8 and n > 1
    if show_seeds:
        for sd in run.seeds:
            t.add_column(f"seed {sd}", justify="right", style="dim")
    for name in TABLE_METRICS + tuple(n for n in ESCAPE_TABLE_METRICS if n in run.metrics):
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
    """True inside a job of a Hydra multirun."""
    try:
        from hydra.types import RunMode

        return HydraConfig.get().mode == RunMode.MULTIRUN
    except Exception:  # outside Hydra
        return False


def fail(msg: str) -> None:
    """Bad input: one line on stderr, exit status 2 (docs/model.md §9)."""
    err_console.print(f"[bold red]apf: error:[/] {escape(msg)}", highlight=False, soft_wrap=True)
    sys.exit(2)


def _remove_if_only_hydra(outdir: Path) -> None:
    """A job that failed validation leaves nothing behind (Hydra made .hydra/ already), nor
    the directories above it that only held it (up to the working directory)."""
    import shutil

    if outdir.is_dir() and all(p.name == ".hydra" for p in outdir.iterdir()):
        shutil.rmtree(outdir, ignore_errors=True)
        cwd = Path.cwd().resolve()
        for d in outdir.resolve().parents:
            if d == cwd or cwd not in d.parents:
                break
            try:
                d.rmdir()  # only if empty
            except OSError:
                break


# --------------------------------------------------------------------------- interrupts

class _Stop:
    """SIGINT/SIGTERM: during training, ask the trainer to stop (should_stop) so the run
    ends between moves; anywhere else, or on a second signal, raise KeyboardInterrupt."""

    signum: int | None = None
    training = False
    reported = False

    @classmethod
    def handler(cls, signum, frame) -> None:
        first = cls.signum is None
        if first:
            cls.signum = signum
        if not (first and cls.training):
            raise KeyboardInterrupt

    @classmethod
    def requested(cls) -> bool:
        return cls.signum is not None

    @classmethod
    def exit_status(cls) -> int:
        return 128 + (cls.signum or signal.SIGINT)

    @classmethod
    def name(cls) -> str:
        return signal.Signals(cls.signum or signal.SIGINT).name


def _job_label() -> str:
    try:
        if is_multirun():
            return f"sweep job {HydraConfig.get().job.num}"
    except Exception:
        pass
    return "the run"


# --------------------------------------------------------------------------- one job

class JobConfigError(CompactHydraException):
    """Bad input found inside a sweep job: Hydra prints a CompactHydraException as its
    message alone (hydra._internal.utils.run_and_report), not as a traceback."""


def _install_signal_handlers() -> None:
    """Ours for SIGINT and SIGTERM, also in a launcher's worker process (main thread only)."""
    import threading

    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            if signal.getsignal(sig) != _Stop.handler:
                signal.signal(sig, _Stop.handler)


def run_job(cfg: DictConfig, trained: Optional[Run] = None) -> tuple[float, float]:
    """One Hydra job: returns (r_avg, safmet) means, the objectives a sweeper optimises.

    `trained`: the job's Run when a launcher has trained it already (the batched launcher
    trains a sweep's jobs together, then hands each job its Run): validated, not retrained.
    """
    from .run import prepare, train
    from .rundir import clear_run, resumable, write_interrupted, write_run

    _install_signal_handlers()
    outdir = Path(HydraConfig.get().runtime.output_dir)
    if cfg.resume:
        done, diff = resumable(outdir, to_plain(cfg))
        if done is not None:
            console.print(f"apf: skip {_job_label()}: complete in {outdir} (resume=true)",
                          markup=False, highlight=False, soft_wrap=True)
            m = done["metrics"]
            return m["r_avg"]["mean"], m["safmet"]["mean"]
        if diff:
            console.print(f"apf: rerun {_job_label()}: {outdir} holds a run of another "
                          f"config (differs in {', '.join(diff[:5])})", markup=False,
                          highlight=False, soft_wrap=True)
    label = f"setup {cfg.setup.name} · level {cfg.level.name} · {cfg.seeds} seed(s)"
    show_progress = bool(cfg.progress) and trained is None  # a launcher shows its own
    total = int(cfg.episodes) * int(cfg.seeds)
    state = {"stage": "preparing", "episodes_done": 0}
    t0 = time.time()
    try:
        try:
            if trained is None:
                world = prepare(cfg)
            else:
                validate(cfg)
        except ConfigError as e:  # preflight checked it: a sweeper's own value, or a race
            _remove_if_only_hydra(outdir)
            if is_multirun():  # the sweep goes on; Hydra reports this (one line) at its end
                raise JobConfigError(f"apf: error: {e} ({_job_label()})") from None
            fail(str(e))
        clear_run(outdir)
        with _progress_bar(show_progress, label) as bar:
            task = bar.add_task(label, total=total)

            def progress(done: int, _total: int) -> None:
                state["episodes_done"] = done
                bar.update(task, completed=done)

            state["stage"] = "training"
            _Stop.training = True
            try:
                run = trained if trained is not None else train(
                    cfg, world=world, progress=progress, should_stop=_Stop.requested)
            finally:
                _Stop.training = False
        state["stage"], state["episodes_done"] = "writing", total
        if _Stop.requested():  # a signal after the last move
            raise KeyboardInterrupt
        write_run(outdir, run, plots=bool(cfg.plots))
    except KeyboardInterrupt:
        if _Stop.signum is None:
            _Stop.signum = signal.SIGINT
        note = write_interrupted(outdir, {
            "reason": _Stop.name(), "stage": state["stage"],
            "episodes_done": state["episodes_done"], "episodes_total": total,
            "seconds": round(time.time() - t0, 3), "config": to_plain(cfg)})
        how_far = (f"after {state['episodes_done']:,} of {total:,} episodes"
                   if state["stage"] == "training" else f"while {state['stage']}")
        hint = (f"; finish the sweep with resume=true hydra.sweep.dir={outdir.parent}"
                if is_multirun() else "")
        err_console.print(f"[bold yellow]apf: interrupted ({_Stop.name()})[/] " + escape(
                          f"{how_far} in {_job_label()}: no summary.json, see {note}{hint}"),
                          highlight=False, soft_wrap=True)
        _Stop.reported = True
        raise SystemExit(_Stop.exit_status()) from None
    console.print(summary_table(run, f"{label} — trained in {run.train_time_s:.2f} s, "
                                     f"{run.moves_total:,} moves"))
    console.print(f"[dim]run directory:[/] {outdir}", highlight=False)
    return run.metrics["r_avg"]["mean"], run.metrics["safmet"]["mean"]


@hydra.main(version_base="1.3", config_path="conf", config_name="config")
def _hydra_main(cfg: DictConfig):
    return run_job(cfg)


def main() -> None:
    """The `apf` command: check the command line, then let Hydra run it."""
    from .preflight import check

    _install_signal_handlers()
    try:
        register_configs()
        try:
            argv = check(sys.argv[1:])
        except ConfigError as e:
            fail(str(e))
        sys.argv = [sys.argv[0], *argv]
        _hydra_main()
    except KeyboardInterrupt:  # outside a job (a job reports and exits itself)
        if not _Stop.reported:
            err_console.print(f"[bold yellow]apf: interrupted ({_Stop.name()})[/] outside a "
                              "job's training: finished runs keep their summary.json, "
                              "unfinished ones have none", highlight=False, soft_wrap=True)
        sys.exit(_Stop.exit_status())


if __name__ == "__main__":
    main()
