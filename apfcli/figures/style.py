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

# the formats figures.format may name (the schema's FIGURE_FORMATS); the format and dpi
# themselves are the config's, defaulted once in the schema (apfcli/run/config.py, FiguresConf):
# each command passes them to `configure` before it draws
FORMATS = ("png", "svg", "pdf")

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
    "field": "magma",  # Φ, P-table, belief: the obstacle value dark, 0 light (trace.png too,
    # faded under the paths)
    "field_signed": "PuOr",  # a field with a goal attraction (> 0): diverging at 0
    "visits": "Blues",  # how many seeds' paths pass a cell
    "water": "Blues",  # water added by the escape (docs/model.md §6.12)
    "family": "viridis",  # lines of an ordered parameter family (one per κ, τ or q)
    "seeds": "tab10",  # one colour per seed (up to 10; else family)
}
FAMILY_SPAN = 0.9  # a family's lines take viridis from 0 to 0.9 (its top yellow is too light)
START_COLOUR, GOAL_COLOUR = "tab:blue", "tab:green"

# a paper's print widths (inches): one column, two columns; every figure apf draws is at
# most PRINT_WIDTH_IN wide, so that printed at its own size no text is below MIN_FONT_PT
COLUMN_IN, PRINT_WIDTH_IN = 3.5, 7.2
MIN_FONT_PT = 7.0

# a claim's verdict (robustness gallery and forest plots): a colour-blind-safe pair (Okabe
# and Ito's blue and orange, far apart in lightness too, so they read in greyscale), a
# marker and a hatch of its own for each, "undecided" light grey and open
VERDICT_COLOURS = {"holds": "#0072B2", "does not hold": "#E69F00", "unclear": "#C8C8C8",
                   "not run": "#FFFFFF"}
VERDICT_MARKERS = {"holds": "o", "does not hold": "X", "unclear": "s", "not run": ""}
VERDICT_HATCHES = {"holds": "", "does not hold": "xxx", "unclear": "", "not run": ""}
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


OUTPUT = Output("", 0)  # unset until a command configures it


def configure(figures: Any | None) -> Output:
    """Set OUTPUT from a config's `figures` node (a dict, DictConfig or FiguresConf with format
    and dpi; None, a config without one: OUTPUT as it is) and return it."""
    if figures is None:
        return OUTPUT
    get = figures.get if hasattr(figures, "get") else figures.__dict__.get
    fmt, dpi = str(get("format")), int(get("dpi"))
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


def family_colours(n: int) -> list:
    """The colours of an ordered family of n lines (κ, τ or q; CMAPS["family"]), from dark
    to light in the family's order: the same κ has the same colour in every figure of a
    sweep."""
    m = colormap("family")
    return [m(FAMILY_SPAN * i / max(1, n - 1)) for i in range(n)]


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
