"""The learning curves of a run (docs/model.md §7, §8): reward, goal, collisions, convergence.

A rolling mean is plotted from the first full window on (episode 100 for a 100-episode
window; a run shorter than the window gives one point, the mean of all its episodes). With
several seeds the across-seed curve is the mean of the per-seed curves; from three seeds on
its band is the 95% t-interval of that mean cut at the values the series can take (a rate
in [0, 1], a speed in [0, vmax·√2], a count ≥ 0: the one rule of apfcli/measure/intervals.py).
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from matplotlib.ticker import FuncFormatter, MaxNLocator, NullLocator

from ..learn.records import COLUMN as _COLUMN
from ..learn.records import AgentResult
from ..measure.intervals import MIN_BAND_SEEDS, band
from ..measure.metrics import metric_range
from .canvas import HEAD_IN, heading, new_figure, top_margin
from .frames import frame
from .registry import FigureData, run_figure
from .style import CAPTION_COLOUR, CAPTION_SIZE, LEGEND_ROW_IN, OUTPUT, PRINT_WIDTH_IN, legend_above

WINDOW = 100
STRIP_SUBROWS = 10  # image rows per seed in goal.png's strip: 8 drawn, one blank above and below
MAX_LEGEND_SEEDS = 6
SPEED_UNIT = "cells per move"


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


def rolling_ratio(num: np.ndarray, den: np.ndarray, window: int = WINDOW):
    """Rolling Σnum / Σden over `window` episodes (nan where Σden = 0): e.g. the mean speed
    of the collisions of the last 100 episodes, however many there were."""
    x, n = rolling_mean(num, window)
    _, d = rolling_mean(den, window)
    with np.errstate(invalid="ignore", divide="ignore"):
        return x, np.where(d > 0, n / np.where(d > 0, d, 1.0), np.nan)


def window_of(results: Sequence[AgentResult]) -> int:
    """The rolling window actually used: WINDOW, or the whole run if it is shorter."""
    return min(WINDOW, min(len(r.records) for r in results))


def seed_curves(results, column: str, window: int = WINDOW):
    """Per seed (episodes, rolling mean) of one record column."""
    return [rolling_mean(r.records[:, _COLUMN[column]], window) for r in results]


def mean_band(curves, lo: float | None = None, hi: float | None = None):
    """Across-seed mean and its 95% t-interval over the episodes all seeds share, cut at
    [lo, hi] (the values the series can take); nan points of a seed are left out, and the
    band is nan where fewer than three seeds have a value (measure.intervals.band)."""
    n = min(len(y) for _, y in curves)
    ys = np.stack([y[:n] for _, y in curves])
    mean, a, b = band(ys, (lo, hi))
    return curves[0][0][:n], mean, a, b


def colours(n: int):
    """One colour per seed: tab10 up to 10 seeds, else viridis."""
    from .grid import cmap

    m = cmap("tab10" if n <= 10 else "viridis")
    return [m(i if n <= 10 else i / max(n - 1, 1)) for i in range(n)]


def seed_label(r: AgentResult) -> str:
    """A seed's name in a legend."""
    return f"seed {r.spec.seed}"


def curve_label(results, i: int):
    """A seed's legend entry; beyond MAX_LEGEND_SEEDS seeds one entry stands for all."""
    k = len(results)
    if k > MAX_LEGEND_SEEDS:
        return f"{k} seeds, one colour each" if i == 0 else None
    return seed_label(results[i])


def _dot(x):
    """A marker for a curve of one point (a run shorter than the window), else none."""
    return "o" if len(x) == 1 else None


def episode_axis(ax, results, label: bool = True):
    """The episode axis: 0 to the last episode, light grid, a few ticks on both axes (each
    tick is several artists: the main cost of drawing an axes)."""
    n = max(len(r.records) for r in results)
    ax.set_xlim(0, max(n, 1) + 1)
    if label:
        ax.set_xlabel("episode", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.tick_params(labelsize=8)
    ax.xaxis.set_major_locator(MaxNLocator(6))
    if ax.get_yscale() == "linear":
        ax.yaxis.set_major_locator(MaxNLocator(5))


def log_axis(ax, values, axis: str = "y", lim=None, cover_ends: bool = False) -> None:
    """A log axis (y, or x with axis="x") labelled as plain numbers (no mathtext) with at
    least three labelled ticks inside its limits (`lim`, else the data's range and a
    little): decades when it spans three or more, else 1-2-5 steps (or every integer,
    half or quarter multiple) of each decade, so a range within one decade is readable.
    `cover_ends`: finer
    steps also until the smallest and largest value have a labelled tick beyond them (at
    most 12 ticks), so that no point lies outside the labelled range."""
    from matplotlib.ticker import FixedLocator

    v = np.asarray(values, float)
    lo, hi = (float(v.min()) / 1.15, float(v.max()) * 1.15) if lim is None else map(float, lim)
    getattr(ax, f"set_{axis}scale")("log")
    getattr(ax, f"set_{axis}lim")(lo, hi)
    decades = np.arange(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)
    sets = [[t for t in (m * 10.0 ** d for d in decades for m in subs) if lo <= t <= hi]
            for subs in ((1.0,), (1.0, 2.0, 5.0), tuple(range(1, 10)),
                         tuple(np.arange(1.0, 10.0, 0.5)), tuple(np.arange(1.0, 10.0, 0.25)))]
    enough = [t for t in sets if len(t) >= 3] or sets[-1:]
    covering = [t for t in enough if len(t) <= 12 and t[0] <= v.min() and t[-1] >= v.max()]
    ticks = (covering or enough)[0] if cover_ends else enough[0]
    a = getattr(ax, f"{axis}axis")
    a.set_major_locator(FixedLocator(ticks))
    a.set_minor_locator(NullLocator())
    a.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))


def _seeds_and_mean(ax, results, curves, *, lo=None, hi=None, mean_label=None):
    """Each seed's curve (thin when there are several) and, with several, their mean (black)
    with its clipped 95% band, both only where every seed has a value."""
    k = len(results)
    for i, (c, (x, y)) in enumerate(zip(colours(k), curves)):
        ax.plot(x, y, color=c, marker=_dot(x), lw=0.9 if k > 1 else 1.8,
                alpha=0.6 if k > 1 else 1.0, label=curve_label(results, i) if k > 1 else None)
    if k > 1:
        x, m, a, b = mean_band(curves, lo, hi)
        # the mean of k seeds only where every seed has a value (a speed is nan in a window
        # without a collision): elsewhere it would be one seed's value labelled as k's
        n = len(x)
        every = np.all(np.stack([np.isfinite(y[:n]) for _, y in curves]), 0)
        m, a, b = (np.where(every, v, np.nan) for v in (m, a, b))
        if k >= MIN_BAND_SEEDS:
            ax.fill_between(x, a, b, color="k", alpha=0.15, lw=0)
        ax.plot(x, m, color="k", marker=_dot(x), lw=2.0,
                label=mean_label or f"mean of {k} seeds" + (" (95% CI)" if k >= MIN_BAND_SEEDS
                                                             else ""))


def reward_range(d: FigureData):
    """The values an episode's reward can take (measure.metrics.RANGES): at most the optimal
    episode's return from S when every episode starts on S, else unbounded."""
    y = d.yardsticks()
    return metric_range("reward", d.world.kin.vmax,
                        optimal=None if y is None else y["optimal_return"],
                        random_starts=d.random_episodes > 0)


# --------------------------------------------------------------------------- figures

def _axes(fig, rows: int = 1, cols: int = 1, **kw):
    """A frame's build: the figure and its grid of axes (flat, row by row)."""
    axes = fig.subplots(rows, cols, squeeze=False, **kw)
    return fig, list(axes.ravel())


@run_figure("reward.png", order=10, cost=0.9)
def fig_reward(d: FigureData):
    """reward.png: reward per episode (thin) and its rolling mean, per seed and across seeds."""
    res = d.results
    fig, (ax,) = frame(("reward",), lambda: _axes(new_figure(
        PRINT_WIDTH_IN, 4.4, left=0.75 / PRINT_WIDTH_IN, right=0.98, bottom=0.12,
        top=top_margin(4.4, LEGEND_ROW_IN))))
    k, w = d.k, window_of(res)
    raw_alpha = 0.35 if k == 1 else max(0.08, 0.3 / k)
    for r, c in zip(res, colours(k)):
        y = r.records[:, _COLUMN["reward"]]
        ax.plot(np.arange(1, len(y) + 1), y, color=c, lw=0.5, alpha=raw_alpha,
                label="per episode" if k == 1 else None)
    curves = seed_curves(res, "reward")
    if k == 1:
        x, y = curves[0]
        ax.plot(x, y, color=colours(1)[0], marker=_dot(x), lw=2.2, label=f"{w}-episode mean")
    else:
        _seeds_and_mean(ax, res, curves, hi=reward_range(d)[1])
    episode_axis(ax, res)
    ax.set_ylabel("reward per episode", fontsize=9)
    legend_above(ax)
    heading(fig, "Reward per episode", d.caption + f" · bold: {w}-episode rolling mean")
    return fig


@run_figure("goal.png", order=20, cost=0.9)
def fig_goal(d: FigureData):
    """goal.png: the rolling goal rate, and a strip of the episodes that reached the goal."""
    res, k = d.results, d.k
    h = 4.8
    ratio = max(0.6, min(2.0, 0.35 * k))
    fig, (ax, strip) = frame(("goal", ratio), lambda: _axes(new_figure(
        PRINT_WIDTH_IN, h, left=0.75 / PRINT_WIDTH_IN, right=0.98, bottom=0.1,
        top=top_margin(h, LEGEND_ROW_IN), hspace=0.3), 2, 1,
        sharex=True, gridspec_kw={"height_ratios": [5, ratio]}))
    w = window_of(res)
    curves = seed_curves(res, "goal")
    if k == 1:
        x, y = curves[0]
        ax.plot(x, y, color=colours(1)[0], marker=_dot(x), lw=2.2)
    else:
        _seeds_and_mean(ax, res, curves, lo=0.0, hi=1.0)
        legend_above(ax)
    ax.set_ylim(-0.03, 1.03)
    ax.set_ylabel(f"goal rate ({w}-episode mean)", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.tick_params(labelsize=8, labelbottom=False)
    # one image row per seed with a blank gap between rows; the episodes binned to at most
    # one column per output pixel (each bin's colour as strong as its share of goals), so
    # that the image is drawn pixel for pixel: no resampling blurs rows into each other or
    # turns a run of goals into moiré
    n = max(len(r.records) for r in res)
    px = strip.get_position().width * fig.get_figwidth() * OUTPUT.dpi * n / (n + 1)
    bins = max(1, min(n, int(px)))
    edges = np.linspace(0, n, bins + 1).round().astype(int)
    sub = STRIP_SUBROWS
    img = np.zeros((k * sub, bins, 4))
    for i, (r, c) in enumerate(zip(res, colours(k))):
        hit = np.zeros(n)
        hit[:len(r.records)] = r.records[:, _COLUMN["goal"]] > 0.5
        share = np.add.reduceat(hit, edges[:-1]) / np.maximum(np.diff(edges), 1)
        img[i * sub + 1:(i + 1) * sub - 1, :, :3] = np.asarray(c)[:3]
        img[i * sub + 1:(i + 1) * sub - 1, :, 3] = share
    strip.imshow(img, extent=(0.5, n + 0.5, k, 0), aspect="auto", interpolation="nearest",
                 origin="upper", resample=False)
    episode_axis(strip, res)
    strip.grid(False)
    strip.set_ylim(k, 0)  # the first seed on top, as in the legend
    if k > 1:  # one row per seed, named; one seed needs no name
        strip.set_yticks(np.arange(k) + 0.5)
        strip.set_yticklabels([seed_label(r) for r in res], fontsize=7)
    else:
        strip.set_yticks([])
    strip.tick_params(axis="y", length=0)
    strip.set_title("episodes that reached the goal" + (", one row per seed" if k > 1 else ""),
                    fontsize=8, loc="left")
    heading(fig, "Goal reached", d.caption)
    return fig


@run_figure("collisions.png", order=30, cost=1.8)
def fig_collisions(d: FigureData):
    """collisions.png: how often (hits per episode) beside how fast (mean speed of the
    collisions that happened, cells per move), obstacles above walls, rolling means."""
    res, k = d.results, d.k
    h = 6.4
    fig, flat = frame(("collisions",), lambda: _axes(new_figure(
        PRINT_WIDTH_IN, h, left=0.75 / PRINT_WIDTH_IN, right=0.98, bottom=0.75 / h,
        top=top_margin(h, LEGEND_ROW_IN), hspace=0.3, wspace=0.42), 2, 2, sharex=True))
    axes = np.array(flat, dtype=object).reshape(2, 2)
    w = window_of(res)
    for row, kind in enumerate(("obstacle", "wall")):
        often, fast = axes[row]
        _seeds_and_mean(often, res, seed_curves(res, f"{kind}_hits"), lo=0.0)
        often.set_ylabel(f"{kind} hits per episode", fontsize=9)
        often.set_ylim(bottom=0)
        # Σ speed / Σ hits over the window: V_t_i is the episode's mean speed, times its hits
        curves = [rolling_ratio(r.records[:, _COLUMN[f"{kind}_speed"]] * r.records[:, _COLUMN[f"{kind}_hits"]],
                                r.records[:, _COLUMN[f"{kind}_hits"]]) for r in res]
        lo, hi = metric_range("collision_speed", d.world.kin.vmax)  # |v'| ≥ 1
        _seeds_and_mean(fast, res, curves, lo=lo, hi=hi)
        fast.set_ylabel(f"{kind}-hit speed |v'|\n({SPEED_UNIT})", fontsize=9)
        fast.set_ylim(bottom=0)
        if not any(np.isfinite(y).any() for _, y in curves):
            fast.text(0.5, 0.5, f"no {kind} collision", transform=fast.transAxes, ha="center",
                      va="center", fontsize=9, color="0.4")
        for ax in (often, fast):
            episode_axis(ax, res, label=row == 1)
    axes[0, 0].set_title("how often", loc="left")
    axes[0, 1].set_title("how fast: mean speed of the hits", loc="left")
    if k > 1:  # one key for the four panels, in the heading's band on the right: clear of
        # the panel titles and the data
        handles = [hd for hd in axes[0, 0].get_legend_handles_labels()[0]]
        fig.legend(handles=handles, loc="upper right", bbox_to_anchor=(0.98, 1 - 0.06 / h),
                   ncol=len(handles), frameon=False, handlelength=1.6, columnspacing=1.2)
    heading(fig, "Collisions", d.caption + f" · {w}-episode rolling means")
    # a footnote, not the caption line: at two columns' width the caption has no room for it
    fig.text(0.1 / PRINT_WIDTH_IN, 0.06 / h, f"speed gaps: {w} episodes without a hit"
             + (" (for the mean: in any seed)" if k > 1 else ""), fontsize=CAPTION_SIZE,
             color=CAPTION_COLOUR, ha="left", va="bottom")
    return fig


@run_figure("convergence.png", order=40, cost=1.5)
def fig_convergence(d: FigureData):
    """convergence.png: d1 between consecutive evaluations (Eq. 6), the evaluation
    episodes' return below the optimal one, and d(Q, Q*) relative to its first value."""
    res, k, e = d.results, d.k, d.eval_every
    # three rows on one episode axis, two columns wide (style.PRINT_WIDTH_IN): in one row
    # of three the figure was 13 inches wide, its text 5 pt when printed
    w, h = PRINT_WIDTH_IN, 7.4
    fig, (a1, a2, a3) = frame(("convergence",), lambda: _axes(new_figure(
        w, h, left=0.9 / w, right=1 - 0.15 / w, bottom=0.5 / h, top=top_margin(h, 0.55),
        hspace=0.45), 3, 1))
    cols = colours(k)
    _d1_panel(a1, res, cols, e)
    _gap_panel(a2, d, cols)
    _dq_panel(a3, res, cols, e)
    for ax in (a1, a2, a3):
        episode_axis(ax, res, label=ax is a3)
    # one key for the three panels, in a row under the heading: clear of the data
    handles = [hd for ax in (a1, a2) for hd in ax.get_legend_handles_labels()[0]]
    if handles:
        fig.legend(handles=handles, loc="upper right", bbox_to_anchor=(1 - 0.1 / w, 1 - HEAD_IN / h),
                   ncol=len(handles), frameon=False, fontsize=7.5)
    heading(fig, "Convergence", d.caption + f" · ε = 0 evaluation episode every {e} episodes")
    return fig


def _d1_panel(ax, res, cols, e):
    k = len(res)
    vals = [np.asarray(r.d1, float) for r in res]
    for i, (c, v) in enumerate(zip(cols, vals)):
        if len(v):
            ax.plot((np.arange(len(v)) + 2) * e, v, color=c, lw=1.2 if k > 1 else 1.8,
                    marker="o", ms=3, alpha=0.7 if k > 1 else 1.0, label=curve_label(res, i))
    n = min(len(v) for v in vals)
    if k > 1 and n:
        ax.plot((np.arange(n) + 2) * e, np.mean([v[:n] for v in vals], 0), color="k", lw=2.0,
                label=f"mean of {k} seeds")
    allv = np.concatenate(vals)
    allv = allv[np.isfinite(allv)]
    if len(allv) and (allv > 0).all():
        log_axis(ax, allv)
    if not len(allv):
        ax.text(0.5, 0.5, "no d1 values\n(fewer than two evaluations)", transform=ax.transAxes,
                ha="center", va="center", fontsize=9, color="0.4")
    ax.set_title(r"$d_1(Q_k, Q_{k+1})$ = mean $|Q_k - Q_{k+1}|$ (Eq. 6)", fontsize=9,
                 loc="left")
    ax.set_ylabel("d1, consecutive\nevaluations", fontsize=8)


def eval_gaps(d: FigureData):
    """Per seed (evaluation episodes, optimal return − their return), leaving out the
    episodes that may have started off S; None without one optimum for the seeds."""
    y = d.yardsticks()
    if y is None:
        return None
    out = []
    for r in d.results:
        ep = np.arange(d.eval_every, len(r.records) + 1, d.eval_every)
        ep = ep[ep > d.random_episodes]
        out.append((ep, y["optimal_return"] - r.records[ep - 1, _COLUMN["reward"]]))
    return out


def greedy_gap(d: FigureData, r: AgentResult) -> float:
    """Optimal return − the return of the seed's final greedy episode from S."""
    rewards = d.world.reward(r.spec.gamma)
    ret = float(sum(rewards[s * 9 + a] for s, a in r.trace))
    return d.yardsticks()["optimal_return"] - ret


def _gap_panel(ax, d: FigureData, cols):
    gaps = eval_gaps(d)
    ax.set_title("optimal return − return of the evaluation episodes", fontsize=9, loc="left")
    if gaps is None or not any(len(x) for x, _ in gaps):
        ax.text(0.5, 0.5, "no evaluation episode from S" if gaps is not None else
                "seeds differ in γ or max_steps:\nno one optimum", transform=ax.transAxes,
                ha="center", va="center", fontsize=9, color="0.4")
        return
    k = len(gaps)
    n = max(len(r.records) for r in d.results)
    for i, (c, (x, g)) in enumerate(zip(cols, gaps)):
        ax.plot(x, g, color=c, lw=1.0 if k > 1 else 1.6, marker="o", ms=3,
                alpha=0.7 if k > 1 else 1.0)
        # on the last episode, the axis' right end: drawn over the frame, not clipped by it
        ax.plot([n], [greedy_gap(d, d.results[i])], ls="none", marker="D", ms=6, mfc=c,
                mec="k", mew=0.6, clip_on=False, zorder=6,
                label="final greedy episode" if i == 0 else None)
    ax.axhline(0, color="k", lw=1.0)
    allg = np.concatenate([g for _, g in gaps])
    ax.set_ylim(bottom=min(0.0, float(allg.min())) - 1)
    ax.set_ylabel("return below the\noptimum (0 = optimal)", fontsize=8)


def _dq_panel(ax, res, cols, e):
    """d(Q_k, Q*) as its change since the first evaluation, on an axis fitted to that change:
    over all free states, whose entries never updated keep their initial values, it moves by
    well under 1 % of its value, which a panel from 0 would draw as a flat line."""
    dq = [np.asarray(getattr(r, "d_qstar", ()), float) for r in res]
    ax.set_title(r"$d(Q_k, Q^*)$: change since the first evaluation", loc="left")
    if not any(len(v) for v in dq):
        ax.text(0.5, 0.5, "d(Q, Q*) not recorded", transform=ax.transAxes, ha="center",
                va="center", fontsize=9, color="0.4")
        return
    k = len(res)
    for c, v in zip(cols, dq):
        if len(v):
            ax.plot((np.arange(len(v)) + 1) * e, v - v[0], color=c, lw=1.2 if k > 1 else 1.8,
                    alpha=0.8 if k > 1 else 1.0)
    ax.axhline(0, color="k", lw=0.8)
    ch = np.concatenate([v - v[0] for v in dq if len(v)] + [[0.0]])
    lo, hi = float(np.nanmin(ch)), float(np.nanmax(ch))
    span = (hi - lo) or max(abs(hi), 1e-9)
    ax.set_ylim(lo - 0.5 * span, hi + 0.08 * span)  # the bottom band holds the note below
    first = np.mean([v[0] for v in dq if len(v)])
    last = np.mean([v[-1] for v in dq if len(v)])
    n_dq = sum(1 for v in dq if len(v))
    over = f"mean over {n_dq} seeds" if n_dq > 1 else "d(Q, Q*)"
    # a rise is the metric, not the drawing: Q starts near 0 and Q* is mostly positive (the
    # goal's value reaches back), and the first updates take in the move and collision
    # penalties before that value has propagated to them, so they move away from Q*
    why = (": it rises while updated entries learn the move penalties\nbefore the goal's "
           "value reaches them (docs/model.md §11); entries" if last > first else ";\nentries")
    ax.text(0.03, 0.04, f"{over}: {first:.4g} → {last:.4g} ({100 * (last / first - 1):+.2g} %)"
            + why + " never updated keep their initial values", transform=ax.transAxes,
            fontsize=7, color="0.25", va="bottom",
            bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="none", alpha=0.85))
    ax.set_ylabel("$d(Q_k, Q^*)$\n$-\\ d(Q_1, Q^*)$", fontsize=8)
