"""Figures that several report sections share: learning curves, greedy paths, error bars.

Intervals are drawn as the tables print them (apfcli/report/numbers.py): the mean over
seeds with its 95% t-interval, cut at the values a metric can take — a rate's band never
leaves [0, 1]. Jobs whose runs are identical (e.g. every κ above a map's largest |P_act|,
which never overrides) are drawn once, with all their labels.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..figures import grid as g
from ..figures.canvas import heading, new_figure, save_figure, styled, top_margin
from ..figures.style import PRINT_WIDTH_IN, colormap, family_colours
from ..measure.intervals import MIN_BAND_SEEDS, band
from ..measure.metrics import range_of_config
from ..measure.stats import BLOCK, block_means
from ..world.maps import parse_map
from .jobs import Job
from .numbers import drawn_ci

MAX_PATH_PANELS = 12


def error_bars(m: dict[str, Any]) -> tuple[float, float, float]:
    """(mean, lower error, upper error) for matplotlib, the interval cut at the metric's
    bounds; missing intervals are 0."""
    mean, lo, hi = drawn_ci(m)
    mean = float("nan") if mean is None else float(mean)
    if lo is None or hi is None:
        return mean, 0.0, 0.0
    return mean, max(0.0, mean - lo), max(0.0, hi - mean)


def errorbar(ax, xs, metrics, **kw):
    """Means with their 95% intervals as error bars on `ax`; a metric without an interval
    (fewer than three seeds) has its seeds drawn as small open dots instead."""
    e = [error_bars(m) for m in metrics]
    ys = [v[0] for v in e]
    yerr = np.array([[v[1] for v in e], [v[2] for v in e]])
    eb = ax.errorbar(xs, ys, yerr=yerr, capsize=3, **kw)
    seeds_only = [(x, v) for x, m in zip(xs, metrics) if (m.get("ci95") or [None])[0] is None
                  for v in (m.get("per_seed") or []) if v is not None and len(m["per_seed"]) > 1]
    if "transform" in kw:  # an offset transform (bars dodged sideways) leaves the artists out
        # of the axes' autoscaling: their points and bars count in data coordinates here
        pts = [(x, y + d) for x, y, lo, hi in zip(xs, ys, *yerr) for d in (-lo, 0.0, hi)]
        pts = [(x, y) for x, y in pts + seeds_only if np.isfinite(y)]  # (a missing mean: nan)
        if pts:
            ax.update_datalim(pts)
            ax.autoscale_view()
    if seeds_only:
        ax.plot([p[0] for p in seeds_only], [p[1] for p in seeds_only], ls="none", marker="o",
                ms=3, mfc="none", mec=eb[0].get_color(), mew=0.8, alpha=0.8, zorder=2,
                **({"transform": kw["transform"]} if "transform" in kw else {}))
    return eb


def first_same_run(jobs: Sequence[Job], keys=("reward", "goal")) -> list[int]:
    """For each job, the index of the first job whose episodes (and seeds) are bit for bit
    its own: itself unless an earlier job is the same run (e.g. every κ above a map's
    largest |P_act|); jobs without episodes are their own."""
    first: list[int] = []
    seen: dict[bytes, int] = {}
    for i, j in enumerate(jobs):
        ep = j.episodes()
        key = b"".join(np.ascontiguousarray(ep[k]).tobytes() for k in keys) + \
            repr(j.seeds).encode() if ep and all(k in ep for k in keys) else None
        first.append(seen.setdefault(key, i) if key is not None else i)
    return first


def same_runs(jobs: Sequence[Job], labels: Sequence[str], keys=("reward", "goal")):
    """[(job, label)] with jobs whose episodes are bit for bit the same merged into one
    entry, their labels joined ("κ = 20, 25, 30, 35"); jobs without episodes stay apart."""
    groups: dict[int, list[str]] = {}
    for i, lab in zip(first_same_run(jobs, keys), labels):
        groups.setdefault(i, []).append(lab)
    return [(jobs[i], _join(labs)) for i, labs in groups.items()]


def _join(labels: list[str]) -> str:
    """"κ = 20", "κ = 25" -> "κ = 20, 25 (the same runs)" (and "kappa=20", "kappa=25" ->
    "kappa=20, 25 (the same runs)"); other labels joined by " = "."""
    if len(labels) == 1:
        return labels[0]
    for sep in (" ", "="):
        head = labels[0].rsplit(sep, 1)[0] if sep in labels[0] else ""
        if head and all(sep in lab and lab.rsplit(sep, 1)[0] == head for lab in labels):
            return f"{head}{sep}{', '.join(lab.rsplit(sep, 1)[1] for lab in labels)} (the same runs)"
    return " = ".join(labels) + " (the same runs)"


@styled
def fig_curves(jobs: Sequence[Job], labels: Sequence[str], path: Path, title: str, *,
               family: bool = False) -> Path | None:
    """100-episode block means of reward and goal rate per job: the mean over seeds and its
    95% band (the goal rate's cut at [0, 1]); two panels at PRINT_WIDTH_IN, the key under
    them. `family`: the jobs are an ordered parameter family (κ), drawn in its colours
    (style.family_colours, as every figure draws a family), else one categorical colour each."""
    pairs = list(same_runs(jobs, labels))
    series = [(j.episodes(), lab) for j, lab in pairs]
    if not all(ep and "reward" in ep and "goal" in ep for ep, _ in series):
        return None
    cols = family_colours(len(series)) if family else [None] * len(series)
    key_cols = 3
    key_in = 0.2 * math.ceil(len(series) / key_cols) + 0.1
    w, h = PRINT_WIDTH_IN, 3.4 + key_in
    fig = new_figure(w, h, left=0.95 / w, right=1 - 0.12 / w, bottom=(0.5 + key_in) / h,
                     top=top_margin(h, 0.15), wspace=0.42)
    seeds = sorted({len(ep["reward"]) for ep, _ in series})
    for i, (name, what) in enumerate((("reward", "reward per episode"), ("goal", "goal rate"))):
        ax = fig.add_subplot(1, 2, i + 1)
        for (ep, lab), (j, _), col in zip(series, pairs, cols):
            # a job's reward cannot exceed its optimal episode's return (RANGES)
            bounds = range_of_config(name, {"vmax": j.get("vmax"), "episodes": j.get("episodes"),
                                            "start.random_episodes": j.get("start.random_episodes")},
                                     j.optimal_return())
            b = np.stack([block_means(r) for r in np.asarray(ep[name], float)])
            x = (np.arange(b.shape[1]) + 1) * BLOCK
            m = b.mean(axis=0)
            line, = ax.plot(x, m, marker=".", label=lab, **({"color": col} if col else {}))
            if b.shape[0] >= MIN_BAND_SEEDS:
                _, lo, hi = band(b, bounds)
                ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.15, lw=0)
        ax.set_xlabel(f"episode (end of a {BLOCK}-episode block)", fontsize=8)
        ax.set_ylabel(f"{what},\n{BLOCK}-episode mean", fontsize=8)
        if name == "goal":
            ax.set_ylim(-0.02, 1.02)
        ax.set_title(what, fontsize=9, loc="left")
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=8)
    fig.legend(handles=ax.get_legend_handles_labels()[0], fontsize=7.5, loc="lower left",
               bbox_to_anchor=(0.1 / w, 0.02), ncol=key_cols, frameon=False)
    heading(fig, title, f"mean over {'/'.join(map(str, seeds))} seeds per line"
            + ("; band: 95% t-interval of the mean, a rate's cut at [0, 1]"
               if max(seeds) >= MIN_BAND_SEEDS else "; no band below three seeds"))
    return save_figure(fig, path)


# --------------------------------------------------------------------------- greedy paths

VISITS_TOP = 1.6  # the shade's colour scale ends at 1.6 × the seeds: "all seeds" stays mid-blue


def _path_panel(ax, grid, traces, mark, cols) -> int:
    """One job's greedy paths over the map: how many seeds' paths visit each cell (shade),
    each seed's path through its cells' centres (thin, see-through), collisions (×),
    standstill moves (a ring, where the summary lists them). Returns how many paths reach G."""
    W, H = grid.width, grid.height
    visits = np.zeros((H, W))
    for tr in traces:
        for x, y in {tuple(c) for c in tr.get("cells") or []}:
            visits[y - 1, x - 1] += 1
    shade = np.where(grid.obstacle | (visits == 0), np.nan, visits)
    ax.imshow(shade, cmap=colormap("visits"), vmin=0, vmax=max(len(traces), 1) * VISITS_TOP,
              extent=g.extent(grid), interpolation="nearest", origin="upper", zorder=1)
    g.obstacles(ax, grid)
    g.start_goal(ax, grid, alpha=0.25)
    reached = 0
    for k, tr in enumerate(traces):
        cells = np.array(tr.get("cells") or [], float)
        if len(cells):
            ax.plot(cells[:, 0], cells[:, 1], "-", color=cols[k], lw=1.6, alpha=0.7, zorder=5,
                    solid_capstyle="round", solid_joinstyle="round")
        for c in tr.get("collisions") or []:
            ax.plot(c["cell"][0], c["cell"][1], "x", color="red", ms=6, mew=1.6, zorder=6)
        still = np.array(tr.get("standstills") or [], float).reshape(-1, 2)
        if len(still):  # a move that stays in its cell draws no line
            ax.plot(still[:, 0], still[:, 1], ls="none", marker="o", ms=8, mfc="none",
                    mec=cols[k], mew=1.5, zorder=6, gid="standstills")
        reached += bool(tr.get("reaches_goal"))
    if mark:
        from matplotlib.patches import Rectangle

        ax.add_patch(Rectangle((mark[0] - 0.5, mark[1] - 0.5), 1, 1, fill=False,
                               ec="tab:orange", lw=2, zorder=7))
    return reached


def path_columns(n: int) -> int:
    """Panels a row for n panels: at most three (PRINT_WIDTH_IN), as few empty slots in the
    last row as that allows (four panels are 2 × 2, not 3 + 1)."""
    if n <= 3:
        return max(n, 1)
    return min((3, 2), key=lambda c: (c * math.ceil(n / c) - n, c == 2))


@styled
def fig_paths(jobs: Sequence[Job], labels: Sequence[str], path: Path, title: str,
              mark: Sequence[int] | None = None) -> Path | None:
    """Every seed's final greedy path (summary greedy_trace) over the map, one small panel
    per job, at most PRINT_WIDTH_IN wide: a shade for how many seeds' paths visit a cell
    (keyed), each path see-through in its seed's colour (legend), collisions ×, standstill
    moves ringed, `mark` (a cell) outlined. Jobs that are bit for bit the same runs share one
    panel; no empty slot is drawn as a blank axes."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    merged = same_runs(jobs, labels)
    jobs, labels = [j for j, _ in merged], [lab for _, lab in merged]
    if not jobs or len(jobs) > MAX_PATH_PANELS:
        return None
    grids = []
    for j in jobs:
        rows_map = j.summary.get("world", {}).get("map")
        if not rows_map:
            return None  # a summary without its map: nothing to draw on
        grids.append(parse_map(rows_map))
    n = len(jobs)
    ncol = path_columns(n)
    nrow = math.ceil(n / ncol)
    left, gapx, gapy, bottom, top, right = 0.5, 0.3, 0.55, 0.45, 0.95, 0.15
    side = min(2.9, (PRINT_WIDTH_IN - left - right - (ncol - 1) * gapx) / ncol)
    cell = side / max(max(gr.width, gr.height) for gr in grids)
    pw = cell * max(gr.width for gr in grids)
    ph = cell * max(gr.height for gr in grids)
    seeds = sorted({s for j in jobs for s in j.seeds})
    from ..figures.curves import colours

    pal = dict(zip(seeds, colours(len(seeds))))
    k = max(len(j.seeds) for j in jobs)
    counts = sorted({1, (k + 1) // 2, k}) if k > 4 else list(range(1, k + 1))
    m = colormap("visits")
    handles = [Line2D([], [], color=pal[s], lw=1.6, label=f"seed {s}") for s in seeds]
    handles.append(Line2D([], [], color="red", marker="x", ls="none", mew=1.6, label="collision"))
    if any(tr.get("standstills") for j in jobs for tr in j.summary.get("greedy_trace") or []):
        handles.append(Line2D([], [], color="0.2", marker="o", ls="none", mfc="none", mew=1.5,
                              ms=7, label="standstill (v' = 0)"))
    handles += [Patch(facecolor=m(c / (k * VISITS_TOP)), edgecolor="0.6", lw=0.4,
                      label=f"cell on {c} of {k} paths" if c != k or k == 1 else
                      "cell on both paths" if k == 2 else f"cell on all {k} paths")
                for c in counts]
    spare = nrow * ncol - n  # empty slots of the last row: the key goes there
    key_cols = max(1, int((PRINT_WIDTH_IN - 0.4) // 2.3)) if not spare else 1
    key_rows = math.ceil(len(handles) / key_cols)
    key_in = 0.0 if spare else 0.18 * key_rows + 0.1
    fw = left + ncol * pw + (ncol - 1) * gapx + right
    fh = bottom + key_in + nrow * ph + (nrow - 1) * gapy + top
    fig = new_figure(fw, fh)
    for i, (j, lab, grid) in enumerate(zip(jobs, labels, grids)):
        r, c = divmod(i, ncol)
        w, h = cell * grid.width, cell * grid.height
        ax = fig.add_axes(((left + c * (pw + gapx)) / fw,
                           (bottom + key_in + (nrow - 1 - r) * (ph + gapy) + ph - h) / fh,
                           w / fw, h / fh))
        traces = j.summary.get("greedy_trace") or []
        reached = _path_panel(ax, grid, traces, mark, [pal.get(s, "k") for s in j.seeds])
        g.cell_axes(ax, grid, labels=False)
        ax.tick_params(labelsize=7)
        if i + ncol >= n:  # no panel below this one
            ax.set_xlabel("x (column)", fontsize=8)
        if c == 0:
            ax.set_ylabel("y (row)", fontsize=8)
        ax.set_title(f"{lab}: {reached}/{len(traces)} reach G", fontsize=8.5, loc="left")
    if spare:  # in the last row's first empty slot, at the top of it
        x0 = (left + (ncol - spare) * (pw + gapx)) / fw
        fig.legend(handles=handles, loc="upper left", bbox_to_anchor=(x0, (bottom + ph) / fh),
                   ncol=1, fontsize=7, frameon=False, borderaxespad=0.0)
    else:
        fig.legend(handles=handles, loc="lower center", ncol=key_cols, fontsize=7,
                   frameon=False, bbox_to_anchor=(0.5, 0.0))
    heading(fig, title, "final greedy path of every seed; shade: how many seeds' paths pass "
            "the cell" + ("; orange: the cell the claim names" if mark else ""))
    return save_figure(fig, path)


# --------------------------------------------------------------------------- labels

OFFSETS = ((7, 7), (7, -7), (-7, 7), (-7, -7), (12, 0), (-12, 0), (0, 12), (0, -12),
           (18, 14), (-18, 14), (18, -14), (-18, -14), (26, 0), (-26, 0))


def _hits(box, segs) -> bool:
    """Does any display segment (n, 2, 2) meet the box (Liang–Barsky clipping)?"""
    if len(segs) == 0:
        return False
    p0, d = segs[:, 0], segs[:, 1] - segs[:, 0]
    t0, t1 = np.zeros(len(segs)), np.ones(len(segs))
    with np.errstate(divide="ignore", invalid="ignore"):
        for k, lo, hi in ((0, box.x0, box.x1), (1, box.y0, box.y1)):
            for pk, qk in ((-d[:, k], p0[:, k] - lo), (d[:, k], hi - p0[:, k])):
                par = pk == 0
                out = par & (qk < 0)
                t0 = np.where(out, 2.0, t0)
                r = qk / np.where(par, 1.0, pk)
                t0 = np.where(~par & (pk < 0), np.maximum(t0, r), t0)
                t1 = np.where(~par & (pk > 0), np.minimum(t1, r), t1)
    return bool(np.any(t0 <= t1))


def segment_points(ax, artists) -> np.ndarray:
    """Every segment of `artists` (lines and line collections, e.g. an errorbar's bars and
    caps) in display coordinates, (n, 2, 2): what a label should not cover. A line's
    points count as segments of length 0 (its markers); a line without a line style
    (markers only) has no other segments."""
    out = []
    for a in artists:
        segs = a.get_segments() if hasattr(a, "get_segments") else [a.get_xydata()]
        tr = a.get_transform()
        for seg in segs:
            seg = np.asarray(seg, float)
            if len(seg) == 0:
                continue
            d = tr.transform(seg)
            if len(d) == 1:
                d = np.vstack([d, d])
            # a line drawn without a line style (markers only, e.g. an errorbar's points)
            # has no segments between its points
            markers_only = not hasattr(a, "get_segments") and a.get_linestyle() in ("None", "", " ")
            if not markers_only:
                out.append(np.stack([d[:-1], d[1:]], axis=1))
            if not hasattr(a, "get_segments"):
                out.append(np.stack([d, d], axis=1))
    segs = np.concatenate(out) if out else np.zeros((0, 2, 2))
    return segs[np.isfinite(segs).all(axis=(1, 2))]


def place_labels(ax, labels, avoid) -> list:
    """Annotate each (text, (x, y), colour) of `labels` next to its point at the first
    offset of OFFSETS where the text covers none of `avoid` (display points, e.g.
    segment_points of the error bars), no label placed before, stays inside the axes and
    lies nearer its own point than any other labelled one; failing that, the first offset
    free of `avoid` and labels, then free of labels and nearest its point, then free of
    labels (else the first inside the axes): a label is never cut by the axes' edge.
    Returns the annotations."""
    fig = ax.figure
    r = fig.canvas.get_renderer()
    inside = ax.get_window_extent(r)
    placed, out = [], []
    points = ax.transData.transform(np.array([xy for _, xy, _ in labels], float).reshape(-1, 2))

    def nearest_is_own(box, i) -> bool:
        """Is label i's own point the nearest labelled point to its box (a reader pairs a
        label with the nearest marker)?"""
        dx = np.maximum(np.maximum(box.x0 - points[:, 0], points[:, 0] - box.x1), 0.0)
        dy = np.maximum(np.maximum(box.y0 - points[:, 1], points[:, 1] - box.y1), 0.0)
        d = np.hypot(dx, dy)
        return bool(d[i] <= np.min(np.delete(d, i), initial=np.inf) + 1e-9)

    def annotate(text, xy, colour, dx, dy):
        return ax.annotate(text, xy, textcoords="offset points", xytext=(dx, dy), fontsize=8,
                           color=colour, ha="left" if dx >= 0 else "right",
                           va="bottom" if dy >= 0 else "top", zorder=6, annotation_clip=False,
                           bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none",
                                     alpha=0.75))

    for i, (text, (x, y), colour) in enumerate(labels):
        # by preference: free of bars and labels and nearest its own point; free of bars
        # and labels; free of labels and nearest its point; free of labels; inside
        ranked: list = [None] * 4
        first_inside = None
        for dx, dy in OFFSETS:
            ann = annotate(text, (x, y), colour, dx, dy)
            box = ann.get_window_extent(r)
            ann.remove()
            if not (inside.contains(box.x0, box.y0) and inside.contains(box.x1, box.y1)):
                continue
            first_inside = first_inside or (dx, dy)
            if any(box.overlaps(b) for b in placed):
                continue
            own, free = nearest_is_own(box, i), not _hits(box, avoid)
            rank = 0 if own and free else 1 if free else 2 if own else 3
            ranked[rank] = ranked[rank] or (dx, dy)
            if rank == 0:
                break
        dx, dy = next((o for o in ranked if o), None) or first_inside or OFFSETS[0]
        ann = annotate(text, (x, y), colour, dx, dy)
        placed.append(ann.get_window_extent(r))
        out.append(ann)
    return out
