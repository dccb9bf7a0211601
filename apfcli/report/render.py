"""Tables as Markdown and as rich console tables, and text files written atomically."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..atomic import atomic_write_bytes


def md_table(headers: Sequence[str], rows: Sequence[Sequence[str]], align: str = "") -> str:
    """A Markdown table; `align` per column: l, r or c (default r)."""
    esc = lambda s: str(s).replace("|", "\\|")  # noqa: E731
    al = [(align[i] if i < len(align) else "r") for i in range(len(headers))]
    sep = ["---:" if a == "r" else (":---" if a == "l" else ":---:") for a in al]
    lines = ["| " + " | ".join(esc(h) for h in headers) + " |", "|" + "|".join(sep) + "|"]
    lines += ["| " + " | ".join(esc(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def rich_table(title: str, headers: Sequence[str], rows: Sequence[Sequence[str]]):
    """The same table for the console (first column left, the rest right)."""
    from rich.table import Table

    t = Table(title=title, title_justify="left")
    for i, h in enumerate(headers):
        t.add_column(h, justify="left" if i == 0 else "right", style="bold" if i == 0 else None)
    for r in rows:
        t.add_row(*[str(c) for c in r])
    return t


def write_text(path: Path, text: str) -> None:
    """Write UTF-8 text atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))
