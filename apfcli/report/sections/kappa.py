"""The κ sweep of level 1 (thesis Fig. 7.8: r_avg against 1/safmet) and its best trade-off."""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...figures.canvas import heading, new_figure, save_figure, styled, top_margin
from ...figures.curves import log_axis
from ...figures.style import PRINT_WIDTH_IN
from ..charts import error_bars, errorbar, fig_curves, first_same_run, place_labels, segment_points
from ..jobs import Job, group_by, group_title
from ..numbers import ci_of, fmt_ci, reciprocal
from ..render import md_table, rich_table
from .base import Section, section, unswept

KAPPA_METRICS = ("r_avg", "safmet", "goal_rate", "goal_rate_last500", "greedy_reaches_goal",
                 "interventions_per_episode", "obstacle_hits_per_episode")


def kappa_points(jobs: Sequence[Job]) -> list[dict[str, Any]]:
    """Level-1 jobs by κ, with r_avg, safmet and 1/safmet."""
    pts = []
    for j in sorted(jobs, key=lambda j: j.get("kappa")):
        r, s = j.metric("r_avg"), j.metric("safmet")
        pts.append({"kappa": float(j.get("kappa")), "job": j, "r_avg": r, "safmet": s,
                    "inv_safmet": reciprocal(s)})
    return pts


def best_tradeoff(pts: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """The κ closest to the utopia point (best r_avg, lowest safmet) after min–max
    normalising the means over the swept κ (safety on safmet, not 1/safmet: 1/safmet is
    infinite where safmet = 0 and puts nearly all the range on the safest κ).
    Also the same choice made on each seed alone (seeds paired by position)."""
    r = np.array([p["r_avg"]["mean"] for p in pts], float)
    s = np.array([p["safmet"]["mean"] for p in pts], float)
    if len(pts) < 2 or np.isnan(r).any() or np.isnan(s).any():
        return None

    def pick(r, s):
        rn = (r - r.min()) / (np.ptp(r) or 1.0)
        sn = (s.max() - s) / (np.ptp(s) or 1.0)
        d = np.hypot(1 - rn, 1 - sn)
        return int(np.argmin(d)), d

    i, d = pick(r, s)
    per_seed = []
    ns = min(len(p["r_avg"].get("per_seed") or []) for p in pts)
    for k in range(ns):
        rs = np.array([p["r_avg"]["per_seed"][k] for p in pts], float)
        ss = np.array([p["safmet"]["per_seed"][k] for p in pts], float)
        if not (np.isnan(rs).any() or np.isnan(ss).any()):
            per_seed.append(pts[pick(rs, ss)[0]]["kappa"])
    return {"kappa": pts[i]["kappa"], "distance": [float(v) for v in d], "per_seed": per_seed}


@section("kappa", order=20)
def kappa_section(jobs: Sequence[Job], swept: Sequence[str], figdir: Path) -> Section | None:
    """A κ sweep of level 1: table, Fig. 7.8, metrics against κ, the best trade-off."""
    if "kappa" not in swept or "level" in swept:
        return None
    l1 = [j for j in jobs if str(j.get("level")) == "1"]
    if len({j.get("kappa") for j in l1}) < 2:
        return None
    md, console, figs, data = [], [], [], {}
    headers = ["κ", "seeds", "r_avg", "safmet", "1/safmet", "goal rate", "goal rate (last 500)",
               "greedy path reaches G", "interventions / episode", "obstacle hits / episode"]
    groups = group_by(l1, unswept(swept, ("kappa",)))
    series = []
    for gi, (g, gjobs) in enumerate(groups):
        pts = kappa_points(gjobs)
        rows = []
        for p in pts:
            j = p["job"]
            rows.append([f"{p['kappa']:g}", str(len(j.seeds)), fmt_ci(p["r_avg"]), fmt_ci(p["safmet"]),
                         fmt_ci(p["inv_safmet"])] + [fmt_ci(j.metric(m)) for m in KAPPA_METRICS[2:]])
        bt = best_tradeoff(pts)
        title = "κ sweep, level 1 (Fig. 7.8)" + (f" — {group_title(g)}" if g else "")
        text = (f"### {title}\n\n1/safmet is 1/(mean safmet) with the interval [1/hi, 1/lo] of "
                "safmet's interval (∞ where it reaches 0).\n\n" + md_table(headers, rows, "l"))
        if bt:
            text += (f"\nBest trade-off (closest to the utopia point after min–max normalising "
                     f"mean r_avg and mean safmet over these κ): **κ = {bt['kappa']:g}**"
                     + (f"; seed by seed: {', '.join(f'{k:g}' for k in bt['per_seed'])}"
                        if bt["per_seed"] else "") + ".\n")
        md.append(text)
        console.append(rich_table(title, headers, rows))
        series.append((group_title(g), pts))
        data[group_title(g)] = {"points": pts, "best": bt}
        c = fig_curves([p["job"] for p in pts], [f"κ = {p['kappa']:g}" for p in pts],
                       figdir / f"kappa_curves{'_' + str(gi) if len(groups) > 1 else ''}.png", title,
                       family=True)
        if c:
            figs.append(c)
    figs.insert(0, fig_kappa_tradeoff(series, figdir / "kappa_tradeoff.png"))
    figs.insert(1, fig_kappa_metrics(series, figdir / "kappa_metrics.png"))
    return Section("kappa", "κ sweep", "\n".join(md), console, figs, data)


@styled
def fig_kappa_tradeoff(series, path: Path, title: str = "") -> Path:
    """Fig. 7.8: r_avg against 1/safmet, one point per κ, 95% intervals both ways (the
    seeds themselves below three seeds). Points are not joined in κ order (κ does not order
    them along either axis); the non-dominated ones are ringed, and a dashed line joins
    them left to right when there are several. A log x-axis (plain 1-2-5 labels) when
    1/safmet spans more than a factor 20; an infinite 1/safmet (safmet = 0)
    or interval end is an arrow to the right edge, not a finite cap; κ that give the same
    point (e.g. all κ above a map's largest |P_act|, which are level 4) share one label."""
    h = 5.4
    fig = new_figure(PRINT_WIDTH_IN, h, left=0.13, right=0.96, bottom=0.12, top=top_margin(h))
    ax = fig.add_subplot(1, 1, 1)
    xs_all = [v for _, pts in series for p in pts for v in
              (p["inv_safmet"]["mean"], *(p["inv_safmet"]["ci95"] or []))
              if v is not None and math.isfinite(v) and v > 0]
    if not xs_all:
        xs_all = [1.0]
    logx = max(xs_all) / min(xs_all) > 20
    xmax = max(xs_all) * (2.0 if logx else 1.15)
    inf_mean, inf_end, to_label, bars = [], [], [], []
    for name, pts in series:
        xs, ys, xerr, yerr, open_right, front = [], [], [[], []], [[], []], [], []
        labels: dict[tuple, list[float]] = {}
        for p in pts:
            x, xlo, xhi = ci_of(p["inv_safmet"])
            y, ylo, yhi = error_bars(p["r_avg"])
            if x is None:
                continue
            if not math.isfinite(x):
                inf_mean.append(p["kappa"])
                x, xlo, xhi = xmax, None, None
                open_right.append((xmax, xmax, y))
            elif xhi is not None and not math.isfinite(xhi):
                inf_end.append(p["kappa"])
                open_right.append((xlo if xlo is not None else x, xmax, y))
                xhi = x  # the open end is drawn as an arrow, not as a capped bar
            xs.append(x)
            ys.append(y)
            xerr[0].append(0 if xlo is None else x - xlo)
            xerr[1].append(0 if xhi is None else xhi - x)
            yerr[0].append(ylo)
            yerr[1].append(yhi)
            front.append((x, y))
            labels.setdefault((round(x, 9), round(y, 9)), []).append(p["kappa"])
        eb = ax.errorbar(xs, ys, xerr=np.array(xerr), yerr=np.array(yerr), fmt="o", capsize=3,
                         label=name or None, lw=1, alpha=0.9, zorder=4)
        col = eb[0].get_color()
        bars += [eb[0], *eb[1], *eb[2]]
        for x0, x1, y in open_right:
            ln, = ax.plot([x0, x1], [y, y], color=col, lw=1, alpha=0.9, zorder=3)
            tip, = ax.plot([x1], [y], ls="none", marker=">", ms=6, color=col, clip_on=False,
                           zorder=5, gid="open interval")
            bars += [ln, tip]
        nd = _non_dominated(front)
        if len(nd) > 1:
            ax.plot([p[0] for p in nd], [p[1] for p in nd], ls=(0, (4, 3)), color=col, lw=0.9,
                    alpha=0.7, zorder=2, gid="non-dominated")
        if nd:  # however many: a ring around each (one alone has no line to lie on)
            ax.plot([p[0] for p in nd], [p[1] for p in nd], ls="none", marker="o", ms=11,
                    mfc="none", mec=col, mew=1.2, zorder=5, gid="non-dominated points",
                    clip_on=False)
        for (x, y), ks in labels.items():
            to_label.append(("κ = " + ", ".join(f"{k:g}" for k in ks), (x, y), col))
    if logx:  # plain 1-2-5 labels as the run figures' log axes, the leftmost point labelled
        log_axis(ax, xs_all, axis="x", lim=(min(xs_all) / 1.5, xmax), cover_ends=True)
    else:
        ax.set_xlim(0, xmax)
    ax.margins(y=0.08)
    ax.set_xlabel("safety: 1/safmet (higher is safer" + (", log scale)" if logx else ")"))
    ax.set_ylabel("performance: r_avg (mean episode reward)")
    ax.grid(alpha=0.3, which="both")
    if any(n for n, _ in series):
        ax.legend(loc="lower left")
    # labels where they cover no error bar (κ that share a point share a label)
    place_labels(ax, to_label, segment_points(ax, bars))
    heading(fig, title or "Performance against safety over κ (Fig. 7.8)",
            _runs_note(series) + "means over seeds, 95% intervals both ways; ringed: the κ no "
            "other beats on both" + _open_notes(inf_mean, inf_end))
    return save_figure(fig, path)


def _runs_note(series) -> str:
    """"3 seeds × 500 episodes · " when every κ's job has the same, else ""."""
    runs = {(len(p["job"].seeds), p["job"].get("episodes")) for _, pts in series for p in pts
            if p.get("job") is not None}
    if len(runs) != 1:
        return ""
    seeds, episodes = runs.pop()
    return f"{seeds} seeds × {episodes} episodes · " if seeds and episodes else ""


def _open_notes(inf_mean, inf_end) -> str:
    """One short clause per kind of infinite value, however many κ have it (a note per κ
    ran the caption off the figure)."""
    def ks(v):
        v = list(dict.fromkeys(v))
        head = ", ".join(f"{k:g}" for k in v[:3])
        return head + (f", … ({len(v)} κ)" if len(v) > 3 else "")
    out = []
    if inf_mean:
        out.append(f"κ = {ks(inf_mean)}: safmet = 0, 1/safmet = ∞ (▶ at the right edge)")
    if inf_end:
        out.append(f"κ = {ks(inf_end)}: open to ∞ (arrow)")
    return "".join(f" · {o}" for o in out)


def _non_dominated(points):
    """The points no other beats on both axes (larger x and larger y are better), by x."""
    out = [p for p in points if not any(q[0] >= p[0] and q[1] >= p[1] and q != p
                                        for q in points)]
    return sorted(set(out))


@styled
def fig_kappa_metrics(series, path: Path) -> Path:
    """r_avg, safmet and the late goal rate against κ, with 95% intervals (cut at the
    values each can take: safmet ≥ 0, a rate in [0, 1]); a κ whose runs are bit for bit an
    earlier κ's (level 4 above the map's largest |P_act|, docs/model.md §1.4) is an open marker
    off the trend line, not a new point on it."""
    # three panels a row at two columns' width (style.PRINT_WIDTH_IN), each with its y label
    w, h = PRINT_WIDTH_IN, 3.2
    repeats = False
    fig = new_figure(w, h, left=0.95 / w, right=1 - 0.12 / w, bottom=0.5 / h,
                     top=top_margin(h, 0.3), wspace=0.62)
    for i, (m, lab, ylab) in enumerate((
            ("r_avg", "r_avg", "mean episode reward"),
            ("safmet", "safmet", "mean squared\nobstacle speed"),
            ("goal_rate_last500", "goal rate, last 500", "share of episodes\nreaching G"))):
        ax = fig.add_subplot(1, 3, i + 1)
        ax.set_ylabel(ylab, fontsize=8)
        for name, pts in series:
            first = first_same_run([p["job"] for p in pts])
            own = [p for k, p in enumerate(pts) if first[k] == k]
            eb = errorbar(ax, [p["kappa"] for p in own], [p["job"].metric(m) for p in own],
                          fmt="o-", label=name or None)
            for k, p in enumerate(pts):  # a repeat is one point, not a new one on the trend
                if first[k] != k:
                    y = error_bars(pts[first[k]]["job"].metric(m))[0]
                    ax.plot([pts[first[k]]["kappa"], p["kappa"]], [y, y], ":", marker="o",
                            mfc="white", color=eb[0].get_color(), lw=1, markevery=[1])
                    repeats = True
        ax.set_xlabel("κ", fontsize=9)
        ax.set_title(lab, fontsize=9, loc="left")
        if m == "goal_rate_last500":
            ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=8)
    if any(n for n, _ in series):
        ax.legend(fontsize=7)
    heading(fig, "Level 1 against κ", "mean over seeds, its 95% interval cut at the metric's "
            "range" + (" · open: the same runs, bit for bit, as the dotted line's first κ"
                       if repeats else ""))
    return save_figure(fig, path)
