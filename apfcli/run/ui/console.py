"""Consoles that read well on a terminal and in a log (a Slurm log, `| tee`, CI).

Everything fits the console's width: the terminal's, else COLUMNS, else `LOG_WIDTH` (100)
in a log. A table wider than that is split into several, each repeating the first (key)
column, and a cell wraps only when the key and that one column alone do not fit: no cell is
ever cut ("-581…"). A line of parts (`a · b · c`, a sweep job's result) breaks between its
parts (`fit_parts`), a progress line shortens its label, never its counts. On a terminal:
rich's live progress bar; in a log no live bar but a plain progress line now and then
(`PlainProgress`: when a task starts, then at most one per `EVERY_S` seconds). Colour
follows rich's rules: none in a log, none with NO_COLOR set, FORCE_COLOR to force it.
`quiet` (the config key) silences everything but warnings and errors, which go to stderr.
"""
from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Sequence
from typing import Any

from rich.console import Console

EVERY_S = 10.0  # a log gets a progress line at most this often
LOG_WIDTH = 100  # a log's width when COLUMNS does not say
WIDE = 10_000  # wide enough to measure a table's natural width
CONTINUED = "  "  # the indent of a line's continuation


def _cells_width(console: Console, table: Any) -> int:
    return console.measure(table, options=console.options.update_width(WIDE)).maximum


def split_table(console: Console, table: Any, width: int) -> list[Any]:
    """`table` as tables of at most `width` columns: its first column, then as many of the
    others as fit, in order; a later part's title says it continues. Cells are whole
    (`fold` wraps only a cell that cannot fit beside the key column at all)."""
    if not table.columns or _cells_width(console, table) <= width:
        return [table]
    key, rest = table.columns[0], table.columns[1:]

    def part(cols: Sequence[Any], title: Any) -> Any:
        import copy

        t = copy.copy(table)
        t.columns = [dataclasses.replace(c, _index=i, overflow="fold")
                     for i, c in enumerate([key, *cols])]
        t.title, t.caption = title, None
        return t

    groups: list[list[Any]] = [[]]
    for col in rest:
        if groups[-1] and _cells_width(console, part([*groups[-1], col], None)) > width:
            groups.append([])
        groups[-1].append(col)
    title = table.title
    more = f"{title} (continued)" if isinstance(title, str) and title else None
    parts = [part(g, title if i == 0 else more) for i, g in enumerate(groups)]
    parts[-1].caption = table.caption
    return parts


def fit_parts(parts: Sequence[str], width: int, sep: str = " · ", lead: str = "") -> str:
    """Parts joined by `sep` in lines of at most `width` characters, broken between parts
    (the first line starts with `lead`, the others are indented by CONTINUED more); a
    part longer than a line is kept whole on a line of its own."""
    lines: list[str] = []
    for p in parts:
        if lines and len(lines[-1]) + len(sep) + len(p) <= width:
            lines[-1] += sep + p
        else:
            lines.append((lead + CONTINUED if lines else lead) + p)
    return "\n".join(lines)


def _log_width() -> int:
    try:
        return max(20, int(os.environ.get("COLUMNS", "")))
    except ValueError:
        return LOG_WIDTH


class AppConsole(Console):
    """A rich Console whose tables fit its width (split by columns, `split_table`) and
    whose width in a log is COLUMNS or LOG_WIDTH; a line of text in a log is not broken
    (soft wrap): what must fit is laid out to fit (fit_parts). On a terminal it is rich's
    Console otherwise."""

    def __init__(self, *a: Any, **kw: Any) -> None:
        super().__init__(*a, **kw)
        if kw.get("width") is None and not self.is_terminal:
            self.width = _log_width()

    def print(self, *objects: Any, **kw: Any) -> None:  # type: ignore[override]
        from rich.table import Table

        if any(isinstance(o, Table) for o in objects):
            width = kw.get("width") or self.width
            split = [p for o in objects for p in (split_table(self, o, width)
                                                  if isinstance(o, Table) else [o])]
            if len(split) > len(objects):
                for i, o in enumerate(split):  # a blank line between the parts
                    if i:
                        super().print("")
                    if isinstance(o, Table) and isinstance(o.title, str) and o.title:
                        # its title on a line of its own: a table's would wrap at its width
                        super().print(o.title, style=o.title_style or "bold", markup=False,
                                      soft_wrap=True)
                        o.title = None
                    super().print(o, **kw)
                return None
            return super().print(*objects, **kw)
        if is_log(self):
            kw.setdefault("soft_wrap", True)
        return super().print(*objects, **kw)


def make(*, stderr: bool = False, quiet: bool = False) -> Console:
    """A console for stdout (results) or stderr (progress, warnings, errors); `quiet`
    silences stdout only."""
    return AppConsole(stderr=stderr, quiet=quiet and not stderr, highlight=False)


def is_log(console: Console) -> bool:
    """True when the console writes to a file or a pipe rather than a terminal."""
    return not console.is_terminal


def print_table(console: Console, table: Any, title: str | None = None) -> None:
    """A table with its title on a line of its own above it (broken only between its
    ` · ` parts); the table split to fit the width (AppConsole)."""
    if title:
        console.print(fit_parts(title.split(" · "), console.width), style="bold",
                      soft_wrap=True, markup=False)
    console.print(table)


def _clock(seconds: float) -> str:
    s = int(seconds)
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


class PlainProgress:
    """A progress display for a log: one plain line per task at most every `every_s`
    seconds, `label: 1,250/2,500 episodes (50%) · 0:00:12 elapsed · eta 0:00:12`. The API
    is the part of rich's Progress that apf uses (add_task, update, advance, a context)."""

    def __init__(self, console: Console, every_s: float = EVERY_S, clock=time.monotonic):
        self.console, self.every_s, self.clock = console, every_s, clock
        self.tasks: dict[int, dict[str, Any]] = {}

    def __enter__(self) -> PlainProgress:
        return self

    def __exit__(self, *exc) -> None:
        return None

    def add_task(self, description: str, total: float | None = None, **fields: Any) -> int:
        """A new task, announced by its first line (so a log says what is running); returns
        its id."""
        now = self.clock()
        tid = len(self.tasks)
        self.tasks[tid] = {"description": description, "total": total, "completed": 0,
                           "start": now, "last": now, "unit": fields.get("unit", "")}
        self.console.print(self.line(tid, now), markup=False, soft_wrap=True)
        return tid

    def update(self, task_id: int, *, completed: float | None = None,
               advance: float | None = None, total: float | None = None,
               description: str | None = None, **_: Any) -> None:
        """Set or advance a task's count (and its total, its label); print its line if it
        is due."""
        t = self.tasks[task_id]
        if total is not None:
            t["total"] = total
        if description is not None:
            t["description"] = description
        if completed is not None:
            t["completed"] = completed
        if advance is not None:
            t["completed"] += advance
        now = self.clock()
        if now - t["last"] >= self.every_s:
            t["last"] = now
            self.console.print(self.line(task_id, now), markup=False, soft_wrap=True)

    def advance(self, task_id: int, advance: float = 1) -> None:
        """Advance a task by `advance`."""
        self.update(task_id, advance=advance)

    def line(self, task_id: int, now: float | None = None) -> str:
        """The task's progress line."""
        t = self.tasks[task_id]
        now = self.clock() if now is None else now
        done, total, elapsed = t["completed"], t["total"], now - t["start"]
        unit = f" {t['unit']}" if t["unit"] else ""
        if not total:
            counts = f": {done:,.0f}{unit} · {_clock(elapsed)} elapsed"
            return shorten(t["description"], self.console.width - len(counts)) + counts
        frac = min(done / total, 1.0)
        counts = f": {done:,.0f}/{total:,.0f}{unit}"
        if frac > 0:
            counts += (f" ({100 * frac:.0f}%) · {_clock(elapsed)} elapsed · "
                       f"eta {_clock(elapsed * (1 - frac) / frac)}")
        return shorten(t["description"], self.console.width - len(counts)) + counts


def shorten(label: str, width: int) -> str:
    """A label in at most `width` characters (at least 12): its end replaced by `…`."""
    width = max(12, width)
    return label if len(label) <= width else label[:width - 1].rstrip() + "…"


# what a progress bar's line needs besides its label: the bar (at least 10), the counts
# (`12,500/12,500`), the unit, the two clocks and their gaps
BAR_RESERVE = 56


class _Off:
    """No progress at all (progress=false, quiet=true)."""

    def __enter__(self) -> _Off:
        return self

    def __exit__(self, *exc) -> None:
        return None

    def add_task(self, *a: Any, **k: Any) -> int:
        return 0

    def update(self, *a: Any, **k: Any) -> None:
        return None

    def advance(self, *a: Any, **k: Any) -> None:
        return None


def progress(console: Console, *, enabled: bool = True, transient: bool = False):
    """A progress display: rich's live bar on a terminal, PlainProgress in a log, nothing
    when disabled. Tasks carry a `unit` field (`add_task(label, total=n, unit="episodes")`)."""
    if not enabled:
        return _Off()
    if is_log(console):
        return PlainProgress(console)
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.table import Column

    # the label gives way (…) so that the counts and clocks are always whole
    label = Column(max_width=max(12, console.width - BAR_RESERVE), no_wrap=True,
                   overflow="ellipsis")
    whole = lambda: Column(no_wrap=True)  # noqa: E731
    return Progress(TextColumn("{task.description}", style="bold", markup=False,
                               table_column=label),
                    BarColumn(bar_width=None, table_column=Column(min_width=10, ratio=1)),
                    MofNCompleteColumn(table_column=whole()),
                    TextColumn("{task.fields[unit]}", table_column=whole()),
                    TimeElapsedColumn(table_column=whole()), TextColumn("eta"),
                    TimeRemainingColumn(table_column=whole()), console=console,
                    transient=transient, expand=True)
