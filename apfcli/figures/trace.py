"""trace.png: every seed's final greedy path from S (docs/model.md §7.5; thesis Fig. 8.2).

Paths are drawn in cell coordinates through the centres of the cells the agent passes (S,
then every cell a sub-step reached), exactly the cells of the run's summarised greedy
trace; seeds are told apart by colour and width (the first seed widest, underneath), never
by shifting a path off its cells. A collision is a red cross inside the last cell reached,
on the side of the cell that was hit, its kind and speed written in the seed's legend entry
(not on the grid, where a label at a wall would cover the path). A marker sits where each
move ends and an arrowhead halfway along it gives its direction. The
optimal episode from S (docs/model.md §11) is the dashed reference; the true field Φ is
the background in its colour map of every figure (style.CMAPS["field"]), faded so that the
paths stand out, with its colour bar.
"""
from __future__ import annotations

import numpy as np
from matplotlib.colors import to_rgb

from ..world.kinematics import N_ACTIONS
from ..world.tables import NO_COLLISION, OBSTACLE, WALL
from . import grid as g
from .canvas import heading
from .curves import colours, seed_label
from .registry import FigureData, run_figure

INSET = 0.3  # a collision's cross sits this far from the cell centre towards what was hit
NESTED_SEEDS = 8  # up to this many seeds, nested widths; beyond, one thin line each
FIELD_ALPHA = 0.45  # Φ under the paths: its own colour map, faded


def trace_moves(world, trace):
    """Per move of a greedy trace: (cells from the move's start cell on, collision or None,
    whether it reached G). A collision is (kind, speed |v'|, the cross's point inside the
    last cell reached, the unit step (dx, dy) towards the cell that was hit)."""
    kin = world.kin
    moves = []
    for s, a in trace:
        s, a = int(s), int(a)
        x, y, vx, vy = world.decode(s)
        cells = [(x, y)] + list(world.path(s, a))
        sa = s * N_ACTIONS + a
        kind = int(world.collision[sa])
        coll = None
        if kind != NO_COLLISION:
            k = int(kin.vel_index(vx, vy))
            i = len(cells) - 1  # sub-steps reached; the next planned one hit
            dx, dy = kin.offset[k, a, min(i, kin.vmax - 1)]
            lx, ly = cells[-1]
            ux, uy = int(np.clip(x + int(dx) - lx, -1, 1)), int(np.clip(y + int(dy) - ly, -1, 1))
            coll = (kind, float(world.speed[sa]), (lx + INSET * ux, ly + INSET * uy), (ux, uy))
        moves.append((cells, coll, bool(world.goal[sa])))
    return moves


STILL_MARKER = "o"  # a ring around the cell where a move stayed put


def standstills(moves) -> list[tuple[int, int]]:
    """The cells where a move of the trace stayed put: no sub-step planned (v' = (0, 0),
    docs/model.md §2) and no collision, so that its path is its start cell alone."""
    return [cells[0] for cells, coll, _ in moves if len(cells) == 1 and coll is None]


def path_cells(moves) -> list[tuple[int, int]]:
    """The cells a trace passes, S first (a move starts where the last one ended)."""
    line: list[tuple[int, int]] = []
    for cells, _, _ in moves:
        line.extend(cells if not line else cells[1:])
    return line


def _optimal(d: FigureData):
    """The optimal episode from S as (cells, return, moves), or None."""
    y = d.yardsticks()
    if y is None:
        return None
    from ..world.optimal import best_episode

    r = d.results[0]
    ep = best_episode(d.world, r.spec.gamma, r.max_steps)
    return path_cells(trace_moves(d.world, ep.trace)), ep.ret, ep.moves


KEY_PT = 7.5  # the key's font size (points)
KEY_SPACING = 0.5  # between entries, in font sizes (legend.labelspacing)
CHAR_IN = 0.62 * KEY_PT / 72  # a generous mean glyph width of the key's font (inches)
HANDLE_IN = 0.5  # a key entry's line sample and the gaps around it (inches)


def key_layout(labels: list[str], width_in: float) -> tuple[list[str], int, float]:
    """(labels wrapped to fit, columns, inches the key takes under the axes) for a key
    `width_in` inches wide at the bottom of the canvas: two columns while every entry fits
    half the width on one line, else one column with long entries (a seed's collision
    list) wrapped at the width — never wider than the canvas."""
    import textwrap

    def chars(cols: int) -> int:
        return max(20, int(((width_in - 0.3) / cols - HANDLE_IN) / CHAR_IN))

    ncol = 2 if len(labels) > 3 and all(len(t) <= chars(2) for t in labels) else 1
    wrapped = ["\n".join(textwrap.wrap(t, chars(ncol), subsequent_indent="  ",
                                        break_on_hyphens=False)) or t for t in labels]
    lines = [t.count("\n") + 1 for t in wrapped]
    rows = [max(lines[c * -(-len(lines) // ncol) + r]
                for c in range(ncol) if c * -(-len(lines) // ncol) + r < len(lines))
            for r in range(-(-len(lines) // ncol))]
    line_in = 1.25 * KEY_PT / 72
    below = 0.1 + sum(n * line_in + KEY_SPACING * KEY_PT / 72 for n in rows)
    return wrapped, ncol, below


def _collisions_text(colls, speeds: bool) -> str:
    """`0 collisions`, `1 collision (wall 3.16)`: a seed's collisions for its legend entry
    (written there, not on the grid, where a label at a wall would cover the path)."""
    n = len(colls)
    text = f"{n} collision{'' if n == 1 else 's'}"
    if n and speeds:
        tag = lambda kind: "obstacle" if kind == OBSTACLE else "wall" if kind == WALL else "?"  # noqa: E731
        text += " (" + ", ".join(f"{tag(kind)} {speed:.2f}" for kind, speed, _, _ in colls) + ")"
    return text


def _directions(ax, moves, colour, zorder: float) -> None:
    """An arrowhead halfway along every move that changes cell (on its path through the
    cells), pointing the way it went: one quiver artist for the whole path, darker than the
    path so that it shows on a wide line too."""
    pts, dirs = [], []
    for cells, _, _ in moves:
        c = np.array(cells, float)
        seg = np.diff(c, axis=0)
        length = np.hypot(seg[:, 0], seg[:, 1])
        if not len(c) > 1 or length.sum() == 0:
            continue
        cum = np.r_[0.0, np.cumsum(length)]
        half = cum[-1] / 2
        j = int(np.searchsorted(cum, half, side="right") - 1)
        j = min(j, len(seg) - 1)
        while length[j] == 0:
            j -= 1
        t = (half - cum[j]) / length[j]
        pts.append(c[j] + t * seg[j])
        dirs.append(seg[j] / length[j])
    if not pts:
        return
    p, u = np.array(pts), np.array(dirs)
    rgb = np.asarray(to_rgb(colour)) * 0.55
    # the arrow's length (0.3 cells) is about its head's: a head without a shaft
    ax.quiver(p[:, 0], p[:, 1], u[:, 0], u[:, 1], angles="xy", scale_units="xy",
              scale=1 / 0.3, pivot="mid", color=rgb, units="inches", width=0.02,
              headwidth=4.5, headlength=5, headaxislength=4.5, minlength=0, zorder=zorder,
              edgecolor="white", linewidth=0.5, gid="directions")


@run_figure("trace.png", order=60, cost=1.5)
def fig_trace(d: FigureData, max_labels: int = 12):
    """trace.png: every seed's greedy path, its collisions (speeds written when there are at
    most `max_labels`), the optimal episode, over Φ."""
    world, res, k = d.world, d.results, d.k
    grid = world.grid
    W, H = grid.width, grid.height
    per_seed = [trace_moves(world, r.trace) for r in res]
    n_coll = sum(m[1] is not None for moves in per_seed for m in moves)
    label_speeds = n_coll <= max_labels
    opt = _optimal(d)
    nested = k <= NESTED_SEEDS
    labels = ([f"optimal episode: {opt[2]} moves, return {opt[1]:.4g}"]
              if opt is not None and len(opt[0]) > 1 else [])
    if nested:
        for r, moves in zip(res, per_seed):
            reached = bool(moves) and moves[-1][2]
            colls = [m[1] for m in moves if m[1] is not None]
            n_still = len(standstills(moves))
            labels.append(f"{seed_label(r)}: {len(moves)} moves, "
                          f"{'goal' if reached else 'no goal'}, "
                          + _collisions_text(colls, label_speeds)
                          + (f", {n_still} standstill{'s' if n_still != 1 else ''}"
                             if n_still else ""))
    else:
        labels.append(f"{k} seeds' greedy paths")
    if n_coll:
        labels.append("collision (its kind and speed |v'| in cells per move: in the seed's "
                      "entry)" if label_speeds else f"collision ({n_coll}: too many to list speeds)")
    stills = [standstills(moves) for moves in per_seed]
    if any(stills):
        labels.append("standstill: a move with v' = (0, 0), the agent stays in its cell")
    labels, ncol, below = key_layout(labels, g.grid_width_in(grid, colorbar=True))
    fig, (ax,), cax = g.grid_frame("trace", grid, colorbar=True, below=below)
    phi = np.asarray(world.phi, float).reshape(H, W)
    name, norm = g.field_norm(phi)
    im = ax.imshow(np.where(grid.obstacle, np.nan, phi), cmap=g.cmap(name), norm=norm,
                   alpha=FIELD_ALPHA, extent=g.extent(grid), interpolation="nearest",
                   origin="upper", zorder=1)
    g.obstacles(ax, grid)
    g.start_goal(ax, grid)
    g.cell_axes(ax, grid)
    handles = []
    texts = iter(labels)
    if opt is not None and len(opt[0]) > 1:
        xy = np.array(opt[0], float)
        h, = ax.plot(xy[:, 0], xy[:, 1], color="k", lw=1.1, ls=(0, (4, 3)), zorder=7,
                     label=next(texts))
        handles.append(h)
    cols = colours(k) if nested else ["#1f5fa8"] * k
    for i, (r, c, moves) in enumerate(zip(res, cols, per_seed)):
        lw = 1.8 + 1.6 * (k - 1 - i) if nested else 1.2
        xy = np.array(path_cells(moves) or [grid.start], float)
        # a marker where each move ends (not at every sub-step's cell): one per move
        ends = list(np.cumsum([0] + [len(m[0]) - 1 for m in moves]))
        h, = ax.plot(xy[:, 0], xy[:, 1], color=c, lw=lw, alpha=0.95 if nested else 0.35,
                     zorder=5 + i / max(k, 1), solid_capstyle="round", solid_joinstyle="round",
                     marker="o", ms=3.2, mfc="white", mec=c, mew=0.8, markevery=ends,
                     gid=f"path seed {r.spec.seed}")
        if nested or i == 0:
            h.set_label(next(texts))
            handles.append(h)
        if nested:
            _directions(ax, moves, c, zorder=5.5 + i / max(k, 1))
    crosses = [(coll, c) for moves, c in zip(per_seed, cols) for _, coll, _ in moves
               if coll is not None]
    if crosses:
        p = np.array([cr[2] for cr, _ in crosses], float)
        h, = ax.plot(p[:, 0], p[:, 1], ls="none", marker="X", ms=10, mfc="red", mec="white",
                     mew=1.0, zorder=9, label=next(texts))
        handles.append(h)
    if any(stills):  # a move that stays put draws no line: a ring of the seed's colour
        for c, cells in zip(cols, stills):
            if cells:
                p = np.array(cells, float)
                ax.plot(p[:, 0], p[:, 1], ls="none", marker=STILL_MARKER, ms=11, mfc="none",
                        mec=c, mew=1.8, zorder=8.5, gid="standstills")
        key, = ax.plot([], [], ls="none", marker=STILL_MARKER, ms=9, mfc="none", mec="0.2",
                       mew=1.6, label=next(texts))
        handles.append(key)
    cb = fig.colorbar(im, cax=cax)
    cb.set_label("true field Φ (background)", fontsize=9)
    cb.ax.tick_params(labelsize=8)
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.0), fontsize=KEY_PT,
               ncol=ncol, frameon=False, labelspacing=KEY_SPACING, borderaxespad=0.3)
    heading(fig, "Greedy path of the final policy from S", d.caption)
    return fig
