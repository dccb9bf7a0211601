"""One writer per run directory (docs/model.md §8): a lock file with the PID and the host.

A job holds `<run dir>/.apf.lock` from before it writes anything until it is done; a
second apf that wants the same directory finds it held and stops (a single run: exit 2
with one line) or leaves that job to the holder (a sweep job: skipped, so two resumed
sweeps into one directory share their jobs). The lock is an flock(2) on the file, which the
kernel drops when its process ends however it ends, so the lock of a process that died
(even by SIGKILL) is simply taken over; the file says who holds it, for the message.
Where flock is not available the PID is checked instead (on this host).

Locks are held per process and re-entrant: the Hydra callback (apfcli/run/guard.py), the
batched launcher and the job itself may each ask for the same directory.
"""
from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import socket
import sys
import time
from pathlib import Path
from typing import Any

LOCK = ".apf.lock"
_NO_FLOCK = (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL)
# apfcli/atomic.py's temporary names: .<name>.<pid>.<8 hex>.tmp (or .<stem>...<.suffix>.tmp)
_TEMP = re.compile(r"^\.(.+)\.\d+\.[0-9a-f]{8}(\.[A-Za-z0-9]{1,8})?\.tmp$")
_FULL = {errno.ENOSPC: "no space left on the device", errno.EDQUOT: "no space left (disk quota "
         "exceeded)", errno.EROFS: "read-only file system"}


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
    file, full, beyond a file size limit, a name too long): the file it was writing is
    named by its real name, not its temporary one."""
    if e.errno in (errno.EEXIST, errno.ENOTDIR):
        problem = directory_problem(Path(path))
        if not problem and e.filename:
            problem = directory_problem(Path(e.filename))
            if problem and problem.startswith("it is"):
                problem = f"{e.filename}{problem[2:]}"
        if problem:
            return f"{key}: cannot write to {path}: {problem}"
    why = _FULL.get(e.errno) or e.strerror or type(e).__name__
    name = e.filename
    if name:
        m = _TEMP.match(Path(name).name)
        if m:
            name = Path(name).with_name(m.group(1) + (m.group(2) or ""))
    where = f" ({name})" if name and str(name) != str(path) else ""
    return f"{key}: cannot write to {path}: {why}{where}"


def directory_problem(path: Path) -> str | None:
    """Why `path` cannot be a directory — "it is a file, not a directory", "<a folder
    above it> is a file", a name longer than its file system allows; None if nothing
    says so before it is made."""
    p = Path(os.path.abspath(path))
    for d in (p, *p.parents):
        if not os.path.exists(d):
            continue
        if not os.path.isdir(d):
            what = "a file" if os.path.isfile(d) else "not a directory"
            if d != p:
                return f"{d} is {what}"
            return "it is a file, not a directory" if os.path.isfile(d) else f"it is {what}"
        try:
            longest = os.pathconf(d, "PC_NAME_MAX")
        except (OSError, ValueError):
            return None
        for name in p.relative_to(d).parts:
            if len(os.fsencode(name)) > longest:
                return (f"File name too long: {name[:24]}... has {len(os.fsencode(name))} "
                        f"bytes, its file system allows {longest}")
        return None
    return None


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
        taken = False
        try:
            flocked = _flock(fd, outdir)
            taken = True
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
            if taken:  # our lock file, but it could not be written (a full disk): no stale lock
                with contextlib.suppress(OSError):
                    if os.path.samestat(os.fstat(fd), os.stat(path)):
                        os.unlink(path)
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
           "describe", "stale", "location_error", "directory_problem", "held_dirs"]
