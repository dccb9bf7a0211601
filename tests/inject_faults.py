"""Run an apf command with a file-system fault injected, for tests/test_faults.py.

    python tests/inject_faults.py MATCH ERRNO apf ARGS...
    python tests/inject_faults.py MATCH ERRNO apf-report ARGS...

Every write to a file whose path contains MATCH fails with ERRNO (ENOSPC: the disk is full,
EDQUOT: over a quota, EROFS: a read-only file system), after half of its first block is
written — so a writer that is not atomic leaves a half-written file, as on a disk that
fills up. MATCH "*" matches every path. A full disk cannot be made portably in a test (no
tmpfs or loop mount without privileges); this reaches every writer apf and Hydra use:
open(), os.fdopen(), os.write() and os.pwrite().
"""
from __future__ import annotations

import builtins
import errno
import io
import os
import sys


def _path_of(fd: int) -> str:
    try:
        return os.readlink(f"/proc/self/fd/{fd}")
    except OSError:
        return ""


class _Failing:
    """A file object whose writes fail (after writing half of the first one)."""

    def __init__(self, f, path: str, code: int):
        self._f, self._path, self._code, self._written = f, path, code, False

    def write(self, data):
        if not self._written and len(data) > 1:
            self._written = True
            self._f.write(data[:len(data) // 2])
            self._f.flush()
        raise OSError(self._code, os.strerror(self._code), self._path)

    def __getattr__(self, name):
        return getattr(self._f, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._f.close()
        return False

    def __iter__(self):
        return iter(self._f)


def install(match: str, code: int) -> None:
    """Patch the writers: writes to a path containing `match` fail with `code`."""
    def hit(path) -> bool:
        try:
            p = os.fspath(path)
        except TypeError:
            return False
        p = p.decode() if isinstance(p, bytes) else str(p)
        return bool(p) and (match == "*" or match in os.path.abspath(p))

    real_open, real_fdopen = builtins.open, os.fdopen
    real_write, real_pwrite = os.write, os.pwrite

    def writes(mode) -> bool:
        return any(c in str(mode) for c in "wax+")

    def fake_open(file, mode="r", *args, **kw):
        f = real_open(file, mode, *args, **kw)
        if not isinstance(file, int) and writes(mode) and hit(file):
            return _Failing(f, os.fspath(file), code)
        return f

    def fake_fdopen(fd, mode="r", *args, **kw):
        f = real_fdopen(fd, mode, *args, **kw)
        path = _path_of(fd)
        return _Failing(f, path, code) if writes(mode) and hit(path) else f

    def fake_write(fd, data):
        if hit(_path_of(fd)):
            raise OSError(code, os.strerror(code))
        return real_write(fd, data)

    def fake_pwrite(fd, data, offset):
        if hit(_path_of(fd)):
            raise OSError(code, os.strerror(code))
        return real_pwrite(fd, data, offset)

    builtins.open = io.open = fake_open
    os.fdopen, os.write, os.pwrite = fake_fdopen, fake_write, fake_pwrite


def main() -> None:
    match, code, command, *args = sys.argv[1:]
    install(match, getattr(errno, code))
    sys.argv = [command, *args]
    if command == "apf":
        from apfcli.run.cli import main as run
    elif command == "apf-report":
        from apfcli.report.cli import main as run
    else:
        raise SystemExit(f"inject_faults: unknown command {command!r}")
    run()


if __name__ == "__main__":
    main()
