"""What a report section is, and the registry of sections (`SECTIONS`, `@section`)."""
from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ...registry import Registry, first_line


@dataclass
class Section:
    """One part of a report: its Markdown, console tables, figures and data."""

    key: str
    title: str
    md: str
    console: list[Any] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)


def unswept(swept: Sequence[str], used: Iterable[str]) -> list[str]:
    """The swept keys other than `used`: what splits a sweep into groups for a section."""
    u = set(used)
    return [k for k in swept if k not in u]


# (jobs, swept keys, figure dir) -> Section, or None when the sweep is not one it knows
SectionFn = Callable[[Sequence[Any], Sequence[str], Path], Section | None]


@dataclass(frozen=True)
class Registered:
    """A registered section: its key, its place and the function that builds it."""

    key: str
    order: int  # place in the report, smallest first
    build: SectionFn


# every module of apfcli.report.sections registers its section (generic.py: the table
# every report ends with, not a registered section)
SECTIONS: Registry[Registered] = Registry(
    "section", columns=("order", ("summary", lambda r: first_line(r.build))),
    package="apfcli.report.sections", skip=("base", "generic"))


def section(key: str, order: int):
    """Register the decorated function as the report section `key`, at place `order`."""
    def register(fn: SectionFn) -> SectionFn:
        SECTIONS.add(key, Registered(key, order, fn))
        return fn
    return register
