"""The logger registry: each backend's name, settings, what it needs installed, and its writer.

A backend is one function registered with `@backend(name, Options, requires=..., extra=...)`
in its own module (`to_csv.py`, `to_tensorboard.py`, ...): it gets a job's JobRecord and its
validated Options and returns one line saying where the job went. `Options` is a dataclass
whose fields are the keys of `conf/logger/<name>.yaml`; `check_config` validates the
`logger` node of a config against them (docs/model.md §9), and says which extra to install
when a backend's package is missing — without importing it.
"""
from __future__ import annotations

import dataclasses
import importlib.util
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError
from ..registry import Registry


@dataclass(frozen=True)
class Backend:
    """One registered logger."""

    name: str
    options: type  # a dataclass: the keys of conf/logger/<name>.yaml
    write: Callable[[Any, Any], str]  # (JobRecord, options) -> where the job was logged
    requires: tuple[str, ...] = ()  # importable names the backend needs
    extra: str | None = None  # the pip extra that installs them
    # options -> what is wrong with where it logs ("<key>: <what>") or None, in seconds
    probe: Callable[[Any], str | None] | None = None


# each to_<name>.py module of apfcli.loggers registers its backend
BACKENDS: Registry[Backend] = Registry(
    "logger", columns=(("extra", lambda b: b.extra), "requires",
                       ("options", lambda b: [f.name for f in dataclasses.fields(b.options)])),
    package="apfcli.loggers", skip=("context", "record", "registry"))


def backend(name: str, options: type, *, requires: tuple[str, ...] = (),
            extra: str | None = None, probe: Callable | None = None) -> Callable:
    """Register a writer as the logger `name` (selected as `logger=<name>`)."""
    def deco(fn: Callable) -> Callable:
        BACKENDS.add(name, Backend(name, options, fn, tuple(requires), extra, probe))
        return fn
    return deco


_PROBED: dict[tuple[str, str], str | None] = {}  # (logger, its options) -> its probe's answer


def probe_config(node: Any) -> None:
    """ConfigError if a chosen logger's store cannot be used (a tracking server that
    cannot be reached, a store that cannot be written): checked before a job runs, in
    seconds, once per store and process."""
    for name, opts in check_config(node).items():
        b = BACKENDS[name]
        if b.probe is None:
            continue
        key = (name, repr(opts))
        if key not in _PROBED:
            _PROBED[key] = b.probe(opts)
        if _PROBED[key]:
            raise ConfigError(f"{_PROBED[key]} (logger={name}; nothing was run)")


_CONVERT = re.compile(r"Value '(.*)' of type '\w+' could not be converted to (\w+)")
_TYPES = {"Integer": "an integer", "Float": "a number", "Boolean": "true or false",
          "String": "a string"}


def _options(b: Backend, given: Mapping[str, Any]):
    """The backend's Options from the config's values, or ConfigError naming the key."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    known = {f.name for f in dataclasses.fields(b.options)}
    for k in given:
        if k not in known:
            raise ConfigError(f"logger.{b.name}.{k}: unknown key (known: {', '.join(sorted(known))})")
    try:
        opts = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(b.options), dict(given)))
    except OmegaConfBaseException as e:
        msg = str(getattr(e, "msg", e)).strip().splitlines()[0]
        m = _CONVERT.search(msg)
        if m:
            msg = f"must be {_TYPES.get(m.group(2), m.group(2))}, got {m.group(1)!r}"
        raise ConfigError(f"logger.{b.name}.{getattr(e, 'full_key', '') or '?'}: {msg}") from None
    if getattr(opts, "every", 1) < 1:
        raise ConfigError(f"logger.{b.name}.every: must be >= 1, got {opts.every}")
    check = getattr(opts, "check", None)
    if check is not None:
        problem = check()
        if problem:
            raise ConfigError(f"logger.{b.name}.{problem}")
    return opts


def check_config(node: Any) -> dict[str, Any]:
    """The chosen loggers of a config's `logger` node, validated: {name: Options}, in the
    order chosen. Raises ConfigError for an unknown logger or key, a bad value, or a
    backend whose package is not installed (checked without importing it)."""
    from omegaconf import OmegaConf

    if node is None:
        return {}
    if OmegaConf.is_config(node):
        node = OmegaConf.to_container(node, resolve=True)
    if not isinstance(node, Mapping):
        raise ConfigError(f"logger: must be chosen as a config group (logger=csv, "
                          f"logger=[csv,mlflow]), got {node!r}")
    out: dict[str, Any] = {}
    for name, given in node.items():
        b = BACKENDS.get(str(name))
        if b is None:
            raise ConfigError(f"logger.{name}: unknown logger (choose from "
                              f"{', '.join(BACKENDS)})")
        if given is not None and not isinstance(given, Mapping):
            raise ConfigError(f"logger.{name}: must hold the logger's settings, got {given!r}")
        out[b.name] = _options(b, given or {})
        missing = [m for m in b.requires if importlib.util.find_spec(m) is None]
        if missing:
            raise ConfigError(f"logger={b.name}: {', '.join(missing)} is not installed; "
                              f"pip install 'apf[{b.extra}]'")
    return out
