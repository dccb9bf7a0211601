"""Consoles that read well on a terminal and in a log (a Slurm log, `| tee`, CI).

On a terminal: rich's live progress bar and tables that fit the window (cells fold, never
cut). When stdout or stderr is not a terminal: no live bar but a plain progress line now and
then (`PlainProgress`: when a task starts, then at most one per `EVERY_S` seconds), and
every table at its natural
width, its title on a line of its own, so no cell is cut ("-581…") and no title is broken
mid-number, whatever COLUMNS says. Colour follows rich's rules: none in a log, none with
NO_COLOR set, FORCE_COLOR to force it. `quiet` (the config key) silences everything but
warnings and errors, which go to stderr.
"""
from __future__ import annotations

import time
from typing import Any, Optional

from rich.console import Console

EVERY_S = 10.0  # a log gets a progress line at most this often
WIDE = 10_000  # the width a table may take in a log: its natural one


class AppConsole(Console):
    """A rich Console that reads whole in a log: a table is printed at its natural width
    instead of having its cells cut to the console's, and a line of text is not broken
    (soft wrap). On a terminal it is rich's Console."""

    def print(self, *objects: Any, **kw: Any) -> None:  # type: ignore[override]
        if not is_log(self) or kw.get("width") is not None:
            return super().print(*objects, **kw)
        from rich.table import Table

        tables = [o for o in objects if isinstance(o, Table)]
        if not tables:
            kw.setdefault("soft_wrap", True)
            return super().print(*objects, **kw)
        if any(t.expand for t in tables):  # it would fill any width: give it what it needs
            need = max(self.measure(t, options=self.options.update_width(WIDE)).maximum
                       for t in tables)
        else:  # it takes its natural width, never more
            need = WIDE
        if need <= self.width:
            return super().print(*objects, **kw)
        width = self.width
        self.width = need
        try:
            return super().print(*objects, **kw)
        finally:
            self.width = width


def make(*, stderr: bool = False, quiet: bool = False) -> Console:
    """A console for stdout (results) or stderr (progress, warnings, errors); `quiet`
    silences stdout only."""
    return AppConsole(stderr=stderr, quiet=quiet and not stderr, highlight=False)


def is_log(console: Console) -> bool:
    """True when the console writes to a file or a pipe rather than a terminal."""
    return not console.is_terminal


def print_table(console: Console, table: Any, title: Optional[str] = None) -> None:
    """A table with its title on a line of its own above it (never broken mid-number); in
    a log at its natural width (AppConsole)."""
    if title:
        console.print(title, style="bold", soft_wrap=True, markup=False)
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

    def __enter__(self) -> "PlainProgress":
        return self

    def __exit__(self, *exc) -> None:
        return None

    def add_task(self, description: str, total: Optional[float] = None, **fields: Any) -> int:
        """A new task, announced by its first line (so a log says what is running); returns
        its id."""
        now = self.clock()
        tid = len(self.tasks)
        self.tasks[tid] = {"description": description, "total": total, "completed": 0,
                           "start": now, "last": now, "unit": fields.get("unit", "")}
        self.console.print(self.line(tid, now), markup=False, soft_wrap=True)
        return tid

    def update(self, task_id: int, *, completed: Optional[float] = None,
               advance: Optional[float] = None, total: Optional[float] = None,
               description: Optional[str] = None, **_: Any) -> None:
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

    def line(self, task_id: int, now: Optional[float] = None) -> str:
        """The task's progress line."""
        t = self.tasks[task_id]
        now = self.clock() if now is None else now
        done, total, elapsed = t["completed"], t["total"], now - t["start"]
        unit = f" {t['unit']}" if t["unit"] else ""
        if not total:
            return f"{t['description']}: {done:,.0f}{unit} · {_clock(elapsed)} elapsed"
        frac = min(done / total, 1.0)
        head = f"{t['description']}: {done:,.0f}/{total:,.0f}{unit}"
        if frac == 0:
            return head
        return (f"{head} ({100 * frac:.0f}%) · {_clock(elapsed)} elapsed · "
                f"eta {_clock(elapsed * (1 - frac) / frac)}")


class _Off:
    """No progress at all (progress=false, quiet=true)."""

    def __enter__(self) -> "_Off":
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
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)

    return Progress(TextColumn("{task.description}", style="bold", markup=False), BarColumn(),
                    MofNCompleteColumn(),
                    TextColumn("{task.fields[unit]}"), TimeElapsedColumn(), TextColumn("eta"),
                    TimeRemainingColumn(), console=console, transient=transient)
