"""The sections of a sweep report, one registry (`SECTIONS` in base.py, `@section`).

A section recognises the sweep it can say something about (a level comparison, a κ sweep,
a τ × q grid, every level on every setup) and returns its Markdown, console tables,
figures and data, or None. Every module of this package is imported here, so a section
registers itself by being here: adding one is one module with a `@section(key, order)`
function (docs/contributing.md). The table of every run (generic.py) is not a registered
section: every report ends with it.
"""
from __future__ import annotations

from .base import SECTIONS, Registered, Section, section, unswept

SECTIONS.discover()


def ordered() -> list[Registered]:
    """The registered sections in report order."""
    return sorted(SECTIONS.values(), key=lambda r: (r.order, r.key))


__all__ = ["SECTIONS", "Section", "section", "unswept", "ordered"]
