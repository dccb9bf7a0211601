"""Figures that several report sections share: learning curves and greedy paths."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from ..figures.canvas import new_figure, save_figure
from ..measure.stats import BLOCK, block_means, t975
from .jobs import Job
from .numbers import ci_of


def error_bars(m: dict[str, Any]) -> tuple[float, float, float]:
    """(mean, lower error, upper error) for matplotlib; missing intervals are 0."""
    mean, lo, hi = ci_of(m)
    mean = float("nan") if mean is None else float(mean)
    if lo is None or hi is None:
        return mean, 0.0, 0.0
    return mean, max(0.0, mean - lo), max(0.0, hi - mean)


def errorbar(ax, xs, metrics, **kw):
    """Means with their 95% intervals as error bars on `ax`."""
    e = [error_bars(m) for m in metrics]
    ys = [v[0] for v in e]
    yerr = np.array([[v[1] for v in e], [v[2] for v in e]])
    return ax.errorbar(xs, ys, yerr=yerr, capsize=3, **kw)


def fig_curves(jobs: Sequence[Job], labels: Sequence[str], path: Path, title: str) -> Optional[Path]:
    """100-episode block means of reward and goal rate per job (mean over seeds, 95% band)."""
    series = [(j.episodes(), lab) for j, lab in zip(jobs, labels)]
    if not all(ep and "reward" in ep and "goal" in ep for ep, _ in series):
        return None
    fig = new_figure(11, 3.8)
    fig.subplots_adjust(left=0.07, right=0.8, bottom=0.14, top=0.86, wspace=0.28)
    for i, (name, what) in enumerate((("reward", "reward per episode"), ("goal", "goal rate"))):
        ax = fig.add_subplot(1, 2, i + 1)
        for ep, lab in series:
            b = np.stack([block_means(r) for r in np.asarray(ep[name], float)])
            x = (np.arange(b.shape[1]) + 1) * BLOCK
            m = b.mean(axis=0)
            line, = ax.plot(x, m, marker=".", label=lab)
            if b.shape[0] > 1:
                h = t975(b.shape[0] - 1) * b.std(axis=0, ddof=1) / math.sqrt(b.shape[0])
                ax.fill_between(x, m - h, m + h, color=line.get_color(), alpha=0.15)
        ax.set_xlabel("episode (end of 100-episode block)")
        ax.set_title(f"{what}: 100-episode means", fontsize=9)
        ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def fig_paths(jobs: Sequence[Job], labels: Sequence[str], path: Path, title: str,
              mark: Optional[Sequence[int]] = None) -> Optional[Path]:
    """Every seed's final greedy path (summary greedy_trace) over the map, one panel per job."""
    if not jobs or len(jobs) > 12:
        return None
    n = len(jobs)
    cols = min(n, 4)
    rows = math.ceil(n / cols)
    fig = new_figure(3.3 * cols, 3.5 * rows + 0.4)
    fig.subplots_adjust(left=0.03, right=0.97, bottom=0.03, top=0.88 if rows == 1 else 0.92,
                        wspace=0.12, hspace=0.25)
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    for i, (j, lab) in enumerate(zip(jobs, labels)):
        ax = fig.add_subplot(rows, cols, i + 1)
        w = j.summary.get("world", {})
        rowsmap = w.get("map") or []
        H, W = len(rowsmap), (len(rowsmap[0]) if rowsmap else 0)
        img = np.array([[0.2 if c == "#" else 1.0 for c in r] for r in rowsmap]) if rowsmap else None
        if img is not None:
            ax.imshow(img, cmap="gray", vmin=0, vmax=1, extent=(0.5, W + 0.5, H + 0.5, 0.5))
        for (name, key) in (("S", "start"), ("G", "goal")):
            if key in w:
                ax.text(w[key][0], w[key][1], name, ha="center", va="center", fontsize=9,
                        weight="bold", color="tab:red" if name == "G" else "tab:green", zorder=10,
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
        if mark:
            ax.add_patch(matplotlib.patches.Rectangle((mark[0] - 0.5, mark[1] - 0.5), 1, 1, fill=False,
                                                      ec="tab:orange", lw=2))
        traces = j.summary.get("greedy_trace") or []
        reached = 0
        for k, tr in enumerate(traces):
            cells = np.array(tr.get("cells") or [], float)
            if len(cells) == 0:
                continue
            jit = (k - (len(traces) - 1) / 2) * 0.05
            ax.plot(cells[:, 0] + jit, cells[:, 1] + jit, "-", color=cmap(k % 10), lw=1.2, alpha=0.85)
            for c in tr.get("collisions") or []:
                ax.plot(c["cell"][0] + jit, c["cell"][1] + jit, "x", color=cmap(k % 10), ms=5)
            reached += bool(tr.get("reaches_goal"))
        ax.set_xticks(range(1, W + 1))
        ax.set_yticks(range(1, H + 1))
        ax.tick_params(labelsize=6)
        ax.set_title(f"{lab}: {reached}/{len(traces)} reach G", fontsize=8.5)
    fig.suptitle(title + " — final greedy path of every seed (× collision)", fontsize=10)
    return save_figure(fig, path)
