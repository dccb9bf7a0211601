"""The level comparison of a sweep over `level` (thesis Table 7.1)."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...figures.canvas import heading, new_figure, save_figure, styled, top_margin
from ...figures.style import PRINT_WIDTH_IN
from ..charts import error_bars, fig_curves
from ..jobs import Job, group_by, group_title, level_label, level_rank
from ..numbers import fmt_ci
from ..render import md_table, rich_table
from .base import Section, section, unswept

TABLE71_METRICS = ("max_obstacle_speed_100", "max_obstacle_hits_100", "max_wall_speed_100",
                   "max_wall_hits_100", "r_avg")


@section("levels", order=10)
def level_section(jobs: Sequence[Job], swept: Sequence[str], figdir: Path) -> Section | None:
    """A sweep over levels: Table 7.1's columns per level, bars and learning curves."""
    if "level" not in swept:
        return None
    md, console, figs = [], [], []
    headers = ["level", "seeds", "obstacle: max velocity", "obstacle: max number",
               "wall: max velocity", "wall: max number", "mean reward r_avg"]
    groups = group_by(jobs, unswept(swept, ("level", "kappa", "tau", "q")))
    for gi, (g, gjobs) in enumerate(groups):
        gjobs = sorted(gjobs, key=lambda j: (level_rank(j.get("level")), j.get("kappa") or 0,
                                              j.get("tau") or 0, j.get("q") or 0))
        rows = [[level_label(j, swept), str(len(j.seeds))] +
                [fmt_ci(j.metric(m)) for m in TABLE71_METRICS] for j in gjobs]
        title = "Level comparison (Table 7.1)" + (f" — {group_title(g)}" if g else "")
        md.append(f"### {title}\n\nColumns as Table 7.1: maxima over the run of 100-episode "
                  "block means of the obstacle / wall collision speed and number "
                  "(`max_*_100`), and the mean episode reward.\n\n" + md_table(headers, rows, "lr"))
        console.append(rich_table(title, headers, rows))
        stem = f"levels{'_' + str(gi) if len(groups) > 1 else ''}"
        figs.append(fig_levels(gjobs, swept, figdir / f"{stem}.png", title))
        c = fig_curves(gjobs, [level_label(j, swept) for j in gjobs], figdir / f"{stem}_curves.png",
                       title)
        if c:
            figs.append(c)
    return Section("levels", "Level comparison", "\n".join(md), console, figs)


@styled
def fig_levels(jobs: Sequence[Job], swept, path: Path, title: str, thesis: dict | None = None,
               labels: list[str] | None = None) -> Path:
    """Table 7.1 as bars: one panel per column, toolkit mean with its 95% interval (and the
    thesis' value as a black diamond when given: {metric: [value per job]}), two rows of
    three panels with the key in the sixth place, clear of every bar."""
    labels = labels or [level_label(j, swept) for j in jobs]
    names = {"max_obstacle_speed_100": "obstacle: max velocity",
             "max_obstacle_hits_100": "obstacle: max number",
             "max_wall_speed_100": "wall: max velocity", "max_wall_hits_100": "wall: max number",
             "r_avg": "mean reward r_avg"}
    # two rows of three panels (five columns and the key): a page's width, not a strip of
    # five that a paper would shrink to unreadable
    ncol, h = 3, 6.2
    nrow = -(-(len(TABLE71_METRICS) + 1) // ncol)
    w = PRINT_WIDTH_IN
    fig = new_figure(w, h, left=0.7 / w, right=1 - 0.1 / w, bottom=0.13, top=top_margin(h, 0.12),
                     wspace=0.5, hspace=0.75)
    x = np.arange(len(jobs))
    handles = []
    for i, m in enumerate(TABLE71_METRICS):
        ax = fig.add_subplot(nrow, ncol, i + 1)
        e = [error_bars(j.metric(m)) for j in jobs]
        bars = ax.bar(x, [v[0] for v in e], yerr=np.array([[v[1] for v in e], [v[2] for v in e]]),
                      capsize=3, color="#4C72B0", alpha=0.85, label="toolkit: mean, 95% interval")
        if thesis and m in thesis:
            th, = ax.plot(x, thesis[m], "D", color="k", ms=6, label="thesis")
        if i == 0:
            handles = [bars] + ([th] if thesis and m in thesis else [])
        ax.set_xticks(x)
        ax.set_xticklabels(labels, rotation=40, ha="right", fontsize=8)
        ax.set_title(names[m], loc="left")
        ax.axhline(0, color="grey", lw=0.6)
        ax.grid(axis="y", alpha=0.3)
    key = fig.add_subplot(nrow, ncol, len(TABLE71_METRICS) + 1)
    key.axis("off")  # the free sixth slot holds the key, clear of every bar
    # the key from the slot's left, y tick labels' room included, so that it stays inside
    pos = key.get_position()
    fig.legend(handles=handles, loc="center left", bbox_to_anchor=(pos.x0 - 0.5 / w, pos.y0,
                                                                   pos.width, pos.height),
               fontsize=8, ncol=1, frameon=False, borderaxespad=0.0)
    key.remove()
    heading(fig, title, "Table 7.1's columns: maxima over the run of 100-episode block means, "
            "and the mean reward")
    return save_figure(fig, path)
