"""One way to make and save a figure, for the run figures and the reports alike.

Figures are built with matplotlib's object API (`matplotlib.figure.Figure` on an Agg
canvas), never through pyplot: nothing is registered globally, no backend is switched for
the importing process and no window can open. Every PNG is rendered in memory and written
atomically (apfcli/atomic.py). Layout is fixed in inches (no layout engine: it would cost
about a third of the drawing time), and every figure has the same heading: a short title
and one caption line under it that carries the details (the run, the units, the seeds).
"""
from __future__ import annotations

import io
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..atomic import atomic_write_bytes

DPI = 110
HEAD_IN = 0.62  # inches the heading (title and caption line) takes at the top
TITLE_SIZE, CAPTION_SIZE = 11, 8
CAPTION_COLOUR = "0.3"


def new_figure(w: float, h: float, **adjust) -> Figure:
    """A figure on an Agg canvas with fixed margins (fractions, as subplots_adjust)."""
    fig = Figure(figsize=(w, h), dpi=DPI)
    FigureCanvasAgg(fig)
    if adjust:
        fig.subplots_adjust(**adjust)
    return fig


def heading(fig: Figure, title: str, caption: str = "") -> None:
    """The figure's title (one short line) and its caption line under it, both left-aligned
    at the top; they take HEAD_IN inches, which the figure's top margin leaves free."""
    h = fig.get_figheight()
    fig.text(0.1 / fig.get_figwidth(), 1 - 0.1 / h, title, ha="left", va="top",
             fontsize=TITLE_SIZE, fontweight="bold")
    if caption:
        fig.text(0.1 / fig.get_figwidth(), 1 - 0.36 / h, caption, ha="left", va="top",
                 fontsize=CAPTION_SIZE, color=CAPTION_COLOUR)


def top_margin(h: float, extra: float = 0.0) -> float:
    """The `top` fraction of subplots_adjust that leaves the heading (and `extra` inches,
    e.g. for a panel title) free in a figure `h` inches high."""
    return 1 - (HEAD_IN + extra) / h


# One Agg canvas per figure size, shared by every figure of that size this process renders:
# its renderer, and with it matplotlib's cache of text extents (per renderer), outlives the
# figure, so a sweep measures "episode" or a tick label once, not once per job. A figure is
# bound to its canvas only while it renders (rendering is sequential).
_CANVASES: dict[tuple, FigureCanvasAgg] = {}
# Glyphs without hinting: about a third less time per text, no visible loss at this size.
_RC = {"text.hinting": "no_hinting"}


def png_bytes(fig: Figure) -> bytes:
    """The figure rendered to PNG in memory (zlib level 1: ~0.05 s less per figure than the
    default 6, files ~15% larger)."""
    import matplotlib

    key = (fig.get_figwidth(), fig.get_figheight(), fig.dpi)
    canvas = _CANVASES.get(key)
    if canvas is None:
        canvas = _CANVASES[key] = FigureCanvasAgg(fig)
    canvas.figure = fig
    fig.set_canvas(canvas)
    buf = io.BytesIO()
    with matplotlib.rc_context(_RC):
        fig.savefig(buf, format="png", dpi=DPI, pil_kwargs={"compress_level": 1})
    return buf.getvalue()


def save_figure(fig: Figure, path: Path) -> Path:
    """Render `fig` to PNG and write it to `path` atomically."""
    data = png_bytes(fig)
    atomic_write_bytes(Path(path), data, sync=False)
    return Path(path)
