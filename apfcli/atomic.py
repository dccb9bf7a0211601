"""Files written whole or not at all (docs/model.md §8): temp file + fsync + rename.

Every file apf writes — summaries, episode arrays, figures, reports — goes through
`atomic_write_bytes`, so a reader (or a run that was killed) sees the old file or the whole
new one, never a part. JSON is strict: non-finite numbers are written as null (`finite`).
"""
from __future__ import annotations

import json
import os
import secrets
from pathlib import Path
from typing import Any

import numpy as np


def atomic_write_bytes(path: Path, data: bytes, *, sync: bool = True) -> None:
    """Write `data` to a temporary file beside `path`, fsync it (unless sync=False: figures,
    which nothing refers to before summary.json lists them), rename it over `path`: a
    reader sees the old file or the whole new one, never a part. Permissions as for any new
    file (0666 less the umask), unlike tempfile.mkstemp's 0600."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            if sync:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_json(path: Path, obj: Any) -> None:
    """Write `obj` as strict JSON (no NaN/inf), atomically."""
    atomic_write_bytes(path, (json.dumps(obj, indent=2, allow_nan=False) + "\n").encode())


def finite(obj: Any) -> Any:
    """obj with every non-finite float (NaN, ±inf, also in numpy scalars) as None."""
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    return obj
