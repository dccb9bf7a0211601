"""Drawing on the map: cell coordinates, obstacles, S and G, the field's colours.

Every map figure uses the thesis' coordinates (docs/model.md §1.1): x = column 1..W to the
right, y = row 1..H downwards, so cell (x, y) is centred on the integer point (x, y), the
ticks sit on cell centres and the thin grid lines on cell edges. Axes are laid out in
inches so that cells are square and figures of one map have the same size.
"""
from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize, TwoSlopeNorm
from matplotlib.patches import Rectangle
from matplotlib.patheffects import withStroke

from .canvas import HEAD_IN, new_figure
from .style import CMAPS, GOAL_COLOUR, PRINT_WIDTH_IN, START_COLOUR  # noqa: F401 — one palette

OBSTACLE_RGBA = (0.16, 0.17, 0.2, 1.0)
MAP_IN = 4.6  # the longer side of one map panel, inches


def _layout(grid, panels: int, colorbar: bool):
    """(cell, left, gap, right) inches of a map figure's horizontal layout: panels of at
    most MAP_IN a side, together at most PRINT_WIDTH_IN wide (two panels of 4.6 inches
    made an 11.4-inch figure, its text 5 pt when printed two columns wide)."""
    left, gap, right = 0.6, 0.45, 1.15 if colorbar else 0.25
    room = (PRINT_WIDTH_IN - left - right - (panels - 1) * gap) / (panels * grid.width)
    return min(MAP_IN / grid.width, MAP_IN / grid.height, room), left, gap, right


def grid_width_in(grid, *, panels: int = 1, colorbar: bool = False) -> float:
    """The width in inches of grid_figure(grid, panels=..., colorbar=...)."""
    cell, left, gap, right = _layout(grid, panels, colorbar)
    return left + panels * cell * grid.width + (panels - 1) * gap + right


def grid_figure(grid, *, panels: int = 1, colorbar: bool = False, below: float = 0.0,
                panel_title: bool = False):
    """(fig, [ax per panel], cax or None): map panels side by side with square cells, room
    for tick labels and the heading, an optional shared colour bar on the right and
    `below` inches under the panels (a legend)."""
    W, H = grid.width, grid.height
    cell, left, gap, right = _layout(grid, panels, colorbar)
    aw, ah = cell * W, cell * H
    bottom = 0.5 + below
    top = HEAD_IN + (0.3 if panel_title else 0.05)
    fw = left + panels * aw + (panels - 1) * gap + right
    fh = bottom + ah + top
    fig = new_figure(fw, fh)
    axes = [fig.add_axes(((left + i * (aw + gap)) / fw, bottom / fh, aw / fw, ah / fh))
            for i in range(panels)]
    cax = None
    if colorbar:
        x0 = left + panels * aw + (panels - 1) * gap + 0.2
        cax = fig.add_axes((x0 / fw, (bottom + 0.1 * ah) / fh, 0.16 / fw, 0.8 * ah / fh))
    return fig, axes, cax


def grid_frame(name: str, grid, **kw):
    """grid_figure(grid, **kw) as a frame (apfcli/figures/frames.py): built once per figure
    kind, map size and layout, then reused."""
    from .frames import frame

    def build():
        fig, axes, cax = grid_figure(grid, **kw)
        return fig, axes + ([cax] if cax is not None else [])

    fig, axes = frame((name, grid.width, grid.height, tuple(sorted(kw.items()))), build)
    if kw.get("colorbar"):
        return fig, axes[:-1], axes[-1]
    return fig, axes, None


def cell_axes(ax, grid, *, labels: bool = True) -> None:
    """Cell-centred axes: limits on the outer cell edges, ticks on cell centres (every cell
    up to 15 cells a side, else every 5th from 1), cell edges as thin lines."""
    W, H = grid.width, grid.height
    ax.set_xlim(0.5, W + 0.5)
    ax.set_ylim(H + 0.5, 0.5)  # y down: row 1 at the top
    ax.set_aspect("equal")
    step = 1 if max(W, H) <= 15 else 5
    ax.set_xticks(np.arange(1, W + 1, step))
    ax.set_yticks(np.arange(1, H + 1, step))
    ax.tick_params(labelsize=8 if max(W, H) <= 15 else 7, length=0, pad=3)
    xs, ys = np.arange(1.5, W), np.arange(1.5, H)
    segs = [((x, 0.5), (x, H + 0.5)) for x in xs] + [((0.5, y), (W + 0.5, y)) for y in ys]
    ax.add_collection(LineCollection(segs, colors="0.6", linewidths=0.4, alpha=0.7, zorder=2))
    if labels:
        ax.set_xlabel("x (column)", fontsize=9)
        ax.set_ylabel("y (row)", fontsize=9)


def extent(grid) -> tuple[float, float, float, float]:
    """imshow's extent for one pixel per cell in cell coordinates."""
    return (0.5, grid.width + 0.5, grid.height + 0.5, 0.5)


def obstacles(ax, grid, mask=None, rgba=OBSTACLE_RGBA, zorder: float = 3) -> None:
    """The obstacle cells (or the cells of `mask`) as one opaque image layer: one artist,
    whatever their number."""
    img = np.zeros(grid.obstacle.shape + (4,))
    img[grid.obstacle if mask is None else mask] = rgba
    ax.imshow(img, extent=extent(grid), interpolation="nearest", origin="upper", zorder=zorder)


def start_goal(ax, grid, *, alpha: float = 0.3, letters: bool = True) -> None:
    """S and G: their cells tinted, the letter in the cell's top-left corner so that a path
    through the cell's centre stays visible."""
    for (x, y), ch, col in ((grid.start, "S", START_COLOUR), (grid.goal, "G", GOAL_COLOUR)):
        ax.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, facecolor=col, edgecolor=col,
                               alpha=alpha, lw=1.2, zorder=2.5))
        if letters:  # outlined in white: readable on the tint, a shade or a path
            ax.text(x - 0.42, y - 0.42, ch, ha="left", va="top", fontsize=8, fontweight="bold",
                    color=_darker(col), zorder=8, gid=f"letter {ch}",
                    path_effects=[withStroke(linewidth=2.2, foreground="white")])


def _darker(colour, f: float = 0.6):
    """The colour with its RGB scaled by f (a letter darker than its cell's tint)."""
    from matplotlib.colors import to_rgb

    return tuple(c * f for c in to_rgb(colour))


def field_norm(values) -> tuple[str, Normalize]:
    """Colour map and norm of a field (Φ, a P-table, a belief; CMAPS["field"], magma) from
    the obstacle value (dark) to 0 (light); with positive values (a goal attraction) the
    diverging CMAPS["field_signed"] centred on 0."""
    lo = min(float(np.min(values)), -1e-9)
    hi = float(np.max(values))
    if hi > 0:
        return CMAPS["field_signed"], TwoSlopeNorm(vmin=lo, vcenter=0.0, vmax=hi)
    return CMAPS["field"], Normalize(vmin=lo, vmax=0.0)


def cmap(name: str):
    """A registered colour map by name."""
    from matplotlib import colormaps

    return colormaps[name]
