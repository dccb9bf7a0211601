"""`apf`: the Hydra entry point. It validates, calls the library, writes the outputs.

    apf level=3b tau=5 q=40 setup=2
    apf -m level=1 kappa=0,5,10,15,20,25,35
    apf -m level=1 kappa=0,5,10 hydra.sweep.dir=outputs/multirun/X resume=true

Failing cleanly (docs/model.md §9): `main` checks the whole command line first (apfcli.run.preflight:
every job of a sweep composed and validated), so bad input costs one line on stderr and
exit status 2 before Hydra makes any directory. SIGINT/SIGTERM stop a run at once, in any
phase (apfcli/run/signals.py); the job directory gets interrupted.json instead of summary.json
and apf exits 130/143. One apf at a time writes a run directory (apfcli/run/lock.py,
apfcli/run/guard.py). `resume=true` skips jobs whose directory holds a complete, intact run of
the same config and map (apfcli/run/rundir.py). `apf --help` is apf's own (apfcli/run/ui/help.py),
printed before Hydra starts; what a run shows is in apfcli/run/ui/.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import hydra
from hydra.errors import CompactHydraException
from omegaconf import DictConfig

from ..errors import NumericalError
from . import signals
from .config import ConfigError, map_rows, to_plain, validate
from .signals import Stop

if TYPE_CHECKING:
    from .training import Run

# Presentation lives in apfcli/run/ui/ (help, consoles, progress, tables), imported when used:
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


def _hydra_writes(run):
    """run() — Hydra's run or multirun — with an OSError that Hydra itself met while it
    wrote (a job's directory and its .hydra/, a sweep's multirun.yaml: outside any job, so
    no job can report it) as one line and exit status 2: a full disk, a read-only or
    vanished folder. Hydra writes those files in place: the torn one is removed, and a job
    directory that held nothing else; the locks are let go."""
    from . import lock

    try:
        return run()
    except OSError as e:
        import contextlib

        lock.release_all()
        where = Path(e.filename) if e.filename else None
        if where is not None and (where.parent.name == ".hydra" or where.name == "multirun.yaml"):
            with contextlib.suppress(OSError):
                where.unlink()
            job = where.parent.parent if where.parent.name == ".hydra" else where.parent
            _remove_if_only_hydra(job)
            where = job
        key = "hydra.sweep.dir" if Stop.sweep_dir is not None else "hydra.run.dir"
        fail(lock.location_error(key, where or Path.cwd(), e))


# --------------------------------------------------------------------------- interrupts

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
    """Bad input found inside a sweep job: Hydra (and apfcli.run.preflight.launch) print a
    CompactHydraException as its message alone, not as a traceback."""


def _job_failed(msg: str, status: int) -> None:
    """A job cannot go on: one line; a sweep goes on (Hydra reports it at its end)."""
    if is_multirun():
        raise JobConfigError(f"apf: error: {msg} ({_job_label()})") from None
    from rich.markup import escape

    _err().print(f"[bold red]apf: error:[/] {escape(msg)}", soft_wrap=True)
    sys.exit(status)


def run_job(cfg: DictConfig, trained: Run | None = None,
            validated: bool = False) -> tuple[float, float] | None:
    """One Hydra job: returns (r_avg, safmet) means, the objectives a sweeper optimises
    (None for a sweep job that another apf is running).

    `trained`: the job's Run when a launcher has trained it already (the batched launcher
    trains a sweep's jobs together, then hands each job its Run): validated, not retrained.
    `validated`: this very config passed `validate` already (a single run that
    preflight.check_command_line checked): it is not validated again.
    """
    from hydra.core.hydra_config import HydraConfig

    from . import lock
    from .ui.job import JobDisplay

    signals.install()
    hc = HydraConfig.get()
    outdir = Path(hc.runtime.output_dir)
    show = JobDisplay(cfg, overrides=list(hc.overrides.task),  # a launcher shows its own progress
                      job=int(hc.job.num) if is_multirun() else None,
                      show_progress=bool(cfg.progress) and trained is None)
    try:
        lock.acquire(outdir)  # (a single run's guard, apfcli/run/guard.py, took it already)
    except lock.Busy as e:
        if not is_multirun():
            fail(f"hydra.run.dir: {outdir} is in use by {lock.describe(e.holder)}; wait for "
                 "it to end or choose another hydra.run.dir")
        show.note(f"skip {_job_label()} ({show.what}): {outdir} is being run by "
                  f"{lock.describe(e.holder)}")
        return None
    except OSError as e:
        _job_failed(lock.location_error("hydra.sweep.dir" if is_multirun() else "hydra.run.dir",
                                        outdir, e), 2)
    try:
        return _run_held(cfg, trained, outdir, show, validated)
    finally:  # however it ended: no lock file is left behind
        lock.release(outdir)


def _run_held(cfg: DictConfig, trained: Run | None, outdir: Path, show, validated: bool = False):
    """run_job once the job holds its directory."""
    from . import lock
    from .rundir import clean_temp, clear_run, resume_check, write_interrupted, write_run
    from .training import train_config, world_from_config

    clean_temp(outdir)  # what a killed run left half-written
    total = int(cfg.episodes) * int(cfg.seeds)
    state = {"stage": "setting up", "episodes_done": 0}
    t0 = time.time()

    def stage(name: str) -> None:
        state["stage"] = name

    try:
        try:
            if not validated:
                validate(cfg)
            rows = map_rows(cfg)[0]
            from ..loggers import probe_config

            probe_config(cfg.get("logger"))  # once per store (the guard probed the first)
        except ConfigError as e:  # preflight checked it: a sweeper's own value, or a race
            lock.release(outdir)
            _remove_if_only_hydra(outdir)
            _job_failed(str(e), 2)
        if cfg.resume:
            done, why, _ = resume_check(outdir, to_plain(cfg), rows)
            if done is not None:
                show.note(f"skip {_job_label()} ({show.what}): complete in {outdir} "
                          "(resume=true)")
                m = done["metrics"]
                return m["r_avg"]["mean"], m["safmet"]["mean"]
            if why:
                show.note(f"rerun {_job_label()} ({show.what}): {why} ({outdir})")
        try:
            world = world_from_config(cfg) if trained is None else trained.world
            clear_run(outdir)
            with show.training(total) as shown:

                def progress(done: int, _total: int) -> None:
                    state["episodes_done"] = done
                    shown(done, _total)

                run = trained if trained is not None else train_config(
                    cfg, world=world, progress=progress, should_stop=Stop.requested,
                    on_stage=stage)
            state["episodes_done"] = total
            if Stop.requested():  # a signal that something swallowed
                raise KeyboardInterrupt
            write_run(outdir, run, plots=bool(cfg.plots), on_stage=stage)
        except ConfigError as e:  # what only value iteration can find
            _job_failed(str(e), 2)
        except NumericalError as e:
            _job_failed(f"{e}: this run left float64, nothing was written (its rewards, q or "
                        "tau are too extreme)", 1)
        except MemoryError:
            _job_failed(f"out of memory while {state['stage']}: make the job smaller, or set "
                        "limits.memory_gb lower so that apf refuses such jobs up front", 1)
        except OSError as e:  # the output location: unwritable, full, a file size limit
            if not str(state["stage"]).startswith(("writing", "figures")):
                raise
            key = "hydra.sweep.dir" if is_multirun() else "hydra.run.dir"
            _job_failed(lock.location_error(key, outdir, e), 2)
    except KeyboardInterrupt:
        from rich.markup import escape

        signals.stopping()  # further signals are recorded: the note and the exit go on
        try:
            note = "see " + str(write_interrupted(outdir, {
                "reason": Stop.name(), "stage": state["stage"],
                "episodes_done": state["episodes_done"], "episodes_total": total,
                "seconds": round(time.time() - t0, 3), "config": to_plain(cfg)}))
        except OSError as e:  # a full disk: the note is lost, the interrupt is not
            note = f"and {outdir}/interrupted.json could not be written ({e.strerror})"
        lock.release(outdir)
        how_far = (f"after {state['episodes_done']:,} of {total:,} episodes"
                   if state["stage"] == "training" else f"while {state['stage']}")
        hint = (f"; finish the sweep with resume=true hydra.sweep.dir={outdir.parent}"
                if is_multirun() else "")
        _err().print(f"[bold yellow]apf: interrupted ({Stop.name()})[/] " + escape(
                     f"{how_far} in {_job_label()}: no summary.json, {note}{hint}"),
                     soft_wrap=True)
        Stop.reported = True
        raise SystemExit(Stop.exit_status()) from None
    show.done(run, outdir)
    from ..loggers import log_job  # logger=...: docs/tracking.md
    log_job(cfg, run, outdir, console=show.out, err_console=show.err)
    return run.metrics["r_avg"]["mean"], run.metrics["safmet"]["mean"]


@hydra.main(version_base="1.3", config_path="pkg://apfcli.conf", config_name="config")
def _hydra_main(cfg: DictConfig):
    return run_job(cfg)


def _checked_run(cfg: DictConfig):
    """The task of a single run that preflight.check_command_line composed and validated: Hydra
    hands it that config (less `hydra`), so it is not validated a second time."""
    return run_job(cfg, validated=True)


def list_registry(args: list[str]) -> None:
    """`apf --list KIND`: one registry as a table on stdout (apfcli/registry.py)."""
    from ..registry import CATALOGUE, lookup

    if len(args) != 1:
        fail(f"--list takes one kind: {' | '.join(CATALOGUE)}")
    try:
        text = lookup(args[0]).table()
    except ValueError as e:
        fail(str(e))
    try:
        print(text, flush=True)
    except BrokenPipeError:  # `apf --list claims | head`: the reader has what it wanted
        sys.stdout = None


# flags after which nothing is trained: APF_SHRINK leaves their command line as it is
NOT_A_RUN = ("--cfg", "-c", "--info", "-i", "--shell-completion", "-sc", "--hydra-help",
             "--resolve")


def shrink(argv: list[str]) -> None:
    """APF_SHRINK="episodes=20 seeds=1 ..." appends those overrides to a command line that
    trains (they win over the command's own), with a note on stderr that the run is
    shrunk: every documented command can be tried in seconds (tests/test_docs.py,
    docs/contributing.md). The results are honest for what ran (summary.json's config
    says episodes=20); they are no result of the command as written."""
    import os
    import shlex

    extra = shlex.split(os.environ.get("APF_SHRINK", ""))
    if not extra or any(a in NOT_A_RUN or a.startswith(("--cfg=", "--info=")) for a in argv[1:]):
        return
    argv += extra
    sys.stderr.write(f"apf: APF_SHRINK adds {' '.join(extra)} (a shrunk run)\n")


def main() -> None:
    """The `apf` command: check the command line, then let Hydra run it."""
    if sys.argv[1:2] == ["--list"]:  # a registry: no Hydra start-up
        list_registry(sys.argv[2:])
        return
    if any(a in ("-h", "--help") for a in sys.argv[1:]):  # apf's own help: no Hydra start-up
        from .ui.help import print_help

        print_help()
        return
    if "--version" in sys.argv[1:]:  # apf's version and its dependencies', not Hydra's
        from .ui.version import print_version

        print_version()
        return
    shrink(sys.argv)
    from .config import register_configs
    from .preflight import check_command_line, launch

    signals.install(main=True)
    try:
        register_configs()
        try:
            checked = check_command_line(sys.argv[1:])
        except ConfigError as e:
            fail(str(e))
        sys.argv = [sys.argv[0], *checked.argv]
        if checked.runnable:  # the check composed it: launch runs it as @hydra.main would, once
            # what a job needs loads before Hydra makes its directory: from then on the
            # job only works (a signal finds it training soon after, not importing)
            from hydra.types import RunMode

            from . import rundir, training  # noqa: F401
            from .ui import job  # noqa: F401

            single = not checked.multirun and checked.cfg.hydra.mode != RunMode.MULTIRUN
            launch(checked, _checked_run if single else _hydra_main.__wrapped__,
                   around=_hydra_writes)
        else:
            _hydra_main()
    except KeyboardInterrupt:  # outside a job (a job reports and exits itself)
        from rich.markup import escape

        signals.stopping()
        notes = signals.note_stopped_jobs()
        if not Stop.reported:
            if notes and Stop.sweep_dir is not None:
                what = (f"in the sweep: {len(notes)} stopped job(s) have interrupted.json; "
                        f"finish it with resume=true hydra.sweep.dir={Stop.sweep_dir}")
            elif notes:
                what = f"as the run began: no summary.json, see {notes[0]}"
            else:
                what = ("outside a job: finished runs keep their summary.json, unfinished "
                        "ones have none")
            _err().print(f"[bold yellow]apf: interrupted ({Stop.name()})[/] " + escape(what),
                         soft_wrap=True)
        signals.exit_now(Stop.exit_status())
    except SystemExit as e:
        if not Stop.requested():
            raise
        signals.stopping()  # a job (or a launcher's worker) reported its interrupt
        signals.note_stopped_jobs()
        signals.exit_now(e.code if isinstance(e.code, int) else Stop.exit_status())


if __name__ == "__main__":
    main()
