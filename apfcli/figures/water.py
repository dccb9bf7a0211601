"""water.png: the water an agent poured to escape local minima, beside its belief (docs/model.md §6.12).

Two panels over the map for the first seed of a run with escape: its final P-table P (what
it believes of the field) and its water W (where it found itself in a local minimum, and how
often); the levels read the filled potential P − W, floored at the obstacle value. The map
figures' layout and colours (apfcli/figures/style.py): obstacles dark, S and G marked, every
free cell carries its value, each panel its labelled colour bar.
"""
from __future__ import annotations

import pathlib

import numpy as np
from matplotlib.colors import Normalize

from ..learn.records import ESCAPE_FIELDS, AgentResult
from . import grid as g
from .canvas import HEAD_IN, heading, new_figure, save_figure
from .style import PRINT_WIDTH_IN, colorbar, colormap, panel_title, styled

NAME = "water.png"


def write_water_figure(figdir: pathlib.Path, world, results: list[AgentResult],
                       title: str = "") -> list[pathlib.Path]:
    """Draw figdir/water.png if the run had escape (else nothing); returns the paths drawn."""
    if not results or results[0].water is None:
        return []
    return [save_figure(water_figure(world, results, title), pathlib.Path(figdir) / NAME)]


@styled
def water_figure(world, results: list[AgentResult], title: str = ""):
    """The figure of `write_water_figure` (first seed; the detections of every seed): the
    map figures' layout and colours (the belief on the field's colour map, the water on
    the water's), each panel with its labelled colour bar."""
    r = results[0]
    grid = world.grid
    W, H = grid.width, grid.height
    pt = np.asarray(r.ptable, float).reshape(H, W)
    water = np.asarray(r.water, float).reshape(H, W)
    left, gap, cbw = 0.6, 1.45, 0.16
    # two panels at most two columns wide (style.PRINT_WIDTH_IN)
    cell = min(g.MAP_IN / W, g.MAP_IN / H, (PRINT_WIDTH_IN - left - gap - 1.25) / (2 * W))
    aw, ah = cell * W, cell * H
    fw, fh = left + 2 * aw + gap + 1.25, 0.55 + ah + HEAD_IN + 0.3
    fig = new_figure(fw, fh)
    _, pt_norm = g.field_norm(pt)
    panels = ((pt, "belief P (final P-table)", colormap("field"), pt_norm, "belief P"),
              (water, "water W (the levels read P − W)", colormap("water"),
               Normalize(vmin=0.0, vmax=max(float(water.max()), 1.0)), "water W"))
    for i, (values, label, cmap, norm, what) in enumerate(panels):
        x0 = left + i * (aw + gap)
        ax = fig.add_axes((x0 / fw, 0.55 / fh, aw / fw, ah / fh))
        cax = fig.add_axes(((x0 + aw + 0.15) / fw, (0.55 + 0.1 * ah) / fh, cbw / fw,
                            0.8 * ah / fh))
        im = ax.imshow(np.where(grid.obstacle, np.nan, values), cmap=cmap, norm=norm,
                       extent=g.extent(grid), interpolation="nearest", origin="upper")
        colorbar(fig, im, what, cax=cax)
        g.obstacles(ax, grid)
        g.start_goal(ax, grid, alpha=0.0)
        g.cell_axes(ax, grid, labels=i == 0)
        if i:
            ax.set_xlabel("x (column)")
        if cell >= VALUE_CELL_IN:  # a cell's value where 7-pt digits fit in it
            _values(ax, grid, values, norm, cmap)
        panel_title(ax, label)
    det = np.array([x.escape[:, ESCAPE_FIELDS.index("detections")].sum() for x in results])
    heading(fig, f"Water flow, seed {r.spec.seed}: {int(det[0])} local-minimum detections",
            (f"{title} · " if title else "") + f"{water.sum():.4g} water left"
            + (f" · all {len(det)} seeds: {int(det.sum())} detections" if len(det) > 1 else ""))
    return fig


VALUE_CELL_IN = 0.36  # the smallest cell (inches) that holds a value such as "-3.25" at 7 pt


def _values(ax, grid, values, norm, cmap) -> None:
    """Each free cell's value, in black or white as its colour needs."""
    H, W = values.shape
    for y in range(H):
        for x in range(W):
            if grid.obstacle[y, x]:
                continue
            v = float(values[y, x])
            rgb = cmap(norm(v))[:3]
            dark = 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2] < 0.5
            ax.text(x + 1, y + 1, f"{v:.3g}" if v else "0", ha="center", va="center",
                    fontsize=7, color="white" if dark else "black", zorder=4)
