"""One way to make and save a figure, for the run figures and the reports alike.

Figures are built with matplotlib's object API (`matplotlib.figure.Figure` on an Agg
canvas), never through pyplot: nothing is registered globally, no backend is switched for
the importing process and no window can open. Every PNG is rendered in memory and written
atomically (apfcli/atomic.py). Layout is fixed in inches (no layout engine: it would cost
about a third of the drawing time); the style, the heading and the output format are
apfcli/figures/style.py's.
"""
from __future__ import annotations

import io
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..atomic import atomic_write_bytes
from . import style as st
from .style import HEAD_IN, colorbar, heading, styled, top_margin  # noqa: F401 — the drawers' API

DPI = 100  # the figure's own dpi while drawing (layouts are in inches); saved at OUTPUT.dpi


def new_figure(w: float, h: float, **adjust) -> Figure:
    """A figure on an Agg canvas with fixed margins (fractions, as subplots_adjust)."""
    fig = Figure(figsize=(w, h), dpi=DPI)
    FigureCanvasAgg(fig)
    if adjust:
        fig.subplots_adjust(**adjust)
    return fig


# One Agg canvas per figure size, shared by every figure of that size this process renders:
# its renderer, and with it matplotlib's cache of text extents (per renderer), outlives the
# figure, so a sweep measures "episode" or a tick label once, not once per job. A figure is
# bound to its canvas only while it renders (rendering is sequential).
_CANVASES: dict[tuple, FigureCanvasAgg] = {}


def figure_bytes(fig: Figure, fmt: str | None = None) -> bytes:
    """The figure rendered in memory in `fmt` (the configured OUTPUT format by default) at
    OUTPUT.dpi; a PNG with zlib level 1 (~0.05 s less per figure than the default 6, files
    ~15% larger)."""
    fmt = fmt or st.OUTPUT.format
    key = (fig.get_figwidth(), fig.get_figheight(), fig.dpi)
    canvas = _CANVASES.get(key)
    if canvas is None:
        canvas = _CANVASES[key] = FigureCanvasAgg(fig)
    canvas.figure = fig
    fig.set_canvas(canvas)
    buf = io.BytesIO()
    extra = {"pil_kwargs": {"compress_level": 1}} if fmt == "png" else {"metadata": {"Date": None}
                                                                         if fmt == "svg" else
                                                                         {"CreationDate": None}}
    with st.style():
        fig.savefig(buf, format=fmt, dpi=st.OUTPUT.dpi, **extra)
    return buf.getvalue()


def png_bytes(fig: Figure) -> bytes:
    """The figure rendered as OUTPUT says (the name is older than figures.format)."""
    return figure_bytes(fig)


def save_figure(fig: Figure, path: Path) -> Path:
    """Render `fig` in the configured format and write it atomically to `path` with that
    format's suffix; returns the path written."""
    path = Path(path)
    path = path.with_name(st.file_name(path.name))
    data = figure_bytes(fig)
    atomic_write_bytes(path, data, sync=False)
    return path
