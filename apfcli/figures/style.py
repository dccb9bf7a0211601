"""One style for every figure apf draws: runs, sweep reports, REPORT.md, pages and studies.

- `RC`: the matplotlib settings every figure is drawn and saved under (`style()`), so no
  drawer sets a font size of its own for the common parts (ticks, labels, legends);
- `CMAPS`: one colour map per quantity — the field Φ and the belief on one map, visits,
  water, the lines of a parameter family — so a quantity looks the same in every figure;
- `heading`: a bold title on the left and one caption line under it, at the top of every
  figure (the run, the units, the seeds); `colorbar`: a colour bar always with its label;
- `OUTPUT`: the file format and resolution (`figures.format=png|svg|pdf`, `figures.dpi`,
  conf/config.yaml), set from a run's config by `configure`.

Nothing here draws data; apfcli/figures/canvas.py makes and saves figures with it.
"""
from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

# what a config without a `figures` key gets: the schema's figures.format and .dpi
# (apfcli/run/config.py, FiguresConf; figures sit below the config and cannot read it there,
# tests/test_architecture.py checks the two agree)
FORMATS = ("png", "svg", "pdf")
DEFAULT_FORMAT = "png"
DEFAULT_DPI = 200  # print-ready raster; the layouts are fixed in inches, so only pixels grow

HEAD_IN = 0.62  # inches the heading (title and caption line) takes at the top
TITLE_SIZE, CAPTION_SIZE = 11, 8
CAPTION_COLOUR = "0.3"
PANEL_TITLE_SIZE = 9  # a panel's own title (left, above its axes)
LABEL_SIZE, TICK_SIZE, LEGEND_SIZE = 9, 8, 7.5

RC: dict[str, Any] = {
    "font.size": LABEL_SIZE, "axes.labelsize": LABEL_SIZE, "axes.titlesize": PANEL_TITLE_SIZE,
    "axes.titlelocation": "left", "xtick.labelsize": TICK_SIZE, "ytick.labelsize": TICK_SIZE,
    "legend.fontsize": LEGEND_SIZE, "legend.frameon": False, "axes.grid": False,
    "grid.alpha": 0.3, "axes.spines.top": False, "axes.spines.right": False,
    "image.interpolation": "nearest", "savefig.facecolor": "white",
    # glyphs without hinting: about a third less time per text, no visible loss
    "text.hinting": "no_hinting",
    # SVG keeps text as text (searchable, editable); PDF embeds TrueType, not Type 3
    "svg.fonttype": "none", "pdf.fonttype": 42,
}

# one colour map per quantity, in every figure that shows it
CMAPS: dict[str, str] = {
    "field": "magma",  # Φ, P-table, belief: the obstacle value dark, 0 light
    "field_signed": "PuOr",  # a field with a goal attraction (> 0): diverging at 0
    "field_background": "Greys_r",  # Φ under a path (trace.png): light, paths on top
    "visits": "Blues",  # how many seeds' paths pass a cell
    "water": "Blues",  # water added by the escape (docs/model.md §6.12)
    "family": "viridis",  # lines of a parameter family (one per τ, one per q)
    "seeds": "tab10",  # one colour per seed (up to 10; else family)
}
START_COLOUR, GOAL_COLOUR = "tab:blue", "tab:green"
MEAN_COLOUR = "k"
BAND_ALPHA = 0.15


@dataclass
class Output:
    """What a figure is written as: `format` (png, svg, pdf) and `dpi` (a raster's pixels
    per inch; svg and pdf keep vectors and rasterise only dense images at it)."""

    format: str
    dpi: int

    @property
    def suffix(self) -> str:
        return "." + self.format


OUTPUT = Output(DEFAULT_FORMAT, DEFAULT_DPI)


def configure(figures: Any | None = None) -> Output:
    """Set OUTPUT from a config's `figures` node (a dict or DictConfig with format and dpi;
    None: the defaults) and return it."""
    get = (figures or {}).get if figures is not None else {}.get
    fmt, dpi = str(get("format", DEFAULT_FORMAT)), int(get("dpi", DEFAULT_DPI))
    if fmt not in FORMATS:
        raise ValueError(f"figures.format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    OUTPUT.format, OUTPUT.dpi = fmt, dpi
    return OUTPUT


def file_name(name: str) -> str:
    """A figure's file name in the configured format: `reward.png` -> `reward.svg`."""
    stem = name.rsplit(".", 1)[0] if name.endswith((".png", ".svg", ".pdf")) else name
    return stem + OUTPUT.suffix


@contextlib.contextmanager
def style() -> Iterator[None]:
    """Draw and save under RC."""
    import matplotlib

    with matplotlib.rc_context(RC):
        yield


def styled(fn):
    """Decorate a function that draws a figure: it draws under RC (sizes, spines and legend
    frames are fixed when an artist is made, so the style must be on while drawing)."""
    import functools

    @functools.wraps(fn)
    def draw(*args, **kw):
        with style():
            return fn(*args, **kw)
    return draw


def colormap(quantity: str):
    """The colour map of a quantity (CMAPS)."""
    from matplotlib import colormaps

    return colormaps[CMAPS[quantity]]


def heading(fig, title: str, caption: str = "") -> None:
    """The figure's title (one short bold line) and its caption line under it, both
    left-aligned at the top; they take HEAD_IN inches, which the top margin leaves free."""
    h, w = fig.get_figheight(), fig.get_figwidth()
    fig.text(0.1 / w, 1 - 0.1 / h, title, ha="left", va="top", fontsize=TITLE_SIZE,
             fontweight="bold")
    if caption:
        fig.text(0.1 / w, 1 - 0.36 / h, caption, ha="left", va="top", fontsize=CAPTION_SIZE,
                 color=CAPTION_COLOUR)


def colorbar(fig, mappable, label: str, *, cax=None, ax=None, **kw):
    """A colour bar that always says what its colours are."""
    if not label:
        raise ValueError("a colour bar needs a label")
    cb = fig.colorbar(mappable, cax=cax, ax=ax, **kw)
    cb.set_label(label, fontsize=LABEL_SIZE)
    cb.ax.tick_params(labelsize=TICK_SIZE)
    return cb


LEGEND_ROW_IN = 0.26  # inches a legend row above an axes takes


def legend_above(ax, handles=None, *, ncol: int | None = None):
    """The axes' legend in one row right-aligned above it, clear of every data point (its
    top margin leaves LEGEND_ROW_IN free); None if there is nothing to name."""
    if handles is None:
        handles = [h for h in ax.get_legend_handles_labels()[0]]
    handles = [h for h in handles if not str(h.get_label()).startswith("_")]
    if not handles:
        return None
    return ax.legend(handles=handles, loc="lower right", bbox_to_anchor=(1.0, 1.0),
                     ncol=ncol or len(handles), frameon=False, borderaxespad=0.2,
                     handlelength=1.6, columnspacing=1.2)


def panel_title(ax, text: str) -> None:
    """A panel's own title: left, above its axes, smaller than the figure's."""
    ax.set_title(text, loc="left", fontsize=PANEL_TITLE_SIZE)


def top_margin(h: float, extra: float = 0.0) -> float:
    """The `top` fraction of subplots_adjust that leaves the heading (and `extra` inches,
    e.g. for a panel title) free in a figure `h` inches high."""
    return 1 - (HEAD_IN + extra) / h
