"""One writer per run directory (docs/model.md §8): a lock file with the PID and the host.

A job holds `<run dir>/.apf.lock` from before it writes anything until it is done; a
second apf that wants the same directory finds it held and stops (a single run: exit 2
with one line) or leaves that job to the holder (a sweep job: skipped, so two resumed
sweeps into one directory share their jobs). The lock is an flock(2) on the file, which the
kernel drops when its process ends however it ends, so the lock of a process that died
(even by SIGKILL) is simply taken over; the file says who holds it, for the message.
Where flock is not available the PID is checked instead (on this host).

Locks are held per process and re-entrant: the Hydra callback (apfcli/guard.py), the
batched launcher and the job itself may each ask for the same directory.
"""
from __future__ import annotations

import contextlib
import errno
import json
import os
import socket
import sys
import time
from pathlib import Path
from typing import Any

LOCK = ".apf.lock"
_NO_FLOCK = (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL)


class Busy(Exception):
    """The directory is held by another apf process; `holder` says which."""

    def __init__(self, outdir: Path, holder: dict[str, Any]):
        self.outdir, self.holder = Path(outdir), holder
        super().__init__(f"{outdir} is in use by {describe(holder)}")


def describe(holder: dict[str, Any]) -> str:
    """'another apf (pid 123 on host h, since 12:00:01)'."""
    pid, host, since = holder.get("pid", "?"), holder.get("host", "?"), holder.get("since")
    when = f", since {since}" if since else ""
    return f"another apf (pid {pid} on {host}{when})"


class _Held:
    def __init__(self, path: Path, fd: int, flocked: bool):
        self.path, self.fd, self.flocked = path, fd, flocked


_HELD: dict[str, _Held] = {}


def _key(outdir: Path) -> str:
    return os.path.realpath(outdir)


def _info() -> dict[str, Any]:
    return {"pid": os.getpid(), "host": socket.gethostname(),
            "since": time.strftime("%Y-%m-%d %H:%M:%S"), "command": sys.argv[:8]}


def location_error(key: str, path: Path, e: OSError) -> str:
    """The one line for an output location that cannot be used (read-only, inside a
    file, full, beyond a file size limit)."""
    why = e.strerror or type(e).__name__
    where = f" ({e.filename})" if e.filename and str(e.filename) != str(path) else ""
    return f"{key}: cannot write to {path}: {why}{where}"


def read_holder(outdir: Path) -> dict[str, Any]:
    """What the lock file of outdir says (empty if it says nothing readable)."""
    try:
        got = json.loads((Path(outdir) / LOCK).read_text())
        return got if isinstance(got, dict) else {}
    except (OSError, ValueError):
        return {}


def _alive(pid: Any) -> bool:
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except (PermissionError, ValueError, TypeError, OverflowError):
        return True  # someone else's process, or no PID: assume it is there
    return True


def held(outdir: Path) -> bool:
    """This process holds outdir's lock."""
    return _key(outdir) in _HELD


def acquire(outdir: Path) -> bool:
    """Hold outdir's lock (making the directory); True if this call took it, False if
    this process held it already. Raises Busy, or OSError if the directory cannot be
    made or written."""
    outdir = Path(outdir)
    key = _key(outdir)
    if key in _HELD:
        return False
    outdir.mkdir(parents=True, exist_ok=True)
    path = outdir / LOCK
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            flocked = _flock(fd, outdir)
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(path))
            except FileNotFoundError:  # its holder removed it as we opened it
                same = False
            if not same:
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.pwrite(fd, (json.dumps(_info()) + "\n").encode(), 0)
        except BaseException:
            os.close(fd)
            raise
        _HELD[key] = _Held(path, fd, flocked)
        return True


def _flock(fd: int, outdir: Path) -> bool:
    """flock the lock file (True), or check its PID where flock does not work (False)."""
    import fcntl

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except BlockingIOError:
        raise Busy(outdir, read_holder(outdir)) from None
    except OSError as e:
        if e.errno not in _NO_FLOCK:
            raise
    holder = read_holder(outdir)
    pid, host = holder.get("pid"), holder.get("host")
    if pid is not None and pid != os.getpid() and (
            host != socket.gethostname() or _alive(pid)):
        raise Busy(outdir, holder)
    return False


def release(outdir: Path) -> None:
    """Let go of outdir's lock (if this process holds it) and remove the lock file."""
    h = _HELD.pop(_key(outdir), None)
    if h is None:
        return
    with contextlib.suppress(OSError):
        if os.path.samestat(os.fstat(h.fd), os.stat(h.path)):  # still ours
            os.unlink(h.path)
    with contextlib.suppress(OSError):
        os.close(h.fd)


def held_dirs() -> list[Path]:
    """The directories this process holds."""
    return [Path(k) for k in _HELD]


def release_all() -> None:
    """Let go of every lock this process holds."""
    for key in list(_HELD):
        release(Path(key))


def stale(outdir: Path) -> bool:
    """outdir has a lock file that no live process holds (its apf died)."""
    path = Path(outdir) / LOCK
    if not path.exists() or held(outdir):
        return False
    try:
        acquire(outdir)
    except (Busy, OSError):
        return False
    release(outdir)
    return True


__all__ = ["LOCK", "Busy", "acquire", "release", "release_all", "held", "read_holder",
           "describe", "stale", "location_error", "held_dirs"]
