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
import os
import struct
import zlib
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.mathtext import MathTextParser

from ..atomic import atomic_write_bytes
from . import style as st
from .style import HEAD_IN, colorbar, heading, styled, top_margin  # noqa: F401 — the drawers' API

# A forked process must not draw with its parent's FreeType fonts: an FT2Font reads its font
# file through a file offset that parent and child share after fork(), so both drawing at
# once read each other's glyph data (FreeType then fails, e.g. "FT_Load_Glyph ... too many
# hints", and the damaged face keeps failing). matplotlib empties its font cache in a child;
# its mathtext parse cache still holds parsed text with the parent's fonts in it, and every
# figure of apf draws mathtext (τ, κ, Q_{k+1}). The run figures' helper, the batched
# launcher's writers and apf-report's workers are all forks.
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=MathTextParser._parse_cached.cache_clear)

DPI = 100  # the figure's own dpi while drawing (layouts are in inches); saved at OUTPUT.dpi


def new_figure(w: float, h: float, **adjust) -> Figure:
    """A figure on an Agg canvas with fixed margins (fractions, as subplots_adjust)."""
    fig = Figure(figsize=(w, h), dpi=DPI)
    FigureCanvasAgg(fig)
    if adjust:
        fig.subplots_adjust(**adjust)
    return fig


def encode_png(rgba: np.ndarray, dpi: float, text: dict[str, str], level: int = 1) -> bytes:
    """An RGBA image (h, w, 4 uint8) as the PNG matplotlib's savefig writes through Pillow —
    IHDR, a tEXt chunk per `text` entry, pHYs (dpi), IDAT, IEND: the same pixels and
    metadata — at half its cost: every row with the PNG filter "up" (one vectorised
    subtraction; Pillow picks a filter per row) and zlib at `level`; files of the same size."""
    h, w = rgba.shape[:2]
    rows = np.empty((h, w * 4 + 1), np.uint8)
    rows[:, 0] = 2  # filter type "up": each byte minus the byte above it, modulo 256
    flat = np.ascontiguousarray(rgba).reshape(h, w * 4)
    rows[0, 1:] = flat[0]
    np.subtract(flat[1:], flat[:-1], out=rows[1:, 1:])

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    ppm = int(dpi / 0.0254 + 0.5)  # pixels per metre, rounded as Pillow rounds them
    return b"".join([b"\x89PNG\r\n\x1a\n", chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)),
                     *(chunk(b"tEXt", k.encode("latin-1") + b"\0" + v.encode("latin-1"))
                       for k, v in text.items()),
                     chunk(b"pHYs", struct.pack(">IIB", ppm, ppm, 1)),
                     chunk(b"IDAT", zlib.compress(rows.tobytes(), level)), chunk(b"IEND", b"")])


class _Canvas(FigureCanvasAgg):
    """Agg, its PNGs encoded by `encode_png` (what Pillow does at half the cost): about
    a fifth of a run figure's time was Pillow's PNG encoder. What encode_png does not
    write the same way (pnginfo, other Pillow options, text outside Latin-1) is Agg's own."""

    def print_png(self, filename_or_obj, *, metadata=None, pil_kwargs=None, **_figure_kw):
        # _figure_kw: what savefig passes every print method (facecolor, dpi, ...), which
        # matplotlib drops for Agg's own print_png: it is applied to the figure already
        import matplotlib

        text = {"Software": f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/",
                **(metadata or {})}
        text = {k: v for k, v in text.items() if v is not None}
        extra = set(pil_kwargs or {}) - {"compress_level"}
        if extra or not all(_latin1(k) and _latin1(v) for k, v in text.items()):
            return super().print_png(filename_or_obj, metadata=metadata, pil_kwargs=pil_kwargs)
        FigureCanvasAgg.draw(self)
        data = encode_png(np.asarray(self.buffer_rgba()), self.figure.dpi, text,
                          int((pil_kwargs or {}).get("compress_level", 6)))
        if hasattr(filename_or_obj, "write"):
            filename_or_obj.write(data)
        else:
            Path(filename_or_obj).write_bytes(data)


def _latin1(s: str) -> bool:
    try:
        s.encode("latin-1")
    except UnicodeEncodeError:
        return False
    return True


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
        canvas = _CANVASES[key] = _Canvas(fig)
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
