"""A study's figures: a gallery of maps coloured by verdicts, and per claim a forest plot of its
effect across maps. Both in the run figures' house style (apfcli/figures/style.py: a bold
title and a caption line at the top, no top or right spines, the common font sizes)."""
from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.patches import Patch

from ..config import FiguresConf
from ..figures import style
from ..figures.canvas import new_figure, save_figure
from ..figures.style import LEGEND_SIZE, heading, styled, top_margin
from ..report.thesis.effects import clip_to, effect_range

# a verdict's colour; "unclear" is the verdict's name in the data, "undecided" its word in
# every figure (as in ROBUSTNESS.md and the forest plot's key)
COLOURS = {"holds": "#2e8b57", "does not hold": "#c0392b", "unclear": "#b0b0b0", "not run": "#ffffff"}
WORD = {"holds": "holds", "does not hold": "does not hold", "unclear": "undecided",
        "not run": "not run"}
CELL = {".": (1.0, 1.0, 1.0), "#": (0.15, 0.15, 0.15), "S": (0.2, 0.4, 0.9), "G": (0.95, 0.7, 0.1)}
CELL_NAMES = {"S": "S (start)", "G": "G (goal)", "#": "obstacle"}
GALLERY, FOREST = "gallery.png", "forest.png"
KEY_CHARS_PER_IN = 15  # characters an inch of the claim key at LEGEND_SIZE (generous)
TITLE_CHARS = 56  # characters a line of a forest panel's title (7 pt on 3.3 inches)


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
    cols = min(6, max(1, len(maps)))
    rows = max(1, math.ceil(len(maps) / cols))
    width = 1.9 * cols
    # the claim key under the maps, wrapped at the figure's width: its room grows with it
    key = textwrap.wrap("verdict strip under each map, left to right: " + "; ".join(
        f"{i + 1} {c}" for i, c in enumerate(claims)), int((width - 0.3) * KEY_CHARS_PER_IN))
    key_in = 0.45 + 0.14 * len(key)
    head = 0.62 + 0.1
    height = 2.3 * rows + head + key_in
    fig = new_figure(width, height, left=0.02, right=0.98, top=top_margin(height, 0.1),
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
        for j in range(nc + 1):
            ax.plot([j * cw - 0.5] * 2, [y0, y1], color="k", lw=0.4)
        ax.plot([-0.5, w - 0.5, w - 0.5, -0.5, -0.5], [y0, y0, y1, y1, y0], color="k", lw=0.6)
        if cw >= 0.9:  # numbered cells where a number fits
            for j in range(len(claims)):
                ax.text((j + 0.5) * cw - 0.5, (y0 + y1) / 2, str(j + 1), ha="center",
                        va="center", fontsize=5.5, color="k")
        ax.set_xlim(-0.5, w - 0.5)
        ax.set_ylim(y1 + 0.05, -0.5)
        held = sum(m["verdicts"].get(c) == "holds" for c in claims)
        decided = sum(m["verdicts"].get(c) in ("holds", "does not hold") for c in claims)
        ax.set_title(f"#{m['index']} (seed {m['seed']}): {held} of {decided} decided hold",
                     fontsize=7, loc="center")
        ax.set_xticks([])
        ax.set_yticks([])
        for side in ("top", "right"):
            ax.spines[side].set_visible(True)
    legend = ([Patch(facecolor=CELL[ch], edgecolor="0.3", lw=0.5, label=CELL_NAMES[ch])
               for ch in ("S", "G", "#")]
              + [Patch(facecolor=COLOURS[v], edgecolor="0.3", lw=0.5, label=WORD[v])
                 for v in ("holds", "does not hold", "unclear")])
    fig.legend(handles=legend, loc="upper left", ncol=len(legend), fontsize=LEGEND_SIZE,
               frameon=False, bbox_to_anchor=(0.1 / width, (key_in - 0.04) / height),
               handlelength=1.2, columnspacing=1.0)
    fig.text(0.1 / width, 0.06 / height, "\n".join(key), fontsize=LEGEND_SIZE, va="bottom",
             ha="left", color="0.2")
    heading(fig, f"Family {summary['family']}: maps and verdicts",
            f"the first {len(maps)} of {total} maps (in the study's order)"
            + _study_caption(summary) + "; one strip cell per claim, numbered as below")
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
    lines = textwrap.wrap(what, chars)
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


@styled
def forest_figure(summary: dict):
    """The forest plots as a Figure (forest's)."""
    claims = summary["claims"]
    cols = min(3, max(1, len(claims)))
    rows = max(1, math.ceil(len(claims) / cols))
    height = 3.1 * rows + 0.62 + 0.5
    width = 4.4 * cols
    fig = new_figure(width, height, left=0.75 / width, right=0.98, top=top_margin(height, 0.5),
                     bottom=0.75 / height, wspace=0.5, hspace=0.95)
    verdicts = [m["verdicts"] for m in summary["maps"]]
    for k, c in enumerate(claims):
        ax = fig.add_subplot(rows, cols, k + 1)
        e = c["effect"]
        a = e["across_maps"]
        n = c["counts"]
        counts = (f"{n['holds']} hold / {n['does not hold']} not / {n['unclear']} undecided "
                  f"maps; " + f"sign test p {_p(a['p_beyond'])}".replace(" ", "\u00a0")
                  + f": {c['class']}")
        ax.set_title("\n".join([c["id"]] + textwrap.wrap(counts, TITLE_CHARS)), fontsize=7,
                     loc="left")
        ax.tick_params(labelsize=7)
        rng = _range_of(e)
        pts = [(v, clip_to(ci, rng), t, m.get(c["id"], "not run"))
               for v, ci, t, m in zip(e["per_map"], e["per_map_ci"], e["per_map_threshold"], verdicts)
               if v is not None]
        ax.set_ylabel(effect_label(c), fontsize=7)
        if not pts:
            ax.text(0.5, 0.5, "no effect on any map", ha="center", va="center", transform=ax.transAxes,
                    fontsize=7)
            continue
        pts.sort(key=lambda x: x[0])
        xs = np.arange(len(pts))
        for verdict in ("holds", "does not hold", "unclear"):
            idx = [i for i, p in enumerate(pts) if p[3] == verdict]
            if not idx:
                continue
            ys = np.array([pts[i][0] for i in idx])
            err = [[max(0.0, pts[i][0] - (pts[i][1] or [pts[i][0]] * 2)[0]) for i in idx],
                   [max(0.0, (pts[i][1] or [pts[i][0]] * 2)[1] - pts[i][0]) for i in idx]]
            ax.errorbar(xs[idx], ys, yerr=err, fmt="o", ms=2.5, lw=0.7, color=COLOURS[verdict],
                        label=WORD[verdict], gid=f"maps {verdict}")
        thr = e["threshold"]
        if thr is not None:
            ax.axhline(thr, color="k", ls="--", lw=1)
        else:  # a threshold of its own on each map
            ax.plot(xs, [p[2] for p in pts], color="k", ls="--", lw=0.8)
        ax.set_xlabel("maps, sorted by effect", fontsize=7)
        ax.grid(True, alpha=0.3)
    legend = [Patch(color=COLOURS[v], label=WORD[v]) for v in ("holds", "does not hold", "unclear")]
    fig.legend(handles=legend, loc="upper right", ncol=3, frameon=False,
               bbox_to_anchor=(0.98, 1 - 0.06 / height))
    heading(fig, f"Family {summary['family']}: each claim's effect on "
                 f"{summary.get('maps_done', len(summary['maps']))} maps",
            "bars: each map's 95% interval, cut at the values the effect can take; dashed: the "
            "rule's threshold; colour: the map's verdict by its claim's rule"
            + _study_caption(summary))
    return fig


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
