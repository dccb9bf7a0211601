"""Φ as a 3-D terraced surface (cf. thesis Fig. 9): an option beside the 2-D potential.png.

    python -m apfcli.report.potential3d RUN_DIR...   # RUN_DIR/figures/potential_3d.png

Every cell is a flat square at its value; the z axis is inverted (0 at the bottom) so that
obstacles (Φ = −10) rise like the thesis' render. A 3-D view hides cells behind others,
which is why the run's own potential.png is the 2-D field.
"""
from __future__ import annotations

import numpy as np
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the "3d" projection)

from . import grid as g
from .canvas import heading, new_figure, styled, top_margin


@styled
def fig_potential_3d(world, caption: str = ""):
    """Φ of `world` as terraces over the map, S and G marked."""
    grid = world.grid
    W, H = grid.width, grid.height
    phi = np.asarray(world.phi, float).reshape(H, W)
    # cell edges, each interior edge twice, so each cell is flat with vertical steps
    ex = np.repeat(np.arange(W + 1) + 0.5, 2)[1:-1]
    ey = np.repeat(np.arange(H + 1) + 0.5, 2)[1:-1]
    X, Y = np.meshgrid(ex, ey)
    Z = np.repeat(np.repeat(phi, 2, axis=0), 2, axis=1)
    name, norm = g.field_norm(phi)
    fig = new_figure(7.6, 6.4, left=0.0, right=0.94, bottom=0.02, top=top_margin(6.4))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(X, Y, Z, cmap=g.cmap(name), norm=norm, rstride=1, cstride=1,
                    linewidth=0.25, edgecolor=(0, 0, 0, 0.25), antialiased=False, shade=True)
    ax.set_xlim(0.5, W + 0.5)
    ax.set_ylim(H + 0.5, 0.5)  # row 1 at the back
    lo, hi = float(phi.min()), float(max(phi.max(), 0.0))
    ax.set_zlim(hi + 0.02 * max(hi - lo, 1), lo)  # inverted: obstacles up
    step = 1 if max(W, H) <= 12 else max(1, max(W, H) // 8)
    ax.set_xticks(np.arange(1, W + 1, step))
    ax.set_yticks(np.arange(1, H + 1, step))
    ax.tick_params(labelsize=7)
    ax.set_xlabel("x (column)")
    ax.set_ylabel("y (row)")
    ax.set_zlabel("Φ (axis inverted)")
    ax.view_init(elev=35, azim=-60)
    for (x, y), ch, col in ((grid.start, "S", g.START_COLOUR), (grid.goal, "G", g.GOAL_COLOUR)):
        z = phi[y - 1, x - 1]
        ax.plot([x, x], [y, y], [z, z + 0.2 * lo], color=col, lw=1.5, zorder=10)
        ax.scatter([x], [y], [z], color=col, s=25, depthshade=False, zorder=10)
        ax.text(x, y, z + 0.25 * lo, ch, color=col, fontsize=12, fontweight="bold",
                ha="center", zorder=10)
    heading(fig, "True potential field Φ, 3-D", caption)
    return fig
