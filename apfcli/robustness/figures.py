"""A study's figures: a gallery of maps coloured by verdicts, each claim's statistic across maps."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.patches import Patch

from ..figures.canvas import new_figure, save_figure

COLOURS = {"holds": "#2e8b57", "does not hold": "#c0392b", "unclear": "#b0b0b0", "not run": "#ffffff"}
CELL = {".": (1.0, 1.0, 1.0), "#": (0.15, 0.15, 0.15), "S": (0.2, 0.4, 0.9), "G": (0.95, 0.7, 0.1)}
GALLERY, STATISTICS = "gallery.png", "statistics.png"


def _rgb(rows: Sequence[str]) -> np.ndarray:
    return np.array([[CELL.get(ch, (1, 0, 1)) for ch in r] for r in rows])


def gallery(path: Path, summary: dict, n: int = 24) -> Path:
    """Up to n maps (the first of the study), each with a strip of its claims' verdicts."""
    maps = summary["maps"][:n]
    claims = [c["id"] for c in summary["claims"]]
    cols = min(6, max(1, len(maps)))
    rows = max(1, math.ceil(len(maps) / cols))
    # the key under the maps grows with the claims: its room in inches, the margins as
    # fractions of the height that includes it (a fraction per claim passed 1 at 36 claims)
    width = 1.9 * cols
    key = "strip under each map, left to right: " + "; ".join(
        f"{i + 1} {c}" for i, c in enumerate(claims))
    lines = math.ceil(len(key) / (width * 19))  # about 19 characters an inch at 6 pt
    key_in = 0.45 + 0.11 * lines
    height = 2.25 * rows + 0.6 + key_in
    fig = new_figure(width, height, left=0.02, right=0.98, top=1 - 0.6 / height,
                     bottom=key_in / height, wspace=0.1, hspace=0.35)
    for k, m in enumerate(maps):
        ax = fig.add_subplot(rows, cols, k + 1)
        img = _rgb(m["map"])
        h = img.shape[0]
        strip = np.ones((2, img.shape[1], 3))
        for j, cid in enumerate(claims[:img.shape[1]]):
            c = COLOURS.get(m["verdicts"].get(cid, "not run"), "#ffffff")
            strip[1, j] = tuple(int(c[i:i + 2], 16) / 255 for i in (1, 3, 5))
        ax.imshow(np.concatenate([img, strip]), interpolation="nearest")
        ax.axhline(h - 0.5, color="k", lw=0.8)
        for j in range(len(claims[:img.shape[1]]) + 1):
            ax.plot([j - 0.5, j - 0.5], [h + 0.5, h + 1.5], color="k", lw=0.4)
        held = sum(m["verdicts"].get(c) == "holds" for c in claims)
        ax.set_title(f"#{m['index']} (seed {m['seed']}): {held}/{len(claims)} hold", fontsize=7)
        ax.set_xticks([])
        ax.set_yticks([])
    legend = [Patch(color=COLOURS[v], label=v) for v in ("holds", "does not hold", "unclear")]
    fig.legend(handles=legend, loc="upper right", ncol=3, fontsize=7, frameon=False,
               bbox_to_anchor=(0.98, (key_in - 0.02) / height))  # under the maps, above the key
    fig.text(0.02, 0.01, key, fontsize=6, wrap=True, va="bottom")
    fig.suptitle(f"family {summary['family']}: maps and verdicts", fontsize=9,
                 y=1 - 0.12 / height)
    return save_figure(fig, path)


def statistics(path: Path, summary: dict) -> Path:
    """Per claim: the histogram of its statistic over the maps, by verdict, with the rule's
    threshold."""
    claims = summary["claims"]
    cols = min(3, max(1, len(claims)))
    rows = max(1, math.ceil(len(claims) / cols))
    height = 2.6 * rows + 0.4
    fig = new_figure(4.2 * cols, height, left=0.07, right=0.98, top=1 - 0.75 / height,
                     bottom=0.55 / height, wspace=0.3, hspace=0.75)
    verdicts = [m["verdicts"] for m in summary["maps"]]
    for k, c in enumerate(claims):
        ax = fig.add_subplot(rows, cols, k + 1)
        st = c["statistic"]
        vals = st["per_map"]
        ax.set_title(f"{c['id']}: holds on {_pct(c['fraction'])}", fontsize=8)
        ax.tick_params(labelsize=7)
        have = [v for v in vals if v is not None]
        if not have:
            ax.text(0.5, 0.5, "no statistic", ha="center", va="center", transform=ax.transAxes)
            continue
        lo, hi = min(have), max(have)
        bins = np.linspace(lo, hi if hi > lo else lo + 1, 21)
        groups = [[v for v, m in zip(vals, verdicts) if v is not None and m.get(c["id"]) == name]
                  for name in ("holds", "does not hold", "unclear")]
        ax.hist(groups, bins=bins, stacked=True, color=[COLOURS["holds"], COLOURS["does not hold"],
                                                      COLOURS["unclear"]])
        thr = st["threshold"]
        for t in (thr if isinstance(thr, (list, tuple)) else [thr]):
            if isinstance(t, (int, float)):
                ax.axvline(t, color="k", ls="--", lw=1)
        ax.set_xlabel(st["is"] or "statistic", fontsize=6.5)
        ax.set_ylabel("maps", fontsize=7)
    fig.suptitle(f"family {summary['family']}: each claim's statistic over {summary['maps_done']} "
                 "maps (dashed: the rule's threshold)", fontsize=9)
    return save_figure(fig, path)


def _pct(x) -> str:
    return "—" if x is None else f"{100 * x:.0f}%"


def draw(out: Path, summary: dict) -> list[str]:
    """Both figures into DIR; their names relative to DIR."""
    return [p.name for p in (gallery(out / GALLERY, summary), statistics(out / STATISTICS, summary))]
