"""The "beyond the thesis" comparison (docs/model.md §6.7–§6.10): every level on every setup.

`apf -m +experiment=beyond` sweeps setup × level variant (conf/variant/); `apf-report` on
that sweep calls `beyond_section`, which writes per setup

- a table: r_avg, safmet, the goal rate of the last 500 episodes, obstacle hits per
  episode, the final greedy return and d(Q, Q*) at the end, each as mean [95% interval]
  over seeds, under the exact yardsticks of the map (the optimal and the safest episode
  from S, apfcli/optimal.py);
- a safety-performance scatter (safmet against r_avg, both with their intervals, the
  optimal return as a line);
- the answers the issue asks for, computed from the intervals: the safest level, the best
  learner, whether any level beats level 1 (κ = 15) on both r_avg and safmet with
  non-overlapping intervals, and level 2 against level 4 started from Q0 = noise + q·P(ŝ_a)
  (`q_init: potential`, its Wiewiora twin).

tools/sweep_pages.py writes the results of such a sweep into docs/beyond.md
(`make docs-beyond`).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ...agent.levels import order as level_order
from ...figures.canvas import heading, new_figure, save_figure, styled, top_margin
from ...figures.style import PRINT_WIDTH_IN, colormap
from ..charts import error_bars
from ..jobs import Job, sortval
from ..numbers import above, ci_of, fnum
from ..render import md_table, rich_table
from .base import Section, section

METRICS = ("r_avg", "safmet", "goal_rate_last500", "obstacle_hits_per_episode",
           "greedy_return", "final_d_qstar")
HEADERS = ("level", "seeds", "r_avg", "safmet", "goal rate (last 500)",
           "obstacle hits / episode", "greedy return", "d(Q, Q*) at the end")
BASELINE = "1 (κ = 15)"
TWIN_A, TWIN_B = "2 (prior = full)", "4 + q_init (prior = full)"


def label(job: Job) -> str:
    """The row name of a job of the sweep: the level, and what sets the variant apart."""
    lvl = str(job.get("level"))
    full = job.get("potential.prior") == "full"
    qinit = job.get("q_init") == "potential"
    name = f"1 (κ = {job.get('kappa'):g})" if lvl == "1" else lvl
    if qinit:
        name += " + q_init"
    if full:
        name += " (prior = full)"
    return name


def _rank(row: tuple[str, Job]) -> tuple:
    """Rows in the level registry's order, the variants (prior = full, q_init) last."""
    name, job = row
    variant = job.get("potential.prior") == "full" or job.get("q_init") == "potential"
    return (variant, level_order(str(job.get("level"))), name)


def recognised(jobs: Sequence[Job], swept: Sequence[str]) -> bool:
    """A beyond-style sweep: several levels on several setups."""
    return "level" in swept and "setup" in swept


def fmt(m: dict[str, Any]) -> str:
    """`mean [lo, hi]` (the 95% interval), `mean (n=1)` without one, — if undefined."""
    mean, lo, hi = ci_of(m)
    if mean is None:
        return "—"
    if lo is None or hi is None:
        return f"{fnum(mean)} (n={m.get('n', 1)})"
    return f"{fnum(mean)} [{fnum(lo)}, {fnum(hi)}]"


def below(a: dict, b: dict) -> bool | None:
    """True if a's interval lies wholly below b's (lower is better for safmet)."""
    return above(b, a)


def per_setup(jobs: Sequence[Job]) -> list[tuple[str, list[tuple[str, Job]]]]:
    """[(setup, [(label, job), ...] in level order)] in setup order."""
    out: dict[str, list] = {}
    for j in jobs:
        out.setdefault(str(j.get("setup")), []).append((label(j), j))
    return [(s, sorted(rows, key=_rank))
            for s, rows in sorted(out.items(), key=lambda kv: sortval(kv[0]))]


def yardstick_text(rows) -> str:
    """The exact yardsticks of the rows' map, as a sentence."""
    j = rows[0][1]
    opt, safe = j.metric("optimal_return"), j.metric("safest_return")
    coll = j.metric("safest_collisions")
    if opt.get("mean") is None:
        return "(no optimal yardsticks in these summaries: they predate the exact yardsticks)"
    same = safe.get("mean") == opt.get("mean")
    return (f"optimal return from S (finite-horizon DP over max_steps moves): "
            f"**{fnum(opt['mean'])}**; safest episode: {fnum(coll['mean'])} collisions, "
            f"return {fnum(safe['mean'])}" + (" (the optimal episode is also the safest)"
                                                  if same else ""))


def table(rows) -> str:
    """The setup's table: one row per level variant, each metric as mean [95% interval]."""
    body = [[name, str(len(j.seeds))] + [fmt(j.metric(m)) for m in METRICS] for name, j in rows]
    return md_table(HEADERS, body, "lr")


def answers(rows) -> dict[str, Any]:
    """The issue's questions for one setup, from the means and 95% intervals."""
    main = [(n, j) for n, j in rows if n not in (TWIN_A, TWIN_B)]
    by = dict(rows)
    out: dict[str, Any] = {}
    m = lambda j, k: j.metric(k).get("mean")  # noqa: E731
    val = [(n, j) for n, j in main if m(j, "safmet") is not None and m(j, "r_avg") is not None]
    if not val:
        return out
    safest = sorted(val, key=lambda r: (m(r[1], "safmet"), m(r[1], "obstacle_hits_per_episode")))
    best = sorted(val, key=lambda r: -m(r[1], "r_avg"))
    goal = sorted(val, key=lambda r: -(m(r[1], "goal_rate_last500") or 0.0))
    out["safest"] = safest[0][0]
    out["safest_clear"] = len(safest) > 1 and bool(below(safest[0][1].metric("safmet"),
                                                          safest[1][1].metric("safmet")))
    out["safest_runner_up"] = safest[1][0] if len(safest) > 1 else None
    out["best"] = best[0][0]
    out["best_clear"] = len(best) > 1 and bool(above(best[0][1].metric("r_avg"),
                                                        best[1][1].metric("r_avg")))
    out["best_runner_up"] = best[1][0] if len(best) > 1 else None
    out["best_goal"] = goal[0][0]
    base = by.get(BASELINE)
    out["beats_baseline"] = []
    out["baseline"] = base is not None
    if base is not None:
        for n, j in main:
            if n == BASELINE:
                continue
            r_up = above(j.metric("r_avg"), base.metric("r_avg"))
            s_dn = below(j.metric("safmet"), base.metric("safmet"))
            if r_up and s_dn:
                out["beats_baseline"].append(n)
        out["better_r_avg"] = [n for n, j in main if n != BASELINE and
                               above(j.metric("r_avg"), base.metric("r_avg"))]
        out["safer"] = [n for n, j in main if n != BASELINE and
                        below(j.metric("safmet"), base.metric("safmet"))]
    hits = sorted(val, key=lambda r: m(r[1], "obstacle_hits_per_episode"))
    out["fewest_hits"] = hits[0][0]
    a, b = by.get(TWIN_A), by.get(TWIN_B)
    if a is not None and b is not None:
        twin = {}
        for k in TWIN_METRICS:
            up = above(a.metric(k), b.metric(k))
            better = None if up is None else (up if k not in LOWER_IS_BETTER else not up)
            twin[k] = {"level 2": m(a, k), "4 + q_init": m(b, k),
                       "better": None if better is None else ("level 2" if better
                                                              else "4 + q_init")}
        out["twin"] = twin
    return out


TWIN_METRICS = ("r_avg", "safmet", "goal_rate_last500", "obstacle_hits_per_episode",
                "greedy_return")
LOWER_IS_BETTER = ("safmet", "obstacle_hits_per_episode")


def _list(names: Sequence[str]) -> str:
    names = [f"**{n}**" for n in names]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def answers_md(setup: str, a: dict[str, Any]) -> str:
    """The answers of `answers` as Markdown bullets."""
    if not a:
        return ""
    lines = []
    s = f"safest (lowest safmet): **{a['safest']}**"
    s += (f", its interval wholly below the runner-up's ({a['safest_runner_up']})"
          if a["safest_clear"] else f"; its interval overlaps the runner-up's "
          f"({a['safest_runner_up']})")
    if a.get("fewest_hits") and a["fewest_hits"] != a["safest"]:
        s += f"; fewest obstacle hits per episode: **{a['fewest_hits']}**"
    lines.append(s)
    b = f"learns best (highest r_avg): **{a['best']}**"
    b += (f", its interval wholly above the runner-up's ({a['best_runner_up']})"
          if a["best_clear"] else f"; its interval overlaps the runner-up's "
          f"({a['best_runner_up']})")
    if a["best_goal"] != a["best"]:
        b += f"; the highest goal rate over the last 500 episodes: **{a['best_goal']}**"
    lines.append(b)
    if a.get("baseline"):
        if a["beats_baseline"]:
            lines.append(f"beats level 1 (κ = 15) on both r_avg and safmet with non-overlapping "
                         f"intervals: {_list(a['beats_baseline'])}")
        else:
            lines.append("**no level** beats level 1 (κ = 15) on both r_avg and safmet with "
                         "non-overlapping intervals"
                         + (f" (higher r_avg, separated: {_list(a['better_r_avg'])}"
                            if a["better_r_avg"] else " (none has a separated higher r_avg")
                         + (f"; lower safmet, separated: {_list(a['safer'])})"
                            if a["safer"] else "; none a separated lower safmet)"))
    if "twin" in a:
        t = a["twin"]
        def one(k, v):
            w = ("intervals overlap" if v["better"] is None
                 else f"**{v['better']}** better, intervals apart")
            return f"{k} {fnum(v['level 2'])} vs {fnum(v['4 + q_init'])} ({w})"
        lines.append("level 2 against level 4 + q_init (both prior = full; level 2 first): "
                     + "; ".join(one(k, v) for k, v in t.items()))
    return "\n".join(f"- {x}" for x in lines) + "\n"


# --------------------------------------------------------------------------- figure

@styled
def fig_scatter(rows, path: Path, title: str) -> Path:
    """Safety (safmet, lower is safer) against performance (r_avg), 95% intervals both ways,
    the optimal return as a dashed line (no run can average above it) and the safest
    episode as a star. Left: every level; right: zoomed on the levels within reach of the
    others (a level far below, e.g. 3c, would squeeze them into a line)."""
    # the two panels one above the other at two columns' width (style.PRINT_WIDTH_IN)
    w, h = PRINT_WIDTH_IN, 9.0
    fig = new_figure(w, h, left=0.8 / w, right=1 - 0.15 / w, bottom=0.55 / h,
                     top=top_margin(h, 0.15), hspace=0.3)
    ax, az = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2)
    cmap = colormap("seeds")  # one categorical palette: here one colour per level
    opt = rows[0][1].metric("optimal_return").get("mean")
    safe = rows[0][1].metric("safest_return").get("mean")
    safe_ok = safe is not None and rows[0][1].metric("safest_collisions").get("mean") == 0
    pts = []
    for i, (name, j) in enumerate(rows):
        x, xl, xh = error_bars(j.metric("safmet"))
        y, yl, yh = error_bars(j.metric("r_avg"))
        if math.isfinite(x) and math.isfinite(y):
            pts.append((i, name, x, xl, xh, y, yl, yh))
    ys = sorted(p[5] for p in pts)
    med = ys[len(ys) // 2] if ys else 0.0
    top = opt if opt is not None else (max(ys) if ys else 0.0)
    floor = med - 2 * max(top - med, 1.0)  # the zoom keeps levels above this r_avg
    for a, zoom in ((ax, False), (az, True)):
        kept = [p for p in pts if not zoom or p[5] >= floor]
        for i, name, x, xl, xh, y, yl, yh in kept:
            twin = name in (TWIN_A, TWIN_B)
            a.errorbar([x], [y], xerr=[[xl], [xh]], yerr=[[yl], [yh]], fmt="s" if twin else "o",
                       color=cmap(i % 10), capsize=3, ms=6, label=name,
                       mfc="none" if twin else cmap(i % 10))
            a.annotate(name, (x, y), textcoords="offset points", xytext=(5, 4), fontsize=7)
        if opt is not None:
            a.axhline(opt, color="k", ls="--", lw=1)
            a.annotate(f"optimal return {fnum(opt)}", (0.99, opt), ha="right",
                       xycoords=("axes fraction", "data"), textcoords="offset points",
                       xytext=(0, -11), fontsize=8)
        if safe_ok:  # no collision: safmet 0
            a.plot([0.0], [safe], marker="*", ms=14, color="k", ls="none")
            a.annotate("safest episode" + (" = optimal" if safe == opt else ""), (0.0, safe),
                       textcoords="offset points", xytext=(8, -14), fontsize=8)
        if zoom:
            a.set_xlabel("safmet = mean squared obstacle-collision speed (lower is safer)")
        a.set_ylabel("r_avg (mean episode reward)")
        a.grid(True, alpha=0.3)
        if zoom:
            out = [p[1] for p in pts if p[5] < floor]
            if kept:
                lo = min(p[5] - p[6] for p in kept)
                a.set_ylim(lo - 0.05 * (top - lo), top + 0.08 * (top - lo))
            a.set_title("zoom" + (f" (off the axis: {', '.join(out)})" if out else ""))
        else:
            a.legend(fontsize=7, loc="lower left", ncol=2)
            a.set_title("every level")
    heading(fig, title, "means over seeds, 95% intervals both ways (below three seeds: the "
            "seeds); dashed: optimal return; ★: safest episode")
    return save_figure(fig, path)


# --------------------------------------------------------------------------- section

@section("beyond", order=40)
def beyond_section(jobs: Sequence[Job], swept: Sequence[str], figdir: Path):
    """The report section of a beyond-style sweep, or None if the sweep is not one."""
    if not recognised(jobs, swept):
        return None
    md, console, figs, data = [], [], [], {}
    for setup, rows in per_setup(jobs):
        title = f"Beyond the thesis — setup {setup}"
        a = answers(rows)
        data[setup] = a
        md.append(f"### {title}\n\n{yardstick_text(rows)}.\n\n{table(rows)}\n"
                  + answers_md(setup, a))
        body = [[n, str(len(j.seeds))] + [fmt(j.metric(m)) for m in METRICS] for n, j in rows]
        console.append(rich_table(title, HEADERS, body))
        figs.append(fig_scatter(rows, figdir / f"beyond_setup{setup}.png",
                                f"{title}: safety against performance"))
    return Section("beyond", "Beyond the thesis: every level on every setup", "\n".join(md),
                      console, figs, data)
