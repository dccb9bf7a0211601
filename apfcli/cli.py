"""`apf`: the Hydra entry point. It validates, calls the library, writes the outputs.

    apf level=3b tau=5 q=40 setup=2
    apf -m level=1 kappa=0,5,10,15,20,25,35
    apf -m level=1 kappa=0,5,10 hydra.sweep.dir=outputs/multirun/X resume=true

Failing cleanly (docs/model.md §9): `main` checks the whole command line first (apfcli.preflight:
every job of a sweep composed and validated), so bad input costs one line on stderr and
exit status 2 before Hydra makes any directory. SIGINT/SIGTERM during a run stop it
between moves; the job directory gets interrupted.json instead of summary.json and apf
exits 130/143. `resume=true` skips jobs whose directory holds a complete run of the same
config. `apf --help` is apf's own (apfcli/ui/help.py), printed before Hydra starts; what a
run shows is in apfcli/ui/.
"""
from __future__ import annotations

import signal
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Optional

import hydra
from hydra.errors import CompactHydraException
from omegaconf import DictConfig

from .config import ConfigError, to_plain, validate

if TYPE_CHECKING:
    from .run import Run

# Presentation lives in apfcli/ui/ (help, consoles, progress, tables), imported when used:
# `apf --help` and a run's start-up load only what they show.


def _err():
    from .ui.console import make

    return make(stderr=True)


def is_multirun() -> bool:
    """True inside a job of a Hydra multirun."""
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        return HydraConfig.get().mode == RunMode.MULTIRUN
    except Exception:  # outside Hydra
        return False


def fail(msg: str) -> None:
    """Bad input: one line on stderr, exit status 2 (docs/model.md §9)."""
    from rich.markup import escape

    _err().print(f"[bold red]apf: error:[/] {escape(msg)}", soft_wrap=True)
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
    from hydra.core.hydra_config import HydraConfig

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
    from hydra.core.hydra_config import HydraConfig

    from .run import prepare, train
    from .rundir import clear_run, resumable, write_interrupted, write_run
    from .ui.job import JobDisplay

    _install_signal_handlers()
    hc = HydraConfig.get()
    outdir = Path(hc.runtime.output_dir)
    show = JobDisplay(cfg, overrides=list(hc.overrides.task),  # a launcher shows its own progress
                      job=int(hc.job.num) if is_multirun() else None,
                      show_progress=bool(cfg.progress) and trained is None)
    if cfg.resume:
        done, diff = resumable(outdir, to_plain(cfg))
        if done is not None:
            show.note(f"skip {_job_label()} ({show.what}): complete in {outdir} (resume=true)")
            m = done["metrics"]
            return m["r_avg"]["mean"], m["safmet"]["mean"]
        if diff:
            show.note(f"rerun {_job_label()} ({show.what}): {outdir} holds a run of another "
                      f"config (differs in {', '.join(diff[:5])})")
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
        with show.training(total) as shown:

            def progress(done: int, _total: int) -> None:
                state["episodes_done"] = done
                shown(done, _total)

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
        from rich.markup import escape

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
        _err().print(f"[bold yellow]apf: interrupted ({_Stop.name()})[/] " + escape(
                     f"{how_far} in {_job_label()}: no summary.json, see {note}{hint}"),
                     soft_wrap=True)
        _Stop.reported = True
        raise SystemExit(_Stop.exit_status()) from None
    show.done(run, outdir)
    from .loggers import log_job  # logger=...: docs/tracking.md
    log_job(cfg, run, outdir, console=show.out, err_console=show.err)
    return run.metrics["r_avg"]["mean"], run.metrics["safmet"]["mean"]


@hydra.main(version_base="1.3", config_path="conf", config_name="config")
def _hydra_main(cfg: DictConfig):
    return run_job(cfg)


def main() -> None:
    """The `apf` command: check the command line, then let Hydra run it."""
    if any(a in ("-h", "--help") for a in sys.argv[1:]):  # apf's own help: no Hydra start-up
        from .ui.help import print_help

        print_help()
        return
    from .config import register_configs
    from .preflight import check, launch

    _install_signal_handlers()
    try:
        register_configs()
        try:
            checked = check(sys.argv[1:])
        except ConfigError as e:
            fail(str(e))
        sys.argv = [sys.argv[0], *checked.argv]
        if checked.runnable:  # the config check composed: Hydra runs it without composing again
            # what a job needs loads before Hydra makes its directory: from then on the
            # job only works (a signal finds it training soon after, not importing)
            from . import run, rundir  # noqa: F401
            from .ui import job  # noqa: F401

            launch(checked, _hydra_main.__wrapped__)
        else:
            _hydra_main()
    except KeyboardInterrupt:  # outside a job (a job reports and exits itself)
        if not _Stop.reported:
            _err().print(f"[bold yellow]apf: interrupted ({_Stop.name()})[/] outside a "
                         "job's training: finished runs keep their summary.json, "
                         "unfinished ones have none", soft_wrap=True)
        sys.exit(_Stop.exit_status())


if __name__ == "__main__":
    main()
