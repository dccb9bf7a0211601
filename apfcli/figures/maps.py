"""The map figures of a run (docs/model.md §1, §4, §8): the map, the true field, the belief.

Each says one thing: `map.png` the layout (obstacle clusters, S, G), `potential.png` the true
field Φ with the push it gives (P_act), `ptable.png` what the agent learned of the field
(its final P-table beside Φ, on one colour scale). The first two depend on the map alone
(`map_only`): a sweep draws them once per map.
"""
from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection

from ..agent.belief import p_act
from . import grid as g
from .canvas import heading
from .registry import FigureData, run_figure


@run_figure("map.png", order=70, map_only=True, cost=0.7)
def fig_map(d: FigureData):
    """map.png: the map: obstacle cells by cluster (its id on it), S and G."""
    grid = d.world.grid
    fig, (ax,), _ = g.grid_figure(grid)
    n = grid.n_clusters
    pal = g.cmap("tab10" if n <= 10 else "viridis")
    img = np.ones(grid.obstacle.shape + (4,))
    for j in range(n):
        img[grid.obstacle & (grid.labels == j)] = pal(j % 10 if n <= 10 else j / max(n - 1, 1))
    ax.imshow(img, extent=g.extent(grid), interpolation="nearest", origin="upper", zorder=1)
    g.start_goal(ax, grid, alpha=0.45)
    g.cell_axes(ax, grid)
    if n <= 40:
        for j in range(n):
            ys, xs = np.nonzero(grid.obstacle & (grid.labels == j))
            # the id on the cluster's cell nearest its centroid (the centroid itself may lie
            # off the cluster, between its cells or outside an L)
            i = int(np.argmin((xs - xs.mean()) ** 2 + (ys - ys.mean()) ** 2))
            ax.text(xs[i] + 1, ys[i] + 1, str(j), ha="center", va="center", fontsize=8,
                    fontweight="bold", color="white", zorder=4)
    (sx, sy), (gx, gy) = grid.start, grid.goal
    heading(fig, "Map", f"{d.map_caption} · {grid.width} × {grid.height} cells · {n} obstacle "
            f"cluster{'s' if n != 1 else ''} · S ({sx}, {sy}) → G ({gx}, {gy})")
    return fig


def _quiver(ax, grid, field_: np.ndarray, outside: str):
    """P_act of `field_` (docs/model.md §4.2) as arrows on the free cells where it is not
    zero; returns the largest |P_act| over the free cells."""
    W, H = grid.width, grid.height
    pa = p_act(field_.reshape(1, -1), W, H, outside)[0].reshape(H, W, 2)
    norm = np.hypot(pa[..., 0], pa[..., 1])
    show = ~grid.obstacle & (norm > 1e-9)
    biggest = float(norm[~grid.obstacle].max()) if (~grid.obstacle).any() else 0.0
    if show.any():
        ys, xs = np.nonzero(show)
        # y grows downwards on the map and on the axes alike (inverted axis): angles="xy"
        # draws the data vector as it is
        ax.quiver(xs + 1, ys + 1, pa[ys, xs, 0], pa[ys, xs, 1], angles="xy", scale_units="xy",
                  scale=max(biggest, 1e-9) / 0.45, width=0.006, color="#1f77b4", zorder=5,
                  pivot="middle")
    return biggest


@run_figure("potential.png", order=80, map_only=True, cost=1.0)
def fig_potential(d: FigureData):
    """potential.png: Φ as a heat map over the map, with P_act (the field's push, the
    direction of the potential action) as arrows; S, G, obstacles."""
    grid = d.world.grid
    W, H = grid.width, grid.height
    phi = np.asarray(d.world.phi, float).reshape(H, W)
    name, norm = g.field_norm(phi)
    fig, (ax,), cax = g.grid_figure(grid, colorbar=True)
    im = ax.imshow(np.where(grid.obstacle, np.nan, phi), cmap=g.cmap(name), norm=norm,
                   extent=g.extent(grid), interpolation="nearest", origin="upper", zorder=1)
    g.obstacles(ax, grid)
    g.start_goal(ax, grid, alpha=0.0)
    g.cell_axes(ax, grid)
    biggest = _quiver(ax, grid, d.world.phi, d.outside)
    cb = fig.colorbar(im, cax=cax)
    cb.set_label("true field Φ (obstacles: dark cells)", fontsize=9)
    cb.ax.tick_params(labelsize=8)
    heading(fig, "True potential field Φ", f"{d.map_caption} · arrows: P_act of Φ, pointing "
            f"away from the obstacles (the longest: |P_act| = {biggest:.4g})")
    return fig


@run_figure("ptable.png", order=50, cost=1.8)
def fig_ptable(d: FigureData):
    """ptable.png: the true field Φ beside the first seed's final P-table (thesis Fig. 8.1),
    one colour scale; cells where the belief is not Φ are outlined."""
    grid = d.world.grid
    W, H = grid.width, grid.height
    r = d.results[0]
    phi = np.asarray(d.world.phi, float).reshape(H, W)
    pt = np.asarray(r.ptable, float).reshape(H, W)
    name, norm = g.field_norm(np.concatenate([pt.ravel(), phi.ravel()]))
    fig, (a0, a1), cax = g.grid_frame("ptable", grid, panels=2, colorbar=True,
                                      panel_title=True)
    differs = ~np.isclose(pt, phi)
    known = grid.obstacle & ~differs  # a discovered obstacle cell holds exactly Φ's value
    for ax, values, mask, title in ((a0, phi, grid.obstacle, "true field Φ"),
                                    (a1, pt, known, f"belief of seed {r.spec.seed} at the end")):
        im = ax.imshow(np.where(mask, np.nan, values), cmap=g.cmap(name), norm=norm,
                       extent=g.extent(grid), interpolation="nearest", origin="upper", zorder=1)
        g.obstacles(ax, grid, mask)
        g.start_goal(ax, grid, alpha=0.0)
        g.cell_axes(ax, grid, labels=ax is a0)
        ax.set_title(title, fontsize=9, loc="left")
    a1.set_xlabel("x (column)", fontsize=9)  # both panels' columns (the rows are a0's)
    if differs.any():
        ys, xs = np.nonzero(differs)
        boxes = [[(x + 0.55, y + 0.55), (x + 1.45, y + 0.55), (x + 1.45, y + 1.45),
                  (x + 0.55, y + 1.45), (x + 0.55, y + 0.55)] for y, x in zip(ys, xs)]
        a1.add_collection(LineCollection(boxes, colors="#00b3b3", linewidths=1.2, zorder=6))
    cb = fig.colorbar(im, cax=cax)
    cb.set_label("potential (same scale in both panels)", fontsize=9)
    cb.ax.tick_params(labelsize=8)
    undisc = int((grid.obstacle & differs).sum())
    nd = int(differs.sum())
    heading(fig, "Learned belief against the true field",
            f"{d.caption} · " + (f"outlined: the {nd} cell{'s' if nd != 1 else ''} where seed "
                                 f"{r.spec.seed}'s belief is not Φ" if nd else
                                 f"seed {r.spec.seed}'s belief is Φ on every cell")
            + (f", {undisc} of {int(grid.obstacle.sum())} obstacle cells undiscovered"
               if undisc else ", every obstacle discovered"))
    return fig
