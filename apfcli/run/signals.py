"""SIGINT and SIGTERM end a run within a second, whatever it is doing (docs/model.md §9).

The handler raises KeyboardInterrupt at once — in set-up, value iteration, training,
metrics, figures or writing alike; nothing is kept of an interrupted run but its note, so
there is nothing to finish first. The job that catches it writes `interrupted.json`
(apfcli/run/rundir.py) and from then on (`stopping`) further signals are only recorded — a
Ctrl-C reaches a launcher's workers twice, from the terminal and from the parent — then
exits with 128 + the signal (130 for SIGINT, 143 for SIGTERM).

In the `apf` process itself the handler also passes the signal on to the process's
children: a launcher's worker processes (joblib's, the batched launcher's) then stop their
jobs and write their notes too, also when only the parent was signalled (`kill PID`).
"""
from __future__ import annotations

import contextlib
import os
import signal
import threading
from pathlib import Path

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Stop:
    """What this process was told: the first signal, and whether a job reported it."""

    signum: int | None = None
    reported = False  # a job printed its one line
    held = 0  # > 0: writing a note, a signal is only recorded
    stopping = False  # the interrupt was caught and the process is on its way out
    main_pid: int | None = None  # the `apf` process (children do not pass signals on)
    sweep_dir: Path | None = None  # this process's sweep (apfcli/run/guard.py sets it)

    @classmethod
    def requested(cls) -> bool:
        """A signal arrived."""
        return cls.signum is not None

    @classmethod
    def exit_status(cls) -> int:
        """128 + the signal: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + (cls.signum or signal.SIGINT)

    @classmethod
    def name(cls) -> str:
        """SIGINT or SIGTERM."""
        return signal.Signals(cls.signum or signal.SIGINT).name


def handler(signum, frame) -> None:
    """Record the signal, pass it on to the children (in the `apf` process), stop now."""
    if Stop.signum is None:
        Stop.signum = signum
    if Stop.main_pid == os.getpid():
        forward(signum)
    if not (Stop.held or Stop.stopping):
        raise KeyboardInterrupt


def install(main: bool = False) -> None:
    """Our handler for SIGINT and SIGTERM (main thread only: Python's rule). `main`: this
    is the `apf` process, which passes signals on to its children."""
    if main:
        Stop.main_pid = os.getpid()
    if threading.current_thread() is threading.main_thread():
        for sig in SIGNALS:
            if signal.getsignal(sig) is not handler:
                signal.signal(sig, handler)


@contextlib.contextmanager
def holding():
    """While a note is written: a signal is recorded, the note finished (milliseconds)."""
    Stop.held += 1
    try:
        yield
    finally:
        Stop.held -= 1


def stopping() -> None:
    """The interrupt was caught: from now on signals are only recorded, so that a second
    one cannot break the notes and the exit that follow."""
    if Stop.signum is None:
        Stop.signum = signal.SIGINT
    Stop.stopping = True


def children(pid: int | None = None) -> list[int]:
    """The live child processes of `pid` (default: this one), from /proc on Linux, else
    multiprocessing's own."""
    pid = os.getpid() if pid is None else pid
    tasks = Path(f"/proc/{pid}/task")
    out: set[int] = set()
    try:
        for t in tasks.iterdir():
            out.update(int(x) for x in (t / "children").read_text().split())
    except OSError:
        if pid == os.getpid():
            import multiprocessing

            out.update(p.pid for p in multiprocessing.active_children() if p.pid)
    return sorted(out)


def forward(signum: int) -> None:
    """Pass a signal on to this process's children (a launcher's workers)."""
    for child in children():
        with contextlib.suppress(OSError):
            os.kill(child, signum)


def exit_now(status: int) -> None:
    """End the `apf` process at once after an interrupt: its notes are written and its
    locks let go; tearing down the interpreter (freeing a large world, Hydra's and the
    plotting modules) can take seconds on a busy machine, and the signal was to stop."""
    import sys

    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(status)


def note_stopped_jobs() -> list[Path]:
    """After an interrupt outside a job's own handling: interrupted.json in every job
    directory this process holds (a job stopped before it began) and, in a sweep, in
    every one whose worker was stopped before it could write its own
    (apfcli/run/rundir.py). Their locks are let go."""
    from . import lock
    from .rundir import INTERRUPTED, SUMMARY, write_interrupted
    from .rundir import note_stopped_jobs as notes

    out = []
    with holding():
        for d in lock.held_dirs():
            if not (d / SUMMARY).exists() and not (d / INTERRUPTED).exists():
                with contextlib.suppress(OSError):  # a full disk: no note, the exit goes on
                    out.append(write_interrupted(d, {"reason": Stop.name(),
                                                     "stage": "starting the job"}))
            lock.release(d)
        if Stop.sweep_dir is not None:
            with contextlib.suppress(OSError):
                out += notes(Stop.sweep_dir, {"reason": Stop.name(),
                                              "stage": "stopped with its sweep (its worker ended)"})
    return out


__all__ = ["Stop", "handler", "install", "holding", "stopping", "children", "forward",
           "note_stopped_jobs", "exit_now"]
