"""water.png: the water an agent poured to escape local minima, beside its belief (docs/model.md §6.12).

Two panels over the map for the first seed of a run with escape: its final P-table P (what
it believes of the field) and its water W (where it found itself in a local minimum, and how
often); the levels read the filled potential P − W, floored at the obstacle value. Obstacle
cells are hatched, S and G marked, every cell carries its value. Drawn with the object API
on an Agg canvas, like every figure.
"""
from __future__ import annotations

import pathlib

import numpy as np
from matplotlib.colors import Normalize

from ..learn.records import ESCAPE_FIELDS, AgentResult
from .canvas import new_figure, save_figure

NAME = "water.png"


def write_water_figure(figdir: pathlib.Path, world, results: list[AgentResult],
                       title: str = "") -> list[pathlib.Path]:
    """Draw figdir/water.png if the run had escape (else nothing); returns the paths drawn."""
    if not results or results[0].water is None:
        return []
    return [save_figure(water_figure(world, results, title), pathlib.Path(figdir) / NAME)]


def water_figure(world, results: list[AgentResult], title: str = ""):
    """The figure of `write_water_figure` (first seed; the detections of every seed)."""
    r = results[0]
    grid = world.grid
    W, H = grid.width, grid.height
    pt = np.asarray(r.ptable, float).reshape(H, W)
    water = np.asarray(r.water, float).reshape(H, W)
    fig = new_figure(11.0, 5.6, left=0.04, right=0.96, bottom=0.07, top=0.8, wspace=0.2)
    panels = ((pt, "belief P (final P-table)", "viridis",
               Normalize(vmin=min(float(pt.min()), -1e-9), vmax=max(float(pt.max()), 0.0))),
              (water, "water W (the levels read P − W)", "Blues",
               Normalize(vmin=0.0, vmax=max(float(water.max()), 1.0))))
    for i, (values, label, cmap, norm) in enumerate(panels):
        ax = fig.add_subplot(1, 2, i + 1)
        im = ax.imshow(values, cmap=cmap, norm=norm, extent=(0.5, W + 0.5, H + 0.5, 0.5),
                       interpolation="nearest")
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.03)
        _cells(ax, grid, values, norm, dark_low=i == 0)
        ax.set_title(label, fontsize=11)
        ax.set_xticks(range(1, W + 1))
        ax.set_yticks(range(1, H + 1))
        ax.tick_params(labelsize=7)
    det = np.array([x.escape[:, ESCAPE_FIELDS.index("detections")].sum() for x in results])
    head = f"{title} — " if title else ""
    fig.suptitle(f"{head}water flow, seed {r.spec.seed}: {int(det[0])} local-minimum "
                 f"detections, {water.sum():.4g} water left"
                 + (f"\n(all {len(det)} seeds: {int(det.sum())} detections)"
                    if len(det) > 1 else ""), fontsize=12)
    return fig


def _cells(ax, grid, values, norm, dark_low: bool) -> None:
    """Hatch obstacles, write each free cell's value, S and G in their cell's corner."""
    H, W = values.shape
    for y in range(H):
        for x in range(W):
            if grid.obstacle[y, x]:
                ax.add_patch(_hatch(x + 1, y + 1))
                continue
            if (x + 1, y + 1) in (grid.start, grid.goal):
                ax.text(x + 0.62, y + 0.62, "S" if (x + 1, y + 1) == grid.start else "G",
                        ha="left", va="top", fontsize=7, weight="bold", color="red")
            v = float(values[y, x])
            dark = (norm(v) < 0.5) if dark_low else (norm(v) > 0.5)
            ax.text(x + 1, y + 1, f"{v:.3g}" if v else "0", ha="center", va="center",
                    fontsize=6, color="white" if dark else "black")


def _hatch(x: int, y: int):
    from matplotlib.patches import Rectangle

    return Rectangle((x - 0.5, y - 0.5), 1, 1, facecolor="0.6", edgecolor="0.3", hatch="///",
                     linewidth=0.5)
