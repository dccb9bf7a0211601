"""A run's composed config, kept on disk: the next `apf` with the same command line, in the
same folder, on the same config files and code, reads it back instead of composing it again.

Hydra's composition of apf's config (the defaults list, about 15 YAML files and the
schema, merged) costs about 0.11 s, a quarter of the shortest run (`apf episodes=1
plots=false`, docs/performance.md); reading the pickled result back costs about 2 ms. The
config read back is the one Hydra composed — the same nodes, flags and types (pickle keeps
an OmegaConf config whole) — so everything after the composition (the check, the run, the
files Hydra writes) is the same (tests/test_compose_cache.py).

What a composition depends on is its key: the config name, the overrides, the run mode,
the working directory (`hydra.runtime.cwd`), the job name, Hydra's version base, the
versions of Python, Hydra, OmegaConf and apf, every file of every config source (path,
size, modification time) and the structured configs of Hydra's ConfigStore (apf's schema,
Hydra's own, the plugins'), pickled. A composition is not kept when it read the
environment (`hydra.job.env_copy`), added config sources (`hydra.searchpath`), or warned.
A cache that cannot be read or written is no cache: apf composes as before.

    APF_COMPOSE_CACHE=0      compose every time (no cache)
    APF_CACHE_DIR=DIR        where apf keeps it (default $XDG_CACHE_HOME/apf, ~/.cache/apf)
"""
from __future__ import annotations

import hashlib
import os
import pickle
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

VERSION = 1  # of the cache's format: a change of what a key holds
KEPT = 64  # compositions kept; the least recently used go first


def folder() -> Path:
    """Where the compositions are kept (APF_CACHE_DIR, else the user's cache folder)."""
    base = os.environ.get("APF_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "apf")
    return Path(base) / "composed"


def load_configuration(loader, name: str, overrides: list[str], run_mode) -> Any:
    """`loader.load_configuration(name, overrides, run_mode=run_mode)`, from the cache when
    this composition is there; its exceptions and warnings as Hydra's own."""
    key = None
    if os.environ.get("APF_COMPOSE_CACHE", "1") not in ("0", "false", "no", "off"):
        try:
            key = _key(loader, name, overrides, run_mode)
        except Exception:  # noqa: BLE001 — a source it cannot fingerprint: compose
            key = None
    if key is not None:
        cfg = _read(key)
        if cfg is not None:
            return cfg
    with warnings.catch_warnings(record=True) as said:
        cfg = loader.load_configuration(name, overrides, run_mode=run_mode)
    for w in said:  # shown as they would have been (the filters applied when recorded)
        warnings.showwarning(w.message, w.category, w.filename, w.lineno, w.file, w.line)
    if key is not None and not said and _keepable(loader, cfg):
        _write(key, cfg)
    return cfg


def _key(loader, name: str, overrides: list[str], run_mode) -> str | None:
    import hydra
    import omegaconf
    from hydra import version
    from hydra.core.config_store import ConfigStore
    from hydra.core.utils import JobRuntime

    from . import __version__

    h = hashlib.sha256()

    def put(*parts: Any) -> None:
        h.update(repr(parts).encode("utf-8", "surrogatepass"))
        h.update(b"\0")

    put(VERSION, sys.version, hydra.__version__, omegaconf.__version__, __version__,
        str(version.getbase()), name, list(overrides), str(run_mode), os.getcwd(),
        JobRuntime().get("name"))
    # the code that composes — the loader's own folder of Hydra, OmegaConf's — as files on
    # disk (an edited install of either composes again)
    for code in (Path(sys.modules[type(loader).__module__].__file__).parent,
                 Path(omegaconf.__file__).parent):
        put(sorted((p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in code.glob("*.py")))
    for src in loader.get_sources():
        scheme = src.scheme()
        put(src.provider, src.path, scheme)
        if scheme == "structured":
            h.update(pickle.dumps(ConfigStore.instance().repo))
        elif scheme in ("pkg", "file"):
            where = _source_dir(src.path, scheme)
            if where is None:
                return None
            put(_tree(where))
        else:  # a source of a plugin: what it reads is not known here
            return None
    return h.hexdigest()


def _source_dir(path: str, scheme: str) -> Path | None:
    """The folder of a pkg:// or file:// config source (None: not one folder on disk)."""
    if scheme == "file":
        return Path(path) if os.path.isdir(path) else None
    import importlib

    try:
        mod = importlib.import_module(path)  # imported already, by Hydra's config source
    except Exception:  # noqa: BLE001 — no such package: Hydra reports it when composing
        return None
    where = getattr(mod, "__file__", None)  # None: a namespace package, several folders
    return Path(where).parent if where else None


def _tree(root: Path) -> list[tuple[str, int, int]]:
    """Every file under root: (path below root, size, modification time in ns)."""
    out = []
    top = len(str(root)) + 1
    for d, dirs, files in os.walk(root, followlinks=True):
        dirs[:] = sorted(x for x in dirs if x != "__pycache__")
        for f in sorted(files):
            p = os.path.join(d, f)
            st = os.stat(p)
            out.append((p[top:], st.st_size, st.st_mtime_ns))
    return out


def _keepable(loader, cfg) -> bool:
    """A composition that depends on nothing the key holds: no environment copied into it,
    no config source added by hydra.searchpath."""
    h = cfg.hydra
    if len(h.job.env_copy) or len(h.searchpath):
        return False
    used = [(s.provider, s.path) for s in h.runtime.config_sources]
    return used == [(s.provider, s.path) for s in loader.get_sources()]


def _read(key: str) -> Any | None:
    path = folder() / f"{key}.pickle"
    try:
        with open(path, "rb") as f:
            st = os.fstat(f.fileno())
            if hasattr(os, "getuid") and st.st_uid != os.getuid():
                return None  # another user's file: never unpickled
            cfg = pickle.load(f)
        OmegaConf.clear_cache(cfg)  # (none is written; an older apf's file may hold one)
        os.utime(path)  # recently used
    except Exception:  # noqa: BLE001 — absent, torn or stale: compose
        return None
    return cfg


def _write(key: str, cfg: Any) -> None:
    d = folder()
    try:
        d.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=d, prefix=f".{key[:16]}.", suffix=".tmp")
        try:
            # what resolvers returned while Hydra composed (${now:...}: the run directory's
            # time) is not kept: read back, they are resolved anew, as after a composition
            resolved = OmegaConf.get_cache(cfg)
            OmegaConf.clear_cache(cfg)
            try:
                with os.fdopen(fd, "wb") as f:
                    pickle.dump(cfg, f, protocol=pickle.HIGHEST_PROTOCOL)
            finally:
                OmegaConf.set_cache(cfg, resolved)
            os.replace(tmp, d / f"{key}.pickle")
        except BaseException:
            os.unlink(tmp)
            raise
        kept = sorted(d.glob("*.pickle"), key=lambda p: p.stat().st_mtime_ns)
        for old in kept[:-KEPT]:
            old.unlink(missing_ok=True)
    except Exception:  # noqa: BLE001 — read-only, full, raced: no cache this time
        pass
