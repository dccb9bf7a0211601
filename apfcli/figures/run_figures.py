"""The figures of one run (docs/model.md §8): learning curves, convergence, P-table, trace, map, Φ.

`write_figures(outdir, world, results)` draws the eight PNGs of `outdir/figures/`:

  reward.png       per-episode reward (thin) and its 100-episode rolling mean (bold)
  goal.png         100-episode rolling goal rate, with the goal episodes as ticks below
  collisions.png   obstacle / wall hits and collision speeds, 100-episode rolling means
  convergence.png  d1(Q_k, Q_k+1) against the episode of the later evaluation (Eq. 6), and
                   d(Q_k, Q*) = mean |Q_k - Q*| over the free states (dashed, right axis)
  ptable.png       the final P-table of the first seed over the map (Fig. 8.1)
  trace.png        the greedy path of every seed's final policy, collision speeds (Fig. 8.2)
  map.png          the map (obstacles, cluster ids, S, G) over the true field Φ
  potential.png    Φ as a 3-D surface (Fig. 9)

Conventions: x = column 1..W to the right, y = row 1..H downwards (row 1 at the top), as
in the thesis (docs/model.md §1). A rolling mean is plotted from the first full window on
(episode 100 for a 100-episode window; a run shorter than the window uses one window of
all its episodes). With several seeds, the across-seed curve is the mean of the per-seed
rolling means and the band its 95% t-interval.

Figures are built with matplotlib's object API (`matplotlib.figure.Figure` on an Agg
canvas), never through pyplot: nothing is registered globally, no backend is switched
for the importing process, no window can open, and a figure is freed once it is saved.
Every file is written to a temporary name in `figures/` and renamed into place.
"""
from __future__ import annotations

import pathlib
from typing import Callable, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the "3d" projection)

from ..learn.records import AgentResult
from ..learn.records import F as _F
from ..measure.stats import t975
from ..world.kinematics import N_ACTIONS
from ..world.tables import NO_COLLISION, OBSTACLE, WALL
from . import FIGURES
from .canvas import new_figure as _figure
from .canvas import save_figure as _save

WINDOW = 100


# --------------------------------------------------------------------------- entry point

def write_figures(outdir: pathlib.Path, world, results: list[AgentResult], title: str = "",
                  eval_every: int = 100) -> list[pathlib.Path]:
    """Write the eight figures of docs/model.md §8 into outdir/figures/ and return their paths.

    `results` are the seeds of one configuration (the P-table figure shows the first);
    `title` is prefixed to every figure's title; `eval_every` places the d1 values
    (the k-th value, from 0, compares the evaluations at episodes (k+1)·e and (k+2)·e).
    """
    if not results:
        raise ValueError("write_figures: no results to plot")
    figdir = pathlib.Path(outdir) / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    drawers: dict[str, Callable[[], Figure]] = {
        "reward.png": lambda: fig_reward(results, title),
        "goal.png": lambda: fig_goal(results, title),
        "collisions.png": lambda: fig_collisions(results, title),
        "convergence.png": lambda: fig_convergence(results, title, eval_every),
        "ptable.png": lambda: fig_ptable(world, results[0], title),
        "trace.png": lambda: fig_trace(world, results, title),
        "map.png": lambda: fig_map(world, title),
        "potential.png": lambda: fig_potential(world, title),
    }
    paths = []
    for name in FIGURES:
        fig = drawers[name]()
        paths.append(_save(fig, figdir / name))
    return paths


def _title(title: str, what: str, sep: str = " — ") -> str:
    return f"{title}{sep}{what}" if title else what


# --------------------------------------------------------------------------- series helpers

def rolling_mean(x: np.ndarray, window: int = WINDOW) -> tuple[np.ndarray, np.ndarray]:
    """Trailing mean over `window` episodes, from the first full window on.

    Returns (episode numbers 1-based, means). A series shorter than the window gives one
    value (the mean of all of it) at its last episode; an empty series gives nothing.
    """
    x = np.asarray(x, float)
    n = len(x)
    if n == 0:
        return np.zeros(0), np.zeros(0)
    w = min(window, n)
    c = np.concatenate([[0.0], np.cumsum(x)])
    return np.arange(w, n + 1), (c[w:] - c[:-w]) / w


def _seed_curves(results, column: str, window: int = WINDOW):
    """Per seed (episodes, rolling mean) of one record column."""
    return [rolling_mean(r.records[:, _F[column]], window) for r in results]


def _mean_band(curves):
    """Across-seed mean and 95% t half-width over the episodes all seeds share."""
    n = min(len(y) for _, y in curves)
    ys = np.stack([y[:n] for _, y in curves])
    x = curves[0][0][:n]
    k = ys.shape[0]
    mean = ys.mean(0)
    if k < 2:
        return x, mean, np.zeros_like(mean)
    t = t975(k - 1)
    half = t * ys.std(0, ddof=1) / np.sqrt(k)
    return x, mean, half


def _cmap(name: str):
    from matplotlib import colormaps
    return colormaps[name]


def _colours(n: int):
    cmap = _cmap("tab10" if n <= 10 else "viridis")
    return [cmap(i if n <= 10 else i / max(n - 1, 1)) for i in range(n)]


def _seed_label(r: AgentResult) -> str:
    return f"seed {r.spec.seed}"


MAX_LEGEND_SEEDS = 6


def _curve_label(results, i: int, text: str | None = None):
    """A seed's legend entry; beyond MAX_LEGEND_SEEDS seeds one entry stands for all."""
    k = len(results)
    if k > MAX_LEGEND_SEEDS:
        return f"{k} seeds, one colour each" if i == 0 else None
    return text if text is not None else _seed_label(results[i])


def _dot(x):
    """A marker for a curve of one point (a run shorter than the window), else none."""
    return "o" if len(x) == 1 else None


def _episode_axis(ax, results):
    n = max(len(r.records) for r in results)
    ax.set_xlim(0, max(n, 1) + 1)
    ax.set_xlabel("episode")
    ax.grid(True, alpha=0.3)


# --------------------------------------------------------------------------- learning curves

def fig_reward(results: Sequence[AgentResult], title: str = "") -> Figure:
    """reward.png: reward per episode and its 100-episode rolling mean, per seed and across seeds."""
    fig = _figure(8, 4.5, left=0.1, right=0.97, bottom=0.11, top=0.92)
    ax = fig.add_subplot()
    cols = _colours(len(results))
    many = len(results) > 1
    raw_alpha = 0.35 if not many else max(0.08, 0.3 / len(results))
    for r, c in zip(results, cols):
        y = r.records[:, _F["reward"]]
        ax.plot(np.arange(1, len(y) + 1), y, color=c, lw=0.5, alpha=raw_alpha,
                label=None if many else "per episode")
    curves = _seed_curves(results, "reward")
    w = min(WINDOW, min(len(r.records) for r in results))
    for i, (r, c, (x, y)) in enumerate(zip(results, cols, curves)):
        ax.plot(x, y, color=c, marker=_dot(x), lw=1.4 if many else 2.2,
                label=_curve_label(results, i, f"{_seed_label(r)} ({w}-ep. mean)") if many
                else f"{w}-episode mean")
    if many:
        x, m, h = _mean_band(curves)
        ax.fill_between(x, m - h, m + h, color="k", alpha=0.15, lw=0)
        ax.plot(x, m, color="k", marker=_dot(x), lw=2.4, label=f"mean of {len(results)} seeds (± 95% CI)")
    _episode_axis(ax, results)
    ax.set_ylabel("reward per episode")
    ax.set_title(_title(title, "Reward"))
    ax.legend(loc="lower right", fontsize=8, ncol=1)
    return fig


def fig_goal(results: Sequence[AgentResult], title: str = "") -> Figure:
    """goal.png: the 100-episode rolling goal rate, with the goal episodes as ticks."""
    fig = _figure(8, 4.8, left=0.09, right=0.97, bottom=0.1, top=0.93, hspace=0.28)
    k = len(results)
    axes = fig.subplots(2, 1, sharex=True,
                        gridspec_kw={"height_ratios": [5, max(0.6, min(2.0, 0.35 * k))]})
    ax, rug = axes
    cols = _colours(k)
    curves = _seed_curves(results, "goal")
    w = min(WINDOW, min(len(r.records) for r in results))
    for i, (r, c, (x, y)) in enumerate(zip(results, cols, curves)):
        ax.plot(x, y, color=c, marker=_dot(x), lw=1.4 if k > 1 else 2.2,
                label=_curve_label(results, i) if k > 1 else f"{w}-episode goal rate")
    if k > 1:
        x, m, h = _mean_band(curves)
        ax.fill_between(x, np.clip(m - h, 0, 1), np.clip(m + h, 0, 1), color="k", alpha=0.15,
                        lw=0)
        ax.plot(x, m, color="k", marker=_dot(x), lw=2.4, label=f"mean of {k} seeds (± 95% CI)")
    ax.set_ylim(-0.03, 1.03)
    ax.set_ylabel(f"goal rate ({w}-episode mean)")
    ax.grid(True, alpha=0.3)
    ax.set_title(_title(title, "Goal reached"))
    ax.legend(loc="lower right", fontsize=8, ncol=1)
    # one row of ticks per seed: the episodes that reached the goal
    for i, (r, c) in enumerate(zip(results, cols)):
        ep = np.flatnonzero(r.records[:, _F["goal"]] > 0.5) + 1
        rug.vlines(ep, i + 0.1, i + 0.9, color=c, lw=0.4, alpha=0.7)
    rug.set_ylim(0, k)
    rug.set_yticks(np.arange(k) + 0.5)
    rug.set_yticklabels([str(r.spec.seed) for r in results], fontsize=7 if k > 3 else 8)
    rug.set_ylabel("seed" if k > 1 else "", fontsize=8)
    rug.invert_yaxis()
    rug.tick_params(axis="y", length=0)
    rug.set_title("episodes that reached the goal", fontsize=8, loc="left")
    _episode_axis(rug, results)
    rug.grid(False)
    return fig


def fig_collisions(results: Sequence[AgentResult], title: str = "") -> Figure:
    """collisions.png: obstacle and wall hits per episode and their speeds, rolling means."""
    fig = _figure(10, 6.5, left=0.07, right=0.98, bottom=0.08, top=0.9, hspace=0.22,
                  wspace=0.2)
    axes = fig.subplots(2, 2, sharex=True)
    panels = (("obstacle_hits", "obstacle hits per episode", axes[0, 0]),
              ("obstacle_speed", "obstacle-collision speed |v'| (episode mean, 0 without one)",
               axes[0, 1]),
              ("wall_hits", "wall hits per episode", axes[1, 0]),
              ("wall_speed", "wall-collision speed |v'| (episode mean, 0 without one)",
               axes[1, 1]))
    k = len(results)
    cols = _colours(k)
    w = min(WINDOW, min(len(r.records) for r in results))
    for column, label, ax in panels:
        curves = _seed_curves(results, column)
        for i, (r, c, (x, y)) in enumerate(zip(results, cols, curves)):
            ax.plot(x, y, color=c, marker=_dot(x), lw=0.9 if k > 1 else 1.8, alpha=0.6 if k > 1 else 1.0,
                    label=_curve_label(results, i))
        if k > 1:
            x, m, h = _mean_band(curves)
            ax.fill_between(x, np.maximum(m - h, 0), m + h, color="k", alpha=0.15, lw=0)
            ax.plot(x, m, color="k", marker=_dot(x), lw=2.0, label=f"mean of {k} seeds (± 95% CI)")
        ax.set_title(label, fontsize=10)
        ax.set_ylabel(f"{w}-episode mean", fontsize=9)
        ax.set_ylim(bottom=0)
        _episode_axis(ax, results)
        if column in ("obstacle_hits", "obstacle_speed"):
            ax.set_xlabel("")
    if k > 1:
        axes[0, 0].legend(fontsize=7, ncol=1, loc="upper right")
    fig.suptitle(_title(title, "Collisions"), fontsize=11)
    return fig


def fig_convergence(results: Sequence[AgentResult], title: str = "",
                    eval_every: int = 100) -> Figure:
    """convergence.png: d1 between consecutive evaluations (Eq. 6) and d(Q, Q*)."""
    dq = [np.asarray(getattr(r, "d_qstar", ()), float) for r in results]
    fig = _figure(8, 4.5, left=0.11, right=0.87 if any(len(d) for d in dq) else 0.97,
                  bottom=0.11, top=0.92)
    ax = fig.add_subplot()
    k = len(results)
    cols = _colours(k)
    vals = [np.asarray(r.d1, float) for r in results]
    drawn = False
    for i, (r, c, d) in enumerate(zip(results, cols, vals)):
        if len(d) == 0:
            continue
        x = (np.arange(len(d)) + 2) * eval_every
        ax.plot(x, d, color=c, lw=1.2 if k > 1 else 1.8, marker="o", ms=3 if k > 1 else 4,
                alpha=0.7 if k > 1 else 1.0, label=_curve_label(results, i))
        drawn = True
    if k > 1 and drawn:
        n = min(len(d) for d in vals)
        if n:
            m = np.mean([d[:n] for d in vals], 0)
            ax.plot((np.arange(n) + 2) * eval_every, m, color="k", lw=2.2,
                    label=f"mean of {k} seeds")
        ax.legend(fontsize=8, ncol=1)
    allv = np.concatenate(vals) if vals else np.zeros(0)
    allv = allv[np.isfinite(allv)]
    if len(allv) and (allv > 0).all():
        ax.set_yscale("log")
    if not drawn:
        ax.text(0.5, 0.5, "no d1 values (fewer than two evaluation episodes)",
                transform=ax.transAxes, ha="center", va="center")
    ax.set_xlabel(f"episode (ε = 0 evaluation every {eval_every} episodes)")
    ax.set_ylabel(r"$d_1(Q_k, Q_{k+1})$ = mean $|Q_k - Q_{k+1}|$")
    ax.grid(True, which="both", alpha=0.3)
    what = "Convergence of Q (Eq. 6)"
    if any(len(d) for d in dq):  # the exact yardstick: d(Q_k, Q*) at every evaluation (dashed)
        what += " and its distance to Q* (dashed)"
        ax2 = ax.twinx()
        for c, d in zip(cols, dq):
            if len(d):
                ax2.plot((np.arange(len(d)) + 1) * eval_every, d, color=c, lw=1.0, ls="--",
                         alpha=0.6 if k > 1 else 1.0)
        n = min(len(d) for d in dq)
        if n:
            m = np.mean([d[:n] for d in dq], 0)
            ax2.plot((np.arange(n) + 1) * eval_every, m, color="0.25", lw=2.0, ls="--",
                     label=r"$d(Q_k, Q^*)$" + (f", mean of {k} seeds" if k > 1 else ""))
            h1, l1 = ax.get_legend_handles_labels()
            h2, l2 = ax2.get_legend_handles_labels()
            if ax.get_legend() is not None:
                ax.get_legend().remove()
            ax2.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper right")  # one legend, on top
        alld = np.concatenate(dq)
        alld = alld[np.isfinite(alld)]
        if len(alld) and (alld > 0).all() and alld.max() > 10 * alld.min():
            ax2.set_yscale("log")
        ax2.set_ylabel(r"$d(Q_k, Q^*)$ = mean $|Q_k - Q^*|$ over free states")
    ax.set_title(_title(title, what))
    return fig


# --------------------------------------------------------------------------- maps

def _grid_axes(ax, grid, *, ticks=True):
    """Cell-centred axes: x = column 1..W, y = row 1..H with row 1 at the top."""
    W, H = grid.width, grid.height
    ax.set_xlim(0.5, W + 0.5)
    ax.set_ylim(H + 0.5, 0.5)  # y down (row 1 at the top)
    ax.set_aspect("equal")
    if ticks:
        ax.set_xticks(np.arange(1, W + 1))
        ax.set_yticks(np.arange(1, H + 1))
        fs = 8 if max(W, H) <= 15 else 6
        ax.tick_params(labelsize=fs, length=0)
        if max(W, H) > 25:
            ax.set_xticks(np.arange(1, W + 1, 5))
            ax.set_yticks(np.arange(1, H + 1, 5))
    edges_x, edges_y = np.arange(0.5, W + 1), np.arange(0.5, H + 1)
    ax.vlines(edges_x, 0.5, H + 0.5, colors="0.55", lw=0.5, alpha=0.6, zorder=2)
    ax.hlines(edges_y, 0.5, W + 0.5, colors="0.55", lw=0.5, alpha=0.6, zorder=2)
    ax.set_xlabel("x (column)")
    ax.set_ylabel("y (row)")


def _grid_figure(grid, *, colorbar: bool, below: float = 0.0, title_lines: int = 1):
    """(fig, ax, cax) with the map axes laid out in inches: square cells, room for tick
    labels, the title, an optional colourbar on the right and `below` inches under it."""
    W, H = grid.width, grid.height
    cell = min(5.2 / W, 5.2 / H)
    aw, ah = cell * W, cell * H
    left, right = 0.75, (1.35 if colorbar else 0.35)
    bottom, top = 0.6 + below, 0.15 + 0.22 * title_lines
    fw, fh = left + aw + right, bottom + ah + top
    fig = _figure(fw, fh)
    ax = fig.add_axes((left / fw, bottom / fh, aw / fw, ah / fh))
    cax = fig.add_axes(((left + aw + 0.25) / fw, (bottom + 0.1 * ah) / fh, 0.2 / fw,
                        0.8 * ah / fh)) if colorbar else None
    return fig, ax, cax


def _extent(grid):
    return (0.5, grid.width + 0.5, grid.height + 0.5, 0.5)


def _hatch_obstacles(ax, grid, *, face="none", edge="k", alpha=1.0, hatch="///"):
    for y0, x0 in np.argwhere(grid.obstacle):
        ax.add_patch(Rectangle((x0 + 0.5, y0 + 0.5), 1, 1, facecolor=face, edgecolor=edge,
                               hatch=hatch, lw=0.0, alpha=alpha, zorder=3))


def _label_sg(ax, grid, fs=11, corner=False):
    """S and G on their cells; `corner` puts them small in the cell's top-left corner so
    that a path through the cell stays visible."""
    d = -0.28 if corner else 0.0
    for (x, y), ch, col in ((grid.start, "S", "tab:blue"), (grid.goal, "G", "tab:green")):
        ax.text(x + d, y + d, ch, ha="center", va="center", fontsize=8 if corner else fs,
                fontweight="bold",
                color="white", zorder=6,
                bbox=dict(boxstyle="round,pad=0.2", fc=col, ec="white", lw=0.8))


def _annotate_values(ax, grid, values, cmap, norm, skip=()):
    """Write each cell's value in it (small grids only)."""
    W, H = grid.width, grid.height
    if W * H > 400:
        return
    fs = 7 if max(W, H) <= 12 else 5
    for y in range(1, H + 1):
        for x in range(1, W + 1):
            if (x, y) in skip:
                continue
            v = values[y - 1, x - 1]
            if v == 0:
                continue
            r, g, b, _ = cmap(norm(v))
            dark = 0.299 * r + 0.587 * g + 0.114 * b < 0.5
            ax.text(x, y, f"{v:.3g}",
                    ha="center", va="center", fontsize=fs,
                    color="white" if dark else "black", zorder=4)


def _field_cmap_norm(values):
    """Colour map and norm of a field: magma from the obstacle value (dark) to 0 (light);
    with positive values (a goal attraction) a diverging map centred on 0."""
    from matplotlib.colors import Normalize, TwoSlopeNorm
    lo = min(float(np.min(values)), -1e-9)
    hi = float(np.max(values))
    if hi > 0:
        return "PuOr", TwoSlopeNorm(vmin=lo, vcenter=0.0, vmax=hi)
    return "magma", Normalize(vmin=lo, vmax=0.0)


def fig_ptable(world, result: AgentResult, title: str = "") -> Figure:
    """ptable.png: the final P-table belief over the map (thesis Fig. 8.1)."""
    grid = world.grid
    W, H = grid.width, grid.height
    pt = np.asarray(result.ptable, float).reshape(H, W)
    cmap, norm = _field_cmap_norm(np.concatenate([pt.ravel(), world.phi]))
    cmap = _cmap(cmap)
    fig, ax, cax = _grid_figure(grid, colorbar=True, title_lines=3 if title else 2)
    im = ax.imshow(pt, cmap=cmap, norm=norm, extent=_extent(grid), interpolation="nearest",
                   origin="upper", zorder=1)
    _hatch_obstacles(ax, grid, edge="0.75")
    _annotate_values(ax, grid, pt, cmap, norm, skip=(grid.start, grid.goal))
    _label_sg(ax, grid)
    _grid_axes(ax, grid)
    cb = fig.colorbar(im, cax=cax)
    cb.set_label("P-table value (believed potential)")
    undisc = int(np.sum(grid.obstacle & (pt > world.phi.reshape(H, W))))
    sub = f"seed {result.spec.seed}; obstacle cells hatched"
    if undisc:
        sub += f"; {undisc} not (fully) sensed"
    ax.set_title(_title(title, "Final P-table", "\n") + f"\n({sub})", fontsize=11)
    return fig


def _trace_segments(world, trace):
    """Per move: polyline of cell centres (start cell first), collision (kind, speed, the
    point where it happened) or None, and whether the move reached the goal."""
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
            bx, by = x + int(dx), y + int(dy)
            lx, ly = cells[-1]
            # the point on the boundary between the last cell reached and the one hit
            px, py = lx + 0.5 * np.clip(bx - lx, -1, 1), ly + 0.5 * np.clip(by - ly, -1, 1)
            coll = (kind, float(world.speed[sa]), (px, py),
                     (int(np.clip(bx - lx, -1, 1)), int(np.clip(by - ly, -1, 1))))
        moves.append((cells, coll, bool(world.goal[sa])))
    return moves


def fig_trace(world, results: Sequence[AgentResult], title: str = "",
              max_labels: int = 12) -> Figure:
    """Every seed's greedy path: a line through every cell a move passes (sub-steps as
    small dots, the cell where a move ends as a ring), collisions as red crosses on the
    boundary between the last cell reached and the cell hit, labelled with |v'| and
    the kind when there are at most `max_labels` of them."""
    grid = world.grid
    W, H = grid.width, grid.height
    k = len(results)
    per_seed = [_trace_segments(world, r.trace) for r in results]
    n_coll = sum(m[1] is not None for moves in per_seed for m in moves)
    label_speeds = n_coll <= max_labels
    ncol = 1 if k < 3 else 2
    rows = -(-(k + (n_coll > 0)) // ncol)
    fig, ax, _ = _grid_figure(grid, colorbar=False, below=0.18 * rows - 0.02,
                              title_lines=2 if title else 1)
    # light Φ as background so the fields the path avoids are visible
    phi = np.asarray(world.phi, float).reshape(H, W)
    ax.imshow(phi, cmap="Greys_r", norm=_field_cmap_norm(phi)[1], extent=_extent(grid),
              interpolation="nearest", origin="upper", alpha=0.35, zorder=1)
    _hatch_obstacles(ax, grid, face="0.25", edge="0.6")
    cols = _colours(k)
    offs = np.linspace(-0.18, 0.18, k) if k > 1 else np.zeros(1)
    for r, c, off, moves in zip(results, cols, offs, per_seed):
        reached = bool(moves) and moves[-1][2]
        ncoll = sum(m[1] is not None for m in moves)
        line, sub, ends, crosses = [], [], [], []
        for cells, coll, _ in moves:
            line.extend(cells if not line else cells[1:])  # a move starts where one ended
            sub.extend(cells[1:-1])
            ends.append(cells[-1])
            if coll is not None:
                crosses.append(coll)
        label = (f"{_seed_label(r)}: {len(moves)} moves, {'goal' if reached else 'no goal'}, "
                 f"{ncoll} collision{'' if ncoll == 1 else 's'}")
        xy = np.array(line, float).reshape(-1, 2) + off
        ax.plot(xy[:, 0], xy[:, 1], color=c, lw=2.0, alpha=0.9, zorder=5,
                solid_capstyle="round", solid_joinstyle="round", label=label)
        if sub:
            p = np.array(sub, float) + off
            ax.plot(p[:, 0], p[:, 1], ls="none", marker=".", ms=4, color=c, zorder=5)
        if ends:
            p = np.array(ends, float) + off
            ax.plot(p[:, 0], p[:, 1], ls="none", marker="o", ms=5, mfc=c, mec="white",
                    mew=0.7, zorder=6)
        if crosses:
            p = np.array([cr[2] for cr in crosses], float) + off
            ax.plot(p[:, 0], p[:, 1], ls="none", marker="X", ms=11, mfc="red", mec="white",
                    mew=1.0, zorder=7, clip_on=False)
        if not label_speeds:
            continue
        for kind, speed, (px, py), (dx, dy) in crosses:
            tag = "obstacle" if kind == OBSTACLE else "wall" if kind == WALL else "?"
            # the label goes back into the grid, away from what was hit (screen y is up)
            ox, oy = -9.0 * dx, 9.0 * dy
            if dx == 0:
                ox = 9.0
            ax.annotate(f"{speed:.2f} ({tag})", (px + off, py + off), xytext=(ox, oy),
                        textcoords="offset points", fontsize=8, color="darkred",
                        ha="left" if ox > 0 else "right" if ox < 0 else "center",
                        va="bottom" if oy > 0 else "top" if oy < 0 else "center",
                        fontweight="bold", zorder=8,
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
    _label_sg(ax, grid, corner=True)
    _grid_axes(ax, grid)
    if n_coll:
        ax.plot([], [], ls="none", marker="X", ms=9, mfc="red", mec="white",
                label="collision, speed |v'|" if label_speeds
                else f"collision ({n_coll}: too many to write their speeds)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.07), fontsize=8, ncol=ncol,
              frameon=False)
    ax.set_title(_title(title, "Greedy trace of the final policy from S", "\n"), fontsize=11)
    return fig


def fig_map(world, title: str = "") -> Figure:
    """map.png: the map, its clusters, S and G over the true field Φ."""
    grid = world.grid
    W, H = grid.width, grid.height
    phi = np.asarray(world.phi, float).reshape(H, W)
    cmap, norm = _field_cmap_norm(phi)
    fig, ax, cax = _grid_figure(grid, colorbar=True, title_lines=2 if title else 1)
    im = ax.imshow(phi, cmap=cmap, norm=norm, extent=_extent(grid), interpolation="nearest",
                   origin="upper", zorder=1)
    for y0, x0 in np.argwhere(grid.obstacle):
        ax.add_patch(Rectangle((x0 + 0.5, y0 + 0.5), 1, 1, facecolor="0.15", edgecolor="0.7",
                               hatch="///", lw=0.0, zorder=3))
        if W * H <= 900:
            ax.text(x0 + 1, y0 + 1, str(int(grid.labels[y0, x0])), ha="center", va="center",
                    fontsize=9 if max(W, H) <= 15 else 6, fontweight="bold", color="white",
                    zorder=4, bbox=dict(boxstyle="circle,pad=0.1", fc="0.15", ec="none"))
    _label_sg(ax, grid)
    _grid_axes(ax, grid)
    cb = fig.colorbar(im, cax=cax)
    cb.set_label("true field Φ")
    ax.set_title(_title(title, f"Map and true field Φ ({grid.n_clusters} obstacle clusters, "
                               "ids on their cells)", "\n"), fontsize=11)
    return fig


def fig_potential(world, title: str = "") -> Figure:
    """Φ as terraces: every cell a flat square at its value, as in Fig. 9. The z axis is
    inverted (0 at the bottom) so that obstacles (Φ = −10) rise like the thesis' render."""
    grid = world.grid
    W, H = grid.width, grid.height
    phi = np.asarray(world.phi, float).reshape(H, W)
    # cell edges, each interior edge twice, so each cell is flat with vertical steps
    ex = np.repeat(np.arange(W + 1) + 0.5, 2)[1:-1]  # 0.5,1.5,1.5,2.5,...,W+0.5
    ey = np.repeat(np.arange(H + 1) + 0.5, 2)[1:-1]
    X, Y = np.meshgrid(ex, ey)
    Z = np.repeat(np.repeat(phi, 2, axis=0), 2, axis=1)
    cmap, norm = _field_cmap_norm(phi)
    fig = _figure(7.6, 6.2, left=0.0, right=0.94, bottom=0.02, top=0.9 if title else 0.94)
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(X, Y, Z, cmap=cmap, norm=norm, rstride=1, cstride=1, linewidth=0.25,
                    edgecolor=(0, 0, 0, 0.25), antialiased=False, shade=True)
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
    gx, gy = grid.goal
    sx, sy = grid.start
    for (x, y), ch, col in (((sx, sy), "S", "tab:blue"), ((gx, gy), "G", "tab:green")):
        z = phi[y - 1, x - 1]
        ax.plot([x, x], [y, y], [z, z + 0.2 * lo], color=col, lw=1.5, zorder=10)
        ax.scatter([x], [y], [z], color=col, s=25, depthshade=False, zorder=10)
        ax.text(x, y, z + 0.25 * lo, ch, color=col, fontsize=12, fontweight="bold",
                ha="center", zorder=10)
    fig.suptitle(_title(title, "True potential field Φ", "\n"), fontsize=11, y=0.985,
                 va="top")
    return fig
