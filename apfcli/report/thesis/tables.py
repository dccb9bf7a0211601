"""The thesis' tables beside apf's runs: Table 7.1, Table 7.2, Fig. 7.8, setups 2 and 3."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..charts import fig_curves, fig_paths
from ..jobs import Job, find_job
from ..numbers import fmt_ci, fnum, in_ci, seed_series_metric, thesis_num
from ..render import md_table, rich_table
from ..sections.kappa import kappa_section
from ..sections.levels import fig_levels
from ..sections.tau_q import fig_tau_q, q_invariance, q_invariance_text, tau_q_grid
from .claims.kappa import distinct_kappa_jobs, same_text
from .context import ThesisContext, greedy_traces_of, passes_through


def _pair(thesis_v: float, m: dict[str, Any]) -> str:
    mark = {True: " ✓", False: "", None: ""}[in_ci(thesis_v, m)]
    return f"{thesis_num(thesis_v)} / {fmt_ci(m)}{mark}"


def thesis_table71(ctx: ThesisContext, figdir: Path) -> tuple[str, list[Path], Any]:
    """Table 7.1: the thesis' value beside apf's mean ± 95% in every cell, and figures."""
    t = ctx.thesis["table7_1"]
    cols = t["columns"]
    headers = ["level"] + [h for m in cols for h in (f"{cols[m]} — thesis", f"{cols[m]} — toolkit")]
    rows, jobs, inside, total = [], [], 0, 0
    for r in t["rows"]:
        j = find_job(ctx.jobs["table7_1"], r["match"])
        row = [r["label"]]
        for m in cols:
            tv = r["values"][m]
            if j is None:
                row += [thesis_num(tv), "not run"]
                continue
            row += [thesis_num(tv), fmt_ci(j.metric(m)) + (" ✓" if in_ci(tv, j.metric(m)) else "")]
            total += 1
            inside += bool(in_ci(tv, j.metric(m)))
        rows.append(row)
        if j is not None:
            jobs.append((r, j))
    md = (f"### {t['title']} — {t['section']}\n\n"
          f"Setup 1, {_seeds_text(ctx.jobs['table7_1'])}. Each metric: the thesis' value, then the "
          "toolkit's mean ± 95% half-width; ✓ marks a thesis value inside the toolkit's interval "
          f"({inside} of {total} cells).\n\n" + md_table(headers, rows, "l"))
    figs = []
    if jobs:
        thesis_vals = {m: [r["values"][m] for r, _ in jobs] for m in cols}
        figs.append(fig_levels([j for _, j in jobs], [], figdir / "table7_1.png",
                               "Table 7.1 (setup 1): toolkit against thesis",
                               thesis=thesis_vals, labels=[r["label"] for r, _ in jobs]))
        c = fig_curves([j for _, j in jobs], [r["label"] for r, _ in jobs],
                       figdir / "table7_1_curves.png", "Table 7.1 runs: learning curves")
        if c:
            figs.append(c)
    return md, figs, rich_table(t["title"], headers, rows)


def _seeds_text(jobs: Sequence[Job]) -> str:
    if not jobs:
        return "not run"
    s = sorted({len(j.seeds) for j in jobs})
    e = sorted({j.get("episodes") for j in jobs})
    return (f"{'/'.join(map(str, s))} seeds per point, {'/'.join(map(str, e))} episodes")


def thesis_table72(ctx: ThesisContext, figdir: Path) -> tuple[str, list[Path], list[Any]]:
    """Table 7.2 (r_avg and safmet over τ × q): the thesis beside apf, and figures."""
    t = ctx.thesis["table7_2"]
    taus, qs = [float(x) for x in t["tau"]], [float(x) for x in t["q"]]
    jobs = ctx.jobs["table7_2"]
    _, _, cells = tau_q_grid(jobs) if jobs else ([], [], {})
    md = [f"### {t['title']} — {t['section']}\n\n"
          f"Level 3b on setup 1, {_seeds_text(jobs)} (the thesis: {t['runs_per_cell']} runs per "
          "cell). Each cell: thesis / toolkit mean ± 95% half-width (✓: the thesis value is inside "
          "the toolkit's interval).\n"]
    console = []
    thesis_maps = {}
    for m in ("r_avg", "safmet"):
        headers = [f"{m}: τ \\ q"] + [f"{q:g}" for q in qs]
        rows, inside, total = [], 0, 0
        tmap = {}
        for ti, tv in enumerate(taus):
            row = [f"{tv:g}"]
            for qi, qv in enumerate(qs):
                th = t[m][ti][qi]
                tmap[(tv, qv)] = th
                j = cells.get((tv, qv))
                if j is None:
                    row.append(f"{thesis_num(th)} / not run")
                    continue
                row.append(_pair(th, j.metric(m)))
                total += 1
                inside += bool(in_ci(th, j.metric(m)))
            rows.append(row)
        thesis_maps[m] = tmap
        md.append(f"**{m}** ({inside} of {total} thesis values inside the toolkit's interval)\n\n"
                  + md_table(headers, rows, "l"))
        console.append(rich_table(f"Table 7.2 {m}: thesis / toolkit", headers, rows))
    figs = []
    if cells:
        inv = q_invariance(sorted({k[0] for k in cells}), sorted({k[1] for k in cells}), cells)
        md.append(q_invariance_text(inv))
        r5 = t["r_avg"][taus.index(5.0)] if 5.0 in taus and {1.0, 40.0} <= set(qs) else None
        eg = (f" (e.g. r_avg {thesis_num(r5[qs.index(1.0)])} at q = 1 vs "
              f"{thesis_num(r5[qs.index(40.0)])} at q = 40 for τ = 5)" if r5 else "")
        md.append("The toolkit's columns are equal because they are the same computation: with "
                  "the same seeds, 3b draws the same actions for every q. Whether the thesis' "
                  f"differences between q columns{eg} are larger than seed noise, and what "
                  "they say about its implementation, is measured in the section \"What the "
                  "thesis' numbers say about its implementation\" below.\n")
        ts, qq, _ = tau_q_grid(jobs)
        for m, fig in (("r_avg", "Fig. 7.11"), ("safmet", "Fig. 7.12")):
            figs.append(fig_tau_q(ts, qq, cells, m, figdir / f"table7_2_{m}.png",
                                  f"{fig}: level 3b, {m} over τ and q", thesis=thesis_maps[m]))
    return "\n".join(md), figs, console


def thesis_paper_agreement(thesis: dict[str, Any]) -> list[str]:
    """Cells where the paper's Table 3 and the chapter's Table 7.2 disagree beyond rounding
    (the paper's value must be within half a unit of its last digit of the chapter's;
    -256.96 for -256.9556, 0.0424 for 0.04235 and 0.0594 for 0.05945 all are)."""
    t = thesis["table7_2"]
    bad = []
    for m in ("r_avg", "safmet"):
        for ti, (a_row, b_row) in enumerate(zip(t[m], t["paper_table3"][m])):
            for qi, (a, b) in enumerate(zip(a_row, b_row)):
                digits = _decimals(b)  # b must be a rounding of a to its own digits
                if abs(a - b) > 0.5 * 10 ** -digits + 1e-12:
                    bad.append(f"{m} τ={t['tau'][ti]} q={t['q'][qi]}: {a} vs {b}")
    return bad


def _decimals(x: float) -> int:
    s = repr(float(x))
    if "e" in s:
        return 10
    return len(s.split(".")[1]) if "." in s else 0


def thesis_setups(ctx: ThesisContext, figdir: Path) -> tuple[str, list[Path], list[Any]]:
    """Setups 2 and 3: level 1 by κ, greedy paths and learning curves."""
    md, figs, console = [], [], []
    gap = [6, 4]
    for c in ctx.thesis.get("claims", []):
        if c["id"] == "setup3_path_through_gap":
            gap = (c.get("params") or {}).get("gap", gap)
    for preset, title in (("setup2", "Setup 2 (ch. 8): the corridor"),
                          ("setup3", "Setup 3 (ch. 8): the barrier with a gap")):
        jobs = sorted([j for j in ctx.jobs[preset] if str(j.get("level")) == "1"],
                      key=lambda j: j.get("kappa"))
        if not jobs:
            md.append(f"### {title}\n\nnot run\n")
            continue
        headers = ["κ", "seeds", "goal rate", "goal rate (last 500)", "first goal episode",
                   "greedy path reaches G", "r_avg", "safmet", "max obstacle velocity (100-ep.)"]
        if preset == "setup3":
            headers.insert(6, f"greedy path via gap {tuple(gap)} and reaches G")
        rows = []
        for j in jobs:
            tr = greedy_traces_of(j)
            row = [f"{j.get('kappa'):g}", str(len(j.seeds)), fmt_ci(j.metric("goal_rate")),
                   fmt_ci(j.metric("goal_rate_last500")), fmt_ci(j.metric("first_goal_episode")),
                   f"{sum(bool(t.get('reaches_goal')) for t in tr)}/{len(tr)}",
                   fmt_ci(j.metric("r_avg")), fmt_ci(j.metric("safmet")),
                   fmt_ci(j.metric("max_obstacle_speed_100"))]
            if preset == "setup3":
                via = sum(passes_through(t, gap) and bool(t.get("reaches_goal")) for t in tr)
                row.insert(6, f"{via}/{len(tr)}")
            rows.append(row)
        md.append(f"### {title}\n\nLevel 1, {_seeds_text(jobs)}. The thesis gives no numbers "
                  "here, only traces and goal profiles; its claims are checked below.\n\n"
                  + md_table(headers, rows, "l"))
        console.append(rich_table(title, headers, rows))
        f = fig_paths(jobs, [f"κ = {j.get('kappa'):g}" for j in jobs], figdir / f"{preset}_paths.png",
                      title, mark=gap if preset == "setup3" else None)
        if f:
            figs.append(f)
        c = fig_curves(jobs, [f"κ = {j.get('kappa'):g}" for j in jobs],
                       figdir / f"{preset}_curves.png", title, family=True)
        if c:
            figs.append(c)
    return "\n".join(md), figs, console


def thesis_kappa(ctx: ThesisContext, figdir: Path) -> tuple[str, list[Path], list[Any]]:
    """Fig. 7.8: the κ trade-off of level 1 on setup 1."""
    jobs = [j for j in ctx.jobs["kappa_tradeoff"] if str(j.get("level")) == "1"]
    if len(jobs) < 2:
        return "### Fig. 7.8: the κ trade-off\n\nnot run\n", [], []
    sec = kappa_section(jobs, ["kappa"], figdir)
    md = ("### Fig. 7.8: the κ trade-off — §7.2 (paper §IV.A, Fig. 14)\n\n"
          f"Level 1 on setup 1, {_seeds_text(jobs)}. The thesis' figure did not survive, so only "
          "its claims are compared (below). On setup 1 the largest |P_act| is 17.46 (18.56 for a "
          "partly discovered belief), so a larger κ never fires and is level 4; from the runs "
          f"themselves: {same_text(distinct_kappa_jobs(ctx)[1])}.\n\n")
    md += sec.md.split("\n", 2)[2] if sec else ""
    figs = []
    if sec:
        keep = {"kappa_tradeoff.png", "kappa_metrics.png", "kappa_curves.png"}
        figs = [f for f in sec.figures if f.name in keep]
    return md, figs, (sec.console if sec else [])


def absolute_md(ctx: ThesisContext) -> str:
    """How far the toolkit's absolute numbers are from the thesis' (always: a disagreement)."""
    out = ["- **Absolute numbers.** The shapes above are what the reconstruction can reproduce; "
           "the numbers themselves mostly do not match"]
    t = ctx.thesis["table7_1"]
    parts = []
    for m, head in t["columns"].items():
        ratios, inside, n = [], 0, 0
        for r in t["rows"]:
            j = find_job(ctx.jobs["table7_1"], r["match"])
            if j is None or j.metric(m)["mean"] is None:
                continue
            n += 1
            inside += bool(in_ci(r["values"][m], j.metric(m)))
            if r["values"][m]:
                ratios.append(j.metric(m)["mean"] / r["values"][m])
        if n:
            parts.append(f"{head}: toolkit/thesis {fnum(min(ratios))}–{fnum(max(ratios))}, "
                         f"{inside}/{n} thesis values inside the toolkit's interval")
    if parts:
        out.append(" (Table 7.1 — " + "; ".join(parts) + ")")
    t2 = ctx.thesis["table7_2"]
    _, _, cells = tau_q_grid(ctx.jobs["table7_2"]) if ctx.jobs["table7_2"] else ([], [], {})
    if cells:
        rat = []
        for ti, tv in enumerate(t2["tau"]):
            for qi, qv in enumerate(t2["q"]):
                j = cells.get((float(tv), float(qv)))
                if j is not None and j.metric("safmet")["mean"] is not None:
                    rat.append(j.metric("safmet")["mean"] / t2["safmet"][ti][qi])
        if rat:
            out.append(f"; Table 7.2's safmet is {fnum(min(rat))}–{fnum(max(rat))} times the thesis'")
    out.append(". Why is not known: the maps are reconstructions, α and γ are not in the thesis, "
               "and the thesis does not say how its per-episode speeds were averaged. One hint: "
               "the thesis' \"max number\" columns are all integers (1, 1, 2, 2, 5; 26, 23, 28, 28, "
               "23), and its κ = 0 row pairs max number 1 with max velocity 0.097. As maxima of "
               "100-episode means (docs/model.md §7) that is implausible: every hit has speed ≥ 1, so a "
               "block's mean speed is at least the share of its episodes with a hit; 0.097 allows "
               "hits in at most ~10% of the episodes, which would then need ~10 hits each to average "
               "one per episode. They read more like maxima of per-episode counts; those are in "
               "the table below.\n")
    rows = []
    for r in t["rows"]:
        j = find_job(ctx.jobs["table7_1"], r["match"])
        ep = j.episodes() if j else None
        if not ep:
            continue
        mx = lambda k: seed_series_metric(np.asarray(ep[k], float).max(axis=1), k)  # noqa: E731, B023 (used at once)
        rows.append([r["label"], thesis_num(r["values"]["max_obstacle_hits_100"]),
                     fmt_ci(mx("obstacle_hits")), thesis_num(r["values"]["max_wall_hits_100"]),
                     fmt_ci(mx("wall_hits"))])
    if rows:
        out.append("\n  Table 7.1's \"max number\" read as the largest number of hits in one "
                   "episode (toolkit: per seed the max over its 2500 episodes, then mean ± 95%):\n\n"
                   + "\n".join("  " + ln for ln in md_table(
                       ["level", "obstacle — thesis", "obstacle — toolkit, max per episode",
                        "wall — thesis", "wall — toolkit, max per episode"], rows, "l").splitlines())
                   + "\n")
    return "".join(out)
