"""A study's figures: a gallery of maps coloured by verdicts, and per claim a forest plot of its
effect across maps. Both in the run figures' house style (apfcli/figures/style.py: a bold
title and a caption line at the top, no top or right spines, the common font sizes)."""
from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle
from matplotlib.patheffects import withStroke
from matplotlib.ticker import MaxNLocator

from ..figures import style
from ..figures.canvas import new_figure, save_figure
from ..figures.style import (
    HEAD_IN,
    LEGEND_SIZE,
    PRINT_WIDTH_IN,
    VERDICT_COLOURS,
    VERDICT_HATCHES,
    VERDICT_MARKERS,
    heading,
    styled,
    top_margin,
)
from ..report.thesis.effects import clip_to, effect_range
from ..run.config import FiguresConf

# a verdict's colour; "unclear" is the verdict's name in the data, "undecided" its word in
# every figure (as in ROBUSTNESS.md and the forest plot's key)
COLOURS = VERDICT_COLOURS
WORD = {"holds": "holds", "does not hold": "does not hold", "unclear": "undecided",
        "not run": "not run"}
# a map's cells: S and G in colours no verdict has (reddish purple, bluish green)
CELL = {".": (1.0, 1.0, 1.0), "#": (0.15, 0.15, 0.15), "S": (0.8, 0.47, 0.65), "G": (0.0, 0.62, 0.45)}
CELL_NAMES = {"S": "S (start)", "G": "G (goal)", "#": "obstacle"}
GALLERY, FOREST = "gallery.png", "forest.png"
# a marker's edge: dark on the light orange cross, mid grey on the open square of "undecided"
VERDICT_EDGES = {"holds": VERDICT_COLOURS["holds"], "does not hold": "k", "unclear": "0.4"}
WHITE_EDGE = [withStroke(linewidth=1.8, foreground="white")]  # a number legible on any cell
KEY_CHARS_PER_IN = 15  # characters an inch of the claim key at LEGEND_SIZE (generous)
TICK_PT = 7  # a forest panel's titles, labels and ticks (at print width: MIN_FONT_PT)


def _rgb(rows: Sequence[str]) -> np.ndarray:
    return np.array([[CELL.get(ch, (1, 0, 1)) for ch in r] for r in rows])


def _hex(c: str) -> tuple[float, float, float]:
    return tuple(int(c[i:i + 2], 16) / 255 for i in (1, 3, 5))  # type: ignore[return-value]


def _study_caption(summary: dict) -> str:
    """Seeds and episodes per config, where the summary says them."""
    seeds, episodes = summary.get("seeds"), summary.get("episodes")
    return f" · {seeds} seeds × {episodes} episodes per config" if seeds and episodes else ""


def gallery(path: Path, summary: dict, n: int = 24) -> Path:
    """Up to n maps (the first of the study), each with a strip of its claims' verdicts."""
    return save_figure(gallery_figure(summary, n), path)


@styled
def gallery_figure(summary: dict, n: int = 24):
    """The gallery as a Figure: the study's first n maps, each with its verdict strip (one
    cell per claim, numbered when there is room), a key for the map's cells and the
    verdicts, and the claims by number."""
    maps = summary["maps"][:n]
    total = summary.get("maps_done") or len(summary["maps"])
    claims = [c["id"] for c in summary["claims"]]
    cols = min(4, max(1, len(maps)))  # four maps a row: PRINT_WIDTH_IN
    rows = max(1, math.ceil(len(maps) / cols))
    width = max(PRINT_WIDTH_IN * cols / 4, 4.8)
    # the claim key under the maps, wrapped at the figure's width: its room grows with it
    key = textwrap.wrap("verdict strip under each map, left to right: " + "; ".join(
        f"{i + 1} {c}" for i, c in enumerate(claims)), int((width - 0.3) * KEY_CHARS_PER_IN))
    key_in = 0.45 + 0.14 * len(key)
    head = HEAD_IN + 0.3  # the heading and the first row's two-line titles
    height = 2.3 * rows + head + key_in
    fig = new_figure(width, height, left=0.02, right=0.98, top=top_margin(height, 0.3),
                     bottom=key_in / height, wspace=0.1, hspace=0.4)
    for k, m in enumerate(maps):
        ax = fig.add_subplot(rows, cols, k + 1)
        img = _rgb(m["map"])
        h, w = img.shape[:2]
        ax.imshow(img, interpolation="nearest", extent=(-0.5, w - 0.5, h - 0.5, -0.5))
        # the strip: as many cells as claims, together as wide as the map, a line under it
        nc = max(1, len(claims))
        strip = np.array([[_hex(COLOURS.get(m["verdicts"].get(c, "not run"), "#ffffff"))
                           for c in claims] or [(1.0, 1.0, 1.0)]])
        y0, y1 = h - 0.5 + 0.25, h - 0.5 + 1.25
        ax.imshow(strip, interpolation="nearest", extent=(-0.5, w - 0.5, y1, y0), aspect="auto")
        cw = w / nc
        for j, c in enumerate(claims):  # a hatch of its own: the verdict reads in greyscale
            hatch = VERDICT_HATCHES.get(m["verdicts"].get(c, "not run"), "")
            if hatch:
                ax.add_patch(Rectangle((j * cw - 0.5, y0), cw, y1 - y0, fill=False, hatch=hatch,
                                       ec="0.15", lw=0))
        for j in range(nc + 1):
            ax.plot([j * cw - 0.5] * 2, [y0, y1], color="k", lw=0.4)
        ax.plot([-0.5, w - 0.5, w - 0.5, -0.5, -0.5], [y0, y0, y1, y1, y0], color="k", lw=0.6)
        if cw >= 0.9 * len(str(nc)):  # numbered cells where a number fits
            for j in range(len(claims)):
                ax.text((j + 0.5) * cw - 0.5, (y0 + y1) / 2, str(j + 1), ha="center",
                        va="center", fontsize=7, color="k", path_effects=WHITE_EDGE)
        ax.set_xlim(-0.5, w - 0.5)
        ax.set_ylim(y1 + 0.05, -0.5)
        held = sum(m["verdicts"].get(c) == "holds" for c in claims)
        decided = sum(m["verdicts"].get(c) in ("holds", "does not hold") for c in claims)
        ax.set_title(f"#{m['index']} (seed {m['seed']}):\n{held} of {decided} decided hold",
                     fontsize=7, loc="center")
        ax.set_xticks([])
        ax.set_yticks([])
        for side in ("top", "right"):
            ax.spines[side].set_visible(True)
    legend = ([Patch(facecolor=CELL[ch], edgecolor="0.3", lw=0.5, label=CELL_NAMES[ch])
               for ch in ("S", "G", "#")]
              + [Patch(facecolor=COLOURS[v], edgecolor="0.3", lw=0.5, label=WORD[v],
                       hatch=VERDICT_HATCHES[v]) for v in ("holds", "does not hold", "unclear")])
    fig.legend(handles=legend, loc="upper left", ncol=len(legend), fontsize=LEGEND_SIZE,
               frameon=False, bbox_to_anchor=(0.1 / width, (key_in - 0.04) / height),
               handlelength=1.2, columnspacing=1.0)
    fig.text(0.1 / width, 0.06 / height, "\n".join(key), fontsize=LEGEND_SIZE, va="bottom",
             ha="left", color="0.2")
    heading(fig, f"Family {summary['family']}: maps and verdicts",
            f"the first {len(maps)} of {total} maps" + _study_caption(summary)
            + " · a strip cell per claim (key below)")
    return fig


def forest(path: Path, summary: dict) -> Path:
    """Per claim, a forest plot: every map's effect with its interval (where the rule gives
    one), the maps sorted by effect and coloured by verdict, the threshold as a dashed line;
    the title gives the decided counts, the sign test across maps and the class."""
    return save_figure(forest_figure(summary), path)


def effect_label(claim: dict, chars: int = 48) -> str:
    """A panel's y label: what the claim's effect is (its description; the claim's id if it
    has none), wrapped to `chars` a line, at most three lines."""
    what = (claim.get("effect") or {}).get("is") or claim["id"]
    lines = textwrap.wrap(what, chars) if " " in what else _wrap_id(what, chars)
    if len(lines) > 3:
        lines = lines[:3]
        lines[-1] = lines[-1][: chars - 1].rstrip() + "…"
    return "\n".join(lines)


def _range_of(e: dict):
    """The values an effect can take: robustness.json's `range`, else from what it is."""
    rng = e.get("range")
    if isinstance(rng, (list, tuple)) and len(rng) == 2:
        return tuple(rng)
    return effect_range(e.get("is"))


FOREST_COLS = 3  # panels a row: three at PRINT_WIDTH_IN, 2.4 inches each
DENSE_MAPS = 40  # from this many maps on, intervals are touching bars (no moiré), see below


@styled
def forest_figure(summary: dict):
    """The forest plots as a Figure (forest's), PRINT_WIDTH_IN wide: three panels a row.

    Up to DENSE_MAPS maps, each map is a marker of its verdict (colour and shape) with its
    interval as an error bar. With more, a panel 1.7 inches wide would hold hundreds of
    hairline bars a pixel or two apart, which a raster draws as moiré: each map's interval
    is then a bar one map wide (the bars touch, a solid band whose colour is the verdict)
    and the effects one dark line over them."""
    claims = summary["claims"]
    cols = min(FOREST_COLS, max(1, len(claims)))
    rows = max(1, math.ceil(len(claims) / cols))
    width = PRINT_WIDTH_IN
    left, gap, right = 0.8, 0.85, 0.1  # inches: a y label of three lines and its ticks
    pw = (width - left - right - (cols - 1) * gap) / cols
    chars = int((pw + right) * 72 / (0.55 * TICK_PT))  # a title line at TICK_PT
    titles = [_forest_title(c, chars) for c in claims]
    # a row: the panel titles (as many lines as the longest), the axes, the x label
    above = 0.06 + 1.2 * TICK_PT / 72 * max(t.count("\n") + 1 for t in titles)
    ah, below = 1.4, 0.42
    top = HEAD_IN + 0.28  # the heading and the key's row under it
    height = top + rows * (above + ah + below) + 0.05
    fig = new_figure(width, height)
    ylab_chars = int(ah * 72 / (0.55 * TICK_PT))
    verdicts = [m["verdicts"] for m in summary["maps"]]
    any_dense = False
    for k, c in enumerate(claims):
        r, q = divmod(k, cols)
        y0 = height - top - r * (above + ah + below) - above - ah
        ax = fig.add_axes(((left + q * (pw + gap)) / width, y0 / height, pw / width, ah / height))
        e = c["effect"]
        ax.set_title(titles[k],
                     fontsize=TICK_PT, loc="left")
        ax.tick_params(labelsize=TICK_PT)
        rng = _range_of(e)
        pts = [(v, clip_to(ci, rng), t, m.get(c["id"], "not run"))
               for v, ci, t, m in zip(e["per_map"], e["per_map_ci"], e["per_map_threshold"], verdicts)
               if v is not None]
        ax.set_ylabel(effect_label(c, ylab_chars),
                      fontsize=TICK_PT)
        if not pts:
            ax.text(0.5, 0.5, "no effect on any map", ha="center", va="center",
                    transform=ax.transAxes, fontsize=TICK_PT, color="0.35")
            ax.set_xticks([])
            ax.set_yticks([])
            continue
        pts.sort(key=lambda x: x[0])
        xs = np.arange(1, len(pts) + 1)
        lo = np.array([(p[1] or [p[0]] * 2)[0] for p in pts], float)
        hi = np.array([(p[1] or [p[0]] * 2)[1] for p in pts], float)
        ys = np.array([p[0] for p in pts], float)
        dense = len(pts) >= DENSE_MAPS
        any_dense = any_dense or dense
        for verdict in ("holds", "does not hold", "unclear"):
            idx = np.array([i for i, p in enumerate(pts) if p[3] == verdict], int)
            if not len(idx):
                continue
            col = VERDICT_COLOURS[verdict]
            if dense:
                ax.bar(xs[idx], np.maximum(hi[idx] - lo[idx], 0.0), bottom=lo[idx], width=1.0,
                       color=col, lw=0, antialiased=False, gid=f"maps {verdict}")
            else:
                ax.errorbar(xs[idx], ys[idx], yerr=[np.maximum(ys[idx] - lo[idx], 0.0),
                                                    np.maximum(hi[idx] - ys[idx], 0.0)],
                            fmt=VERDICT_MARKERS[verdict], ms=4.5, lw=1.0, color=col,
                            mec=VERDICT_EDGES[verdict], mew=0.6,
                            mfc="white" if verdict == "unclear" else col,
                            label=WORD[verdict], gid=f"maps {verdict}")
        if dense:
            ax.plot(xs, ys, color="0.1", lw=1.0, gid="effects")
            ax.set_xlim(0.5, len(pts) + 0.5)
        else:
            ax.set_xlim(0.4, len(pts) + 0.6)
        thr = e["threshold"]
        if thr is not None:
            ax.axhline(thr, color="k", ls="--", lw=1)
        else:  # a threshold of its own on each map
            ax.plot(xs, [p[2] for p in pts], color="k", ls="--", lw=0.8)
        ax.xaxis.set_major_locator(MaxNLocator(5, integer=True))
        ax.set_xlabel("map rank by effect", fontsize=TICK_PT)
        ax.grid(True, axis="y", alpha=0.3)
    legend = [Patch(facecolor=VERDICT_COLOURS[v], edgecolor="0.3", lw=0.5, label=WORD[v])
              for v in ("holds", "does not hold", "unclear")]
    if not any_dense:  # the markers as drawn
        legend = [Line2D([], [], ls="none", marker=VERDICT_MARKERS[v], ms=5,
                         color=VERDICT_COLOURS[v], mec=VERDICT_EDGES[v], mew=0.6,
                         mfc="white" if v == "unclear" else VERDICT_COLOURS[v], label=WORD[v])
                  for v in ("holds", "does not hold", "unclear")]
    legend.append(Line2D([], [], color="k", ls="--", lw=1, label="threshold"))
    fig.legend(handles=legend, loc="upper right", ncol=len(legend), frameon=False,
               bbox_to_anchor=(1 - 0.05 / width, 1 - (HEAD_IN - 0.02) / height),
               handlelength=1.4, columnspacing=1.0)
    heading(fig, f"Family {summary['family']}: each claim's effect on "
                 f"{summary.get('maps_done', len(summary['maps']))} maps",
            "each map's effect with its 95% interval, cut at the effect's range"
            + _study_caption(summary))
    return fig


def _forest_title(c: dict, chars: int) -> str:
    """A forest panel's title: the claim's id, its maps by verdict, the sign test and class."""
    n, p = c["counts"], c["effect"]["across_maps"]["p_beyond"]
    return "\n".join(_wrap_id(c["id"], chars) + [
        f"{n['holds']} hold · {n['does not hold']} not · {n['unclear']} undecided",
        f"sign\u00a0test\u00a0p\u00a0{_p(p).replace(' ', chr(160))}: {c['class']}"])


def _wrap_id(name: str, chars: int) -> list[str]:
    """A claim id in lines of at most `chars`, broken after its underscores."""
    lines, cur = [], ""
    for part in name.replace("_", "_\n").split("\n"):
        if cur and len(cur) + len(part) > chars:
            lines.append(cur)
            cur = ""
        cur += part
    return lines + ([cur] if cur else [])


def _p(p) -> str:
    """A p-value with its relation: "= 0.055", "< 0.0001", "= —" without one."""
    return "= —" if p is None else ("< 0.0001" if p < 1e-4 else f"= {p:.2g}")


def _pct(x) -> str:
    return "—" if x is None else f"{100 * x:.0f}%"


def draw(out: Path, summary: dict) -> list[str]:
    """Both figures into DIR, written as the schema's figures.format and .dpi; their names
    relative to DIR."""
    style.configure(FiguresConf())
    return [p.name for p in (gallery(out / GALLERY, summary), forest(out / FOREST, summary))]
