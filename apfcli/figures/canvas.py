"""One way to make and save a figure, for the run figures and the reports alike.

Figures are built with matplotlib's object API (`matplotlib.figure.Figure` on an Agg
canvas), never through pyplot: nothing is registered globally, no backend is switched for
the importing process, no window can open, and a figure is freed once it is saved. Every
PNG is rendered in memory and written atomically (apfcli/atomic.py).
"""
from __future__ import annotations

import io
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..atomic import atomic_write_bytes

DPI = 110


def new_figure(w: float, h: float, **adjust) -> Figure:
    """A figure on an Agg canvas with fixed margins (fractions, as subplots_adjust); a
    layout engine would cost about a third of the drawing time."""
    fig = Figure(figsize=(w, h), dpi=DPI)
    FigureCanvasAgg(fig)
    if adjust:
        fig.subplots_adjust(**adjust)
    return fig


def save_figure(fig: Figure, path: Path) -> Path:
    """Render `fig` to PNG and write it to `path` atomically; the figure is cleared."""
    buf = io.BytesIO()
    try:
        # zlib level 1: ~0.05 s less per figure than the default 6, files ~15% larger
        fig.savefig(buf, format="png", dpi=DPI, pil_kwargs={"compress_level": 1})
    finally:
        fig.clear()
    atomic_write_bytes(Path(path), buf.getvalue(), sync=False)
    return Path(path)
