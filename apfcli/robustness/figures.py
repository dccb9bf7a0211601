"""A study's figures: a gallery of maps coloured by verdicts, and per claim a forest plot of its
effect across maps."""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.patches import Patch

from ..figures.canvas import new_figure, save_figure

COLOURS = {"holds": "#2e8b57", "does not hold": "#c0392b", "unclear": "#b0b0b0", "not run": "#ffffff"}
CELL = {".": (1.0, 1.0, 1.0), "#": (0.15, 0.15, 0.15), "S": (0.2, 0.4, 0.9), "G": (0.95, 0.7, 0.1)}
GALLERY, FOREST = "gallery.png", "forest.png"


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


def forest(path: Path, summary: dict) -> Path:
    """Per claim, a forest plot: every map's effect with its interval (where the rule gives
    one), the maps sorted by effect and coloured by verdict, the threshold as a dashed line;
    the title gives the decided counts, the sign test across maps and the class."""
    claims = summary["claims"]
    cols = min(3, max(1, len(claims)))
    rows = max(1, math.ceil(len(claims) / cols))
    height = 2.6 * rows + 0.5
    fig = new_figure(4.2 * cols, height, left=0.07, right=0.98, top=1 - 0.75 / height,
                     bottom=0.55 / height, wspace=0.3, hspace=0.8)
    verdicts = [m["verdicts"] for m in summary["maps"]]
    for k, c in enumerate(claims):
        ax = fig.add_subplot(rows, cols, k + 1)
        e = c["effect"]
        a = e["across_maps"]
        n = c["counts"]
        ax.set_title(f"{c['id']}\n{n['holds']}/{n['does not hold']}/{n['unclear']} maps, sign test "
                     f"p {_p(a['p_beyond'])}: {c['class']}", fontsize=7)
        ax.tick_params(labelsize=6.5)
        pts = [(v, ci, t, m.get(c["id"], "not run"))
               for v, ci, t, m in zip(e["per_map"], e["per_map_ci"], e["per_map_threshold"], verdicts)
               if v is not None]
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
                        label=verdict)
        thr = e["threshold"]
        if thr is not None:
            ax.axhline(thr, color="k", ls="--", lw=1)
        else:  # a threshold of its own on each map
            ax.plot(xs, [p[2] for p in pts], color="k", ls="--", lw=0.8)
        ax.set_xlabel("maps, sorted by effect", fontsize=6.5)
        ax.set_ylabel(f"effect ({e['direction']} the dashed line)", fontsize=6)
    legend = [Patch(color=COLOURS[v], label="undecided" if v == "unclear" else v)
              for v in ("holds", "does not hold", "unclear")]
    fig.legend(handles=legend, loc="lower right", ncol=3, fontsize=7, frameon=False)
    fig.suptitle(f"family {summary['family']}: each claim's effect on {summary['maps_done']} maps "
                 "(bars: the map's 95% interval; dashed: the rule's threshold)", fontsize=9)
    return save_figure(fig, path)


def _p(p) -> str:
    return "—" if p is None else ("< 0.0001" if p < 1e-4 else f"{p:.2g}")


def _pct(x) -> str:
    return "—" if x is None else f"{100 * x:.0f}%"


def draw(out: Path, summary: dict) -> list[str]:
    """Both figures into DIR; their names relative to DIR."""
    return [p.name for p in (gallery(out / GALLERY, summary), forest(out / FOREST, summary))]
