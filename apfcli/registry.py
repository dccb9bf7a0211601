"""One registry type for every extensible thing of apf (docs/contributing.md).

A `Registry` is a name -> entry mapping in registration order (the order of every table
and report that lists it) that refuses a name twice, can import every module of a package
so that the entries there register themselves (`discover`), and lists itself as a table
(`table`, `apf --list <kind>`). Levels, run figures, report sections, claims, loggers and
map-family constraints are each one `Registry`; everything that needs to know which of
them exist reads it rather than keeping a list of its own. Imports nothing of apf.
"""
from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable, Iterable, Mapping
from typing import Any, Generic, TypeVar

T = TypeVar("T")

# A column of the listing: an attribute of the entry, or (title, entry -> value)
Column = str | tuple[str, Callable[[Any], Any]]


def first_line(obj: Any) -> str:
    """The first line of an object's docstring (or of its `summary`), "" without one."""
    doc = getattr(obj, "summary", None)
    if not isinstance(doc, str):
        doc = getattr(obj, "__doc__", None) or ""
    lines = doc.strip().splitlines()
    return lines[0] if lines else ""


class Registry(dict, Generic[T]):
    """Registered entries of one kind, by name, in registration order.

    `kind` names one entry in messages ("level"); `columns` are what `table()` shows of
    each entry besides its name; `package` (optional) is the package whose modules
    `discover()` imports, each registering its own entries, except the module names in
    `skip` and those starting with "_"."""

    def __init__(self, kind: str, *, columns: Iterable[Column] = (), package: str | None = None,
                 skip: Iterable[str] = ()):
        super().__init__()
        self.kind = kind
        self.columns = tuple(columns)
        self.package = package
        self.skip = frozenset(skip)
        self._discovered = False

    def add(self, name: str, entry: T) -> T:
        """Register `entry` as `name`; a name registered twice is a programming error."""
        if name in self:
            raise ValueError(f"{self.kind} {name!r} is registered twice")
        self[name] = entry
        return entry

    def decorator(self, make: Callable[..., T] | None = None) -> Callable:
        """`@reg.decorator()` as a plain registering decorator: `@deco(name, **meta)` adds
        `make(name, fn, **meta)` (the function itself without `make`) and returns fn."""
        def deco(name: str, **meta: Any) -> Callable:
            def register(fn: Callable) -> Callable:
                self.add(name, make(name, fn, **meta) if make else fn)
                return fn
            return register
        return deco

    def discover(self) -> Registry[T]:
        """Import every module of `package` once (each registers its entries): self."""
        if self.package and not self._discovered:
            self._discovered = True
            pkg = importlib.import_module(self.package)
            for m in pkgutil.iter_modules(pkg.__path__):
                if m.name not in self.skip and not m.name.startswith("_"):
                    importlib.import_module(f"{self.package}.{m.name}")
        return self

    def rows(self) -> list[list[str]]:
        """The listing: a header row, then one row per entry (its name, then the columns)."""
        titles = [c if isinstance(c, str) else c[0] for c in self.columns]
        out = [[self.kind, *titles]]
        for name, entry in self.discover().items():
            cells = [name]
            for c in self.columns:
                if not isinstance(c, str):
                    v = c[1](entry)
                else:  # an attribute, or a key of an entry that is plain data (a YAML's)
                    v = entry.get(c) if isinstance(entry, Mapping) else getattr(entry, c, None)
                cells.append(_cell(v))
            out.append(cells)
        return out

    def table(self) -> str:
        """The listing as aligned plain text, one line per entry under a header."""
        rows = self.rows()
        widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
        return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows)


def _cell(v: Any) -> str:
    if v is None or v is False:
        return "-"
    if v is True:
        return "yes"
    if isinstance(v, (tuple, list, frozenset, set)):
        return ", ".join(map(str, v)) or "-"
    if isinstance(v, Mapping):
        return ", ".join(f"{k}={x}" for k, x in v.items()) or "-"
    if callable(v):
        return getattr(v, "__name__", "yes")
    return str(v)


# What `apf --list KIND` prints: where each registry lives, "module:attribute" (an attribute
# that is a function is called for the registry). Imported only when listed: `apf --list
# levels` loads the levels alone, as Hydra loads a plugin it is asked for.
CATALOGUE = {
    "levels": "apfcli.agent.levels:LEVELS",
    "figures": "apfcli.figures.registry:RUN_FIGURES",
    "sections": "apfcli.report.sections:SECTIONS",
    "claims": "apfcli.report.thesis.claims:CLAIMS",
    "families": "apfcli.world.families:families",
    "constraints": "apfcli.world.families:CONSTRAINTS",
    "loggers": "apfcli.loggers:BACKENDS",
}


def lookup(kind: str) -> Registry:
    """The registry `apf --list kind` prints; ValueError naming the kinds for another word."""
    if kind not in CATALOGUE:
        raise ValueError(f"--list: unknown kind {kind!r} (choose from {', '.join(CATALOGUE)})")
    module, _, attr = CATALOGUE[kind].partition(":")
    reg = getattr(importlib.import_module(module), attr)
    return (reg if isinstance(reg, Registry) else reg()).discover()
