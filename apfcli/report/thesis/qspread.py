"""What the thesis' numbers say about its implementation: Table 7.2's spread over q.

In apf's level 3b the term q·P(s) cancels in the softmax (docs/model.md §6.4), so every q
column of a τ row is the same run. The thesis' Table 7.2 differs between its q columns. If
its 3b had cancelled q too, the six cells of a τ row would be six 4-run means (§7.3: "run in
the simulation four times") of one experiment, and they would spread as much as a 4-run mean
does. This section measures that spread by resampling apf's seeds and sets the thesis'
beside it; asks whether the thesis' q-ordering is shared between τ rows (Kendall's W), as an
effect of q would be; checks the one configuration the thesis reports twice; and tests which
action-dependent variants apf can run (preset table7_2_variants: level 3s, 3b with the Pnet
boost, 3b_pbrs) give a q-dependence of the thesis' size and shape — by the spread of their
4-run means and by Spearman's ρ of their cells with the thesis' (all cells, and within τ rows).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ...figures.canvas import heading, new_figure, save_figure, styled, top_margin
from ...figures.style import PRINT_WIDTH_IN
from ...measure.stats import kendall_w, spearman_test, spread_of_cell_means
from ..jobs import Job
from ..numbers import fnum
from ..render import md_table
from ..sections.tau_q import q_invariance, tau_q_grid
from .context import ALPHA, ThesisContext, fp, p_equals
from .qpower import EXP_UNDERFLOW, effect_for, underflow_grid, unshrunk, w_power

METRICS = ("r_avg", "safmet")
# safmet's scale differs between the thesis and apf (apf's is several times the thesis', see
# "Absolute numbers"), so its spread is compared relative to the row's mean; r_avg's units
# (the same reward table) compare as they are
RELATIVE = {"r_avg": False, "safmet": True}
VARIANTS = "table7_2_variants"


def variant_label(j: Job) -> str:
    """A variant's name: its level, and its Pnet boost where it has one."""
    boost = float(j.get("level.pnet_boost") or 0.0)
    return str(j.get("level")) + (f" + Pnet boost {boost:g}" if boost > 0 else "")


def grids(ctx: ThesisContext) -> list[tuple[str, list, list, dict]]:
    """(label, taus, qs, cells) of apf's 3b (table7_2) and of every variant run."""
    out = []
    if ctx.jobs.get("table7_2"):
        out.append(("3b",) + tau_q_grid(ctx.jobs["table7_2"]))
    by: dict[str, list[Job]] = {}
    for j in ctx.jobs.get(VARIANTS, []):
        by.setdefault(variant_label(j), []).append(j)
    for lab, js in by.items():
        out.append((lab,) + tau_q_grid(js))
    return out


def thesis_grid(ctx: ThesisContext, m: str) -> dict[tuple[float, float], float]:
    """The thesis' Table 7.2 for metric m: {(τ, q): value}."""
    t = ctx.thesis["table7_2"]
    return {(float(tv), float(qv)): t[m][i][k] for i, tv in enumerate(t["tau"])
            for k, qv in enumerate(t["q"])}


def _per_seed(j: Job, m: str) -> list[float]:
    return [float(v) for v in j.metric(m).get("per_seed") or [] if v is not None]


def size(taus, qs, cells, th: dict, m: str, runs: int) -> list[dict[str, Any]]:
    """Per τ row: the thesis' spread over q (standard deviation; over the row's mean where
    RELATIVE), and that of a row of `runs`-run means of these cells by resampling each
    cell's seeds (median and central 95%), with the share of draws at least the thesis'."""
    rel = RELATIVE[m]
    out = []
    for t in taus:
        row = [q for q in qs if (t, q) in cells and (t, q) in th]
        if len(row) < 2:
            continue
        tv = np.array([th[(t, q)] for q in row], float)
        ts = float(tv.std(ddof=1) / (abs(tv.mean()) if rel else 1.0))
        vals = [_per_seed(cells[(t, q)], m) for q in row]
        null = spread_of_cell_means(vals, runs, relative=rel)
        null = null[np.isfinite(null)]
        if not len(null):
            continue
        # sensitivity: the same null without the bootstrap's (n−1)/n shrinkage of the variance
        wide = spread_of_cell_means([unshrunk(v) for v in vals], runs, relative=rel)
        wide = wide[np.isfinite(wide)]
        med, lo, hi = (float(np.quantile(null, x)) for x in (0.5, 0.025, 0.975))
        out.append({"tau": t, "thesis_sd": ts, "median": med, "lo": lo, "hi": hi,
                    "ratio": ts / med if med > 0 else math.inf,
                    "p": float((np.count_nonzero(null >= ts) + 1) / (len(null) + 1)),
                    "p_unshrunk": float((np.count_nonzero(wide >= ts) + 1) / (len(wide) + 1))
                    if len(wide) else float("nan"),
                    "inside": lo <= ts <= hi})
    return out


def spread_name(m: str) -> str:
    """What the spread of metric m is."""
    return "SD / mean" if RELATIVE[m] else "SD"


def shape(taus, qs, cells, th: dict, m: str) -> dict[str, float]:
    """Spearman's ρ of the cells' means with the thesis' (all cells; within τ rows, i.e.
    permuted within rows only) with one-sided p-values, and Kendall's W of the cells' q
    ordering over the τ rows."""
    keys = [(t, q) for t in taus for q in qs if (t, q) in cells and (t, q) in th]
    mine = [cells[k].metric(m)["mean"] for k in keys]
    theirs = [th[k] for k in keys]
    if len(keys) < 3 or any(v is None for v in mine):
        return {}
    rho, p = spearman_test(mine, theirs, "greater")
    rho_w, p_w = spearman_test(mine, theirs, "greater", strata=[k[0] for k in keys])
    full = all((t, q) in cells for t in taus for q in qs)
    w, pw = (kendall_w([[cells[(t, q)].metric(m)["mean"] for q in qs] for t in taus])
             if full else (float("nan"), float("nan")))
    return {"rho": rho, "p": p, "rho_within": rho_w, "p_within": p_w, "w": w, "p_w": pw}


def _rho(rho: float | None, p: float | None) -> str:
    """ρ (p), or why there is none: the variant's cells do not vary within a τ row."""
    if rho is None or (isinstance(rho, float) and math.isnan(rho)):
        return "— (no q-dependence)"
    return f"{rho:.2f} ({fp(p)})"


def _rng(v: list[float]) -> str:
    v = [x for x in v if x is not None and math.isfinite(x)]
    if not v:
        return "—"
    return f"{min(v):.1f}–{max(v):.1f}×" if len(v) > 1 else f"{v[0]:.1f}×"


def _twice(ctx: ThesisContext, runs: int) -> tuple[str, float | None] | None:
    """The configuration the thesis reports twice (3b, τ = 5, q = 40: Table 7.1 and 7.2)
    against how far apart two estimates of it are by apf's seeds: (text, p of two
    `runs`-run means that far apart; None where Table 7.1's value may be a copy)."""
    row = next((r for r in ctx.thesis["table7_1"]["rows"] if r["key"] == "L3b"), None)
    if row is None:
        return None
    tau, q = float(row["match"]["tau"]), float(row["match"]["q"])
    t = ctx.thesis["table7_2"]
    try:
        v72 = t["r_avg"][[float(x) for x in t["tau"]].index(tau)][[float(x) for x in t["q"]].index(q)]
    except ValueError:
        return None
    cells = tau_q_grid(ctx.jobs.get("table7_2", []))[2] if ctx.jobs.get("table7_2") else {}
    j = cells.get((tau, q))
    if j is None:
        return None
    v = np.asarray(_per_seed(j, "r_avg"))
    gap = abs(row["values"]["r_avg"] - v72)
    rng = np.random.default_rng(0)
    n = 20000
    a = v[rng.integers(0, len(v), size=(n, runs))].mean(1)
    b = v[rng.integers(0, len(v), size=(n, runs))].mean(1)
    one = v[rng.integers(0, len(v), size=n)]
    p4 = (np.count_nonzero(np.abs(a - b) >= gap) + 1) / (n + 1)
    p1 = (np.count_nonzero(np.abs(one - b) >= gap) + 1) / (n + 1)
    return (f"The thesis reports one configuration twice: 3b with τ = {tau:g}, q = {q:g} has "
            f"r_avg {fnum(row['values']['r_avg'])} in Table 7.1 and {fnum(v72)} in Table 7.2, "
            f"{gap:.1f} apart. By apf's seeds of that configuration (per-seed r_avg SD "
            f"{float(np.std(v, ddof=1)):.1f}), two {runs}-run means differ by that much with "
            f"probability {p_equals(p4)}, one run and a {runs}-run mean with {p_equals(p1)} (Table "
            "7.1's number of runs is not stated)." + _artefact(ctx, row)), \
        None if _artefact(ctx, row) else float(p4)


def _artefact(ctx: ThesisContext, row: dict) -> str:
    """Whether Table 7.1's value of the twice-reported configuration sits suspiciously close
    to another row's (a possible copy in the thesis' table, which would void the comparison)."""
    v = row["values"]["r_avg"]
    near = [r for r in ctx.thesis["table7_1"]["rows"] if r is not row
            and abs(r["values"]["r_avg"] - v) <= 0.001 * abs(v)]
    if not near:
        return ""
    return (" Caution: Table 7.1's " + fnum(v) + " lies within 0.1% of its row "
            + ", ".join(f"{r['label']} ({fnum(r['values']['r_avg'])})" for r in near)
            + ", which may be a transcription artefact of the thesis' table; if it is, this "
            "comparison says nothing about the thesis' noise, and the conclusion below does "
            "not rest on it.")


def qspread_section(ctx: ThesisContext, figdir: Path) -> tuple[str, list[Path], dict[str, Any]]:
    """The section's Markdown, its figure and its numbers (also for claims.json's neighbours)."""
    head = "\n## What the thesis' numbers say about its implementation\n\n"
    gs = grids(ctx)
    if not gs or gs[0][0] != "3b":
        return head + "Not measured: the table7_2 preset did not run.\n", [], {}
    runs = int(ctx.thesis["table7_2"].get("runs_per_cell", 4))
    label, taus, qs, cells = gs[0]
    inv = q_invariance(taus, qs, cells)
    same = bool(inv) and all(r["identical"] for r in inv)
    same_txt = ("every q column of every τ row is the same run" if same else
                "the q columns are NOT all the same run")
    md = [head, f"In apf's level 3b the term q·P(s) is the same for every action and cancels in the "
          f"softmax (docs/model.md §6.4): {same_txt} "
          f"(checked bit for bit above). The thesis' Table 7.2 differs between its q columns. Had "
          f"its 3b cancelled q as well, the six cells of a τ row would be six {runs}-run means "
          f"(§7.3) of one experiment, spread as much as a {runs}-run mean is. Below, that spread "
          f"is measured by resampling apf's seeds ({runs} runs drawn with replacement from each "
          f"cell's seeds, 20 000 times, a fixed generator), and the thesis' beside it.\n"]
    data: dict[str, Any] = {"runs": runs, "metrics": {}}
    sizes = {}
    for m in METRICS:
        th = thesis_grid(ctx, m)
        rows = size(taus, qs, cells, th, m, runs)
        sizes[m] = rows
        dig = 3 if RELATIVE[m] else 1
        sn = spread_name(m)
        md.append(f"**{m}** (spread: {sn} of the row's cells)\n\n" + md_table(
            ["τ", f"thesis: {sn} over q", f"apf 3b, a row of {runs}-run means: {sn}, median [95%]",
             "thesis / median", "p (at least the thesis')", "p, unshrunk null"],
            [[f"{r['tau']:g}", f"{r['thesis_sd']:.{dig}f}",
              f"{r['median']:.{dig}f} [{r['lo']:.{dig}f}, {r['hi']:.{dig}f}]",
              f"{r['ratio']:.1f}×", fp(r["p"]), fp(r["p_unshrunk"])] for r in rows], "l"))
    md.append(
        "The thesis' spread over q is "
        + " and ".join(f"{_rng([r['ratio'] for r in sizes[m]])} the spread apf's seed noise gives "
                       f"a row of {runs}-run means for {m} ({sum(r['p'] < ALPHA for r in sizes[m])}"
                       f"/{len(sizes[m])} τ rows beyond it, p < {ALPHA:g})" for m in METRICS)
        + ". safmet's spread is taken relative to the row's mean because its scale differs "
          "between the thesis and apf. The comparison assumes that the thesis' runs varied from "
          "one seed to the next as much as apf's do on the reconstructed map (docs/model.md "
          "§1.4); runs that varied as many times more would show this spread with q "
          "cancelling. Two limits of that null: resampling n seeds with replacement gives a "
          "variance (n − 1)/n of the seeds' own, so the last column repeats the test with the "
          "per-seed values spread by √(n/(n − 1)) (" + " and ".join(
              f"{sum(r['p_unshrunk'] < ALPHA for r in sizes[m])}/{len(sizes[m])} rows beyond it "
              f"for {m}" for m in METRICS) + "); and apf's seed noise comes from apf's own "
          "performance level on the reconstructed map, not the thesis' (its r_avg differs), so "
          "the null is the noise of another regime and the ratios are a comparison, not a "
          "measurement of the thesis' noise.\n")
    twice = _twice(ctx, runs)
    if twice:
        md.append(twice[0] + "\n")
    t72 = ctx.thesis["table7_2"]
    tw = {m: kendall_w(t72[m]) for m in METRICS}
    md.append("An effect of q would order the q columns alike in every τ row; the thesis' rows do "
              "not: Kendall's W of its q-ordering over the five τ rows is "
              + ", ".join(f"{tw[m][0]:.2f} for {m} ({p_equals(tw[m][1])}, W = 0 no agreement, "
                          "1 the same order in every row)" if i == 0 else
                          f"{tw[m][0]:.2f} for {m} ({p_equals(tw[m][1])})"
                          for i, m in enumerate(METRICS)) + ".\n")
    md.append(_power_md(t72, sizes, data))
    md.append(_underflow_md(ctx, cells, taus, qs, data))
    # the variants
    rows_md, verdicts = [], {}
    for lab, vt, vq, vc in gs:
        per = {}
        for m in METRICS:
            th = thesis_grid(ctx, m)
            sz = size(vt, vq, vc, th, m, runs)
            sh = shape(vt, vq, vc, th, m)
            per[m] = {"size": sz, "shape": sh,
                      "size_ok": bool(sz) and all(r["inside"] for r in sz),
                      "shape_ok": bool(sh) and sh["rho_within"] > 0 and sh["p_within"] < ALPHA}
            rows_md.append([lab, m, f"{sum(r['inside'] for r in sz)}/{len(sz)}",
                            _rng([r["ratio"] for r in sz]),
                            f"{sh.get('rho', float('nan')):.2f} ({fp(sh.get('p'))})",
                            _rho(sh.get("rho_within"), sh.get("p_within")),
                            f"{sh.get('w', float('nan')):.2f} ({fp(sh.get('p_w'))})"])
        verdicts[lab] = per
        data["metrics"][lab] = per
    md.append("\n**Which variant gives the thesis' q-dependence?** Each variant over the whole "
              "Table 7.2 grid (3b: preset table7_2; the others: preset table7_2_variants, "
              f"{_seeds(ctx)}). *Size*: in how many τ rows the thesis' spread over q (as above) "
              f"lies inside the central 95% of the spread a row of this variant's {runs}-run means "
              "has (resampled as above), and the thesis' spread over that median. *Shape*: Spearman's ρ of the "
              "variant's cell means with the thesis' cells over all 30 cells (mostly the τ "
              "trend) and within τ rows (ranked and permuted within rows only: the q-shape), one-sided "
              "p-values; Kendall's W of the variant's own q-ordering over the τ rows.\n\n"
              + md_table(["variant", "metric", "size: τ rows matched", "thesis / median",
                          "ρ, all cells (p)", "ρ within τ rows (p)", "W of its q-ordering (p)"],
                         rows_md, "ll"))
    md.append(_conclusion(verdicts, sizes, tw, twice[1] if twice else None,
                          (data.get("w_power") or {}).get("effect_80")) + "\n")
    figs = [_figure(gs, ctx, runs, figdir)] if figdir else []
    data["thesis_w"] = {m: {"w": tw[m][0], "p": tw[m][1]} for m in METRICS}
    data["thesis_vs_3b"] = sizes
    return "\n".join(md), [f for f in figs if f], data


def _power_md(t72: dict, sizes: dict, data: dict) -> str:
    """What W over the thesis' τ × q table could have seen: its power against a q-effect."""
    m, k = len(t72["tau"]), len(t72["q"])
    pw = w_power(m, k, ALPHA)
    f80 = effect_for(pw)
    data["w_power"] = {"rows": m, "columns": k, "power": pw, "effect_80": f80}
    th_sd = {}
    for x in METRICS:  # the thesis' spread within its rows, on the scale the spreads above use
        a = np.asarray(t72[x], float)
        sd = a.std(axis=1, ddof=1) / (np.abs(a.mean(axis=1)) if RELATIVE[x] else 1.0)
        th_sd[x] = float(np.median(sd))
    apf_sd = {x: float(np.median([r["median"] for r in sizes[x]])) if sizes[x] else float("nan")
              for x in METRICS}
    rel = {x: "" if not RELATIVE[x] else " (relative to the row mean)" for x in METRICS}
    txt = (f"**What W could have seen.** A non-significant W is evidence against a q-effect only "
           f"as far as W can detect one. By simulation (a {m} × {k} table, each cell a column "
           f"effect plus noise, the column effects evenly spaced over q's ranks; 4 000 "
           "tables per size, the null of W from 20 000 random tables), W's power at "
           f"α = {ALPHA:g} is " + ", ".join(f"{p['power']:.0%} at a column-effect SD of "
                                             f"{p['effect']:g}× the cell noise" for p in pw) + ". ")
    if f80 is None:
        return txt + "W reaches 80% power at none of these sizes.\n"
    return txt + (f"So W detects, 4 times in 5, only q-effects whose SD over the q columns is at "
                  f"least {f80:g}× the noise of a cell. With the noise of a cell as large as apf's "
                  f"4-run means (the medians above: " + ", ".join(
                      f"{apf_sd[x]:.4g} for {x}{rel[x]}" for x in METRICS)
                  + "), that is a q-effect SD of about " + ", ".join(
                      f"{f80 * apf_sd[x]:.4g} for {x}" for x in METRICS)
                  + "; with the noise as large as the thesis' own spread within its rows (if q "
                  "had no effect, all of that spread would be noise: " + ", ".join(
                      f"{th_sd[x]:.4g} for {x}{rel[x]}" for x in METRICS)
                  + "), " + ", ".join(f"{f80 * th_sd[x]:.4g}" for x in METRICS)
                  + ". A q-effect smaller than that would likely give the W the thesis' table "
                  "shows: the non-significant W does not rule one out.\n")


def _world_of(j: Job):
    """The world a job ran in, rebuilt from its recorded config and map (None if it cannot be)."""
    try:
        from omegaconf import OmegaConf

        from ...run.training import world_from_config
        cfg = OmegaConf.create(j.summary["config"])
        cfg.setup.map = list(j.summary["world"]["map"])
        cfg.setup.path = None
        return world_from_config(cfg), float(cfg.gamma)
    except Exception:  # noqa: BLE001 — a job without a full config (an in-memory test job)
        return None


def _underflow_md(ctx: ThesisContext, cells: dict, taus, qs, data: dict) -> str:
    """The thesis' softmax as Eq. 7.3 writes it, without subtracting the largest logit."""
    head = ("**A second way q could act: underflow.** Eq. 7.3 writes 3b's softmax as "
            "exp(Q/τ + q·P(s)) / Σ_b exp(Q_b/τ + q·P(s)). Evaluated as written, without "
            "subtracting the largest logit (as a plain MATLAB `exp` would), a logit below "
            f"{EXP_UNDERFLOW:g} gives exp = 0 in double precision; where every action's logit is "
            "below it the ratio is 0/0, and where the largest ones are, the distribution is "
            "wrong — and q·P(s) is what pushes them there, so q would act after all. ")
    built = next((w for w in (_world_of(j) for j in cells.values()) if w is not None), None)
    if built is None:
        return head + ("Not computed: the runs record no config to rebuild their world from.\n")
    world, gamma = built
    ug = underflow_grid(world, gamma, taus, qs)
    data["underflow"] = {"p_min": ug["p_min"], "q_star_range": ug["q_range"],
                         "cells": {src: {f"{t:g},{q:g}": v for (t, q), v in c.items()}
                                   for src, c in ug["cells"].items()}}
    rows = []
    for src, c in ug["cells"].items():
        for t in taus:
            rows.append([src, f"{t:g}"] + [f"{c[(float(t), float(q))]['off']:.1%}" for q in qs])
    hit = sorted({q for c in ug["cells"].values() for (t, q), v in c.items() if v["off"] > 0})
    clean = [q for q in qs if q not in hit]
    prediction = (f"Only the q = {', '.join(f'{q:g}' for q in hit)} column(s) could then differ from q = 0, "
            "and only in the cells where the share is above 0" if hit else
            "No cell of the grid is affected")
    return (head + f"On this map P(s) goes down to {ug['p_min']:g} at a free cell and Q* lies in "
            f"[{ug['q_range'][0]:.4g}, {ug['q_range'][1]:.4g}]; the table gives, for every cell of "
            "the grid, the share of the free states at which the softmax evaluated that way is "
            "undefined or off by more than 10⁻³ in total variation, with the Q-table of a run's "
            "start (all 0) and of its end (Q*, where learning converges):\n\n"
            + md_table(["Q-table", "τ \\ q"] + [f"{q:g}" for q in qs], rows, "ll")
            + f"\n{prediction}. " + _underflow_reading(ctx, hit, clean)
            + " (A learned Q-table need not lie between these two; where its values are far "
            "below both, the window of max_a Q/τ in which q changes the outcome is "
            f"[{EXP_UNDERFLOW:g} − q·|P|, {EXP_UNDERFLOW:g}], {-ug['p_min']:g} wide at q = 1.)\n")


def _underflow_reading(ctx: ThesisContext, hit: list, clean: list) -> str:
    """What the underflow prediction says about the thesis' own q columns."""
    th = thesis_grid(ctx, "r_avg")
    differ = sorted({q for (t, q), v in th.items() if q > 0 and (t, 0.0) in th and v != th[(t, 0.0)]})
    unexplained = [q for q in differ if q in clean]
    if not unexplained:
        return ("Every q column in which the thesis' Table 7.2 differs from q = 0 is one where "
                "underflow predicts a difference: it could be the mechanism.")
    return ("The thesis' Table 7.2 differs from q = 0 also at q = "
            + ", ".join(f"{q:g}" for q in unexplained) + ", where underflow predicts no "
            "difference: on this map and these rewards, underflow cannot be what makes those "
            "columns differ" + (f", though it may add to q = {', '.join(f'{q:g}' for q in hit)}"
                                if hit else "") + ".")


def _seeds(ctx: ThesisContext) -> str:
    js = ctx.jobs.get(VARIANTS, [])
    if not js:
        return "not run"
    return f"{'/'.join(str(n) for n in sorted({len(j.seeds) for j in js}))} seeds per cell"


def _conclusion(verdicts: dict, sizes: dict, tw: dict, p_twice: float | None,
                f80: float | None = None) -> str:
    """The plain conclusion, from the numbers above."""
    full = [v for v, per in verdicts.items() if v != "3b"
            and all(per[m]["size_ok"] and per[m]["shape_ok"] for m in METRICS)]
    part = [v for v, per in verdicts.items() if v != "3b" and v not in full
            and any(per[m]["size_ok"] and per[m]["shape_ok"] for m in METRICS)]
    run = [v for v in verdicts if v != "3b"]
    noise_w = all(tw[m][1] >= ALPHA for m in METRICS)
    big = all(any(r["p"] < ALPHA for r in sizes[m]) for m in METRICS)
    out = ["**Conclusion.** "]
    if not run:
        out.append("The variants were not run (preset table7_2_variants), so only the comparison "
                   "with apf's 3b stands. ")
    if full:
        out.append(f"{', '.join(full)} gives a q-dependence of the thesis' size and shape in both "
                   "metrics; the thesis' numbers are consistent with an action-dependent 3b of that "
                   "kind rather than the 3b its equations describe (a match, not a proof).")
        return "".join(out)
    if run:
        out.append(f"None of the variants ({', '.join(run)}) gives a q-dependence of the thesis' "
                   "size and shape in both metrics"
                   + (f" ({', '.join(part)} in one of them)" if part else "") + ". ")
    ordered = [v for v in run if any(verdicts[v][m]["shape"].get("p_w", 1.0) < ALPHA
                                     for m in METRICS)]
    ratio = _rng([r["ratio"] for r in sizes["r_avg"]])
    if big and noise_w:
        out.append(f"The thesis' spread over q is larger than apf's seed noise gives ({ratio} for "
                   "r_avg), but it has no shape: its τ rows do not agree on which q is better "
                   f"(Kendall's W {tw['r_avg'][0]:.2f} for r_avg, {tw['safmet'][0]:.2f} for safmet, "
                   "neither significant), as they would if q acted"
                   + (f"; where q acts here ({', '.join(ordered)}), the τ rows do agree on it "
                      "(their W above)" if ordered else "")
                   + ". That is the signature of run-to-run noise larger than apf's"
                   + (f", and the thesis' two values of one configuration, where q plays no part, "
                      f"differ by more than apf's seed noise allows too ({p_equals(p_twice)})"
                      if p_twice is not None and p_twice < ALPHA else "")
                   + ". The numbers are consistent with the thesis having run 3b as its equations "
                   "say, with q cancelling, and with runs that varied from one seed to the next more "
                   f"than apf's do on the reconstructed map (about {ratio} as much, for r_avg). They "
                   "do not show an effect of q; they do not rule out one smaller than W can detect "
                   + (f"(a column SD below about {f80:g}× the cell noise, above)" if f80 else
                      "(its power, above)") + ".")
    elif big:
        out.append("The thesis' spread over q is larger than apf's seed noise allows and its τ rows "
                   "agree on the q-ordering: the numbers point to q acting in its implementation, "
                   "in a way none of the variants here reproduces.")
    else:
        out.append("The thesis' spread over q is within what apf's seed noise allows: it is "
                   "consistent with 3b as written, q cancelling (and cannot show a q-effect "
                   "smaller than that noise).")
    return "".join(out)


@styled
def _figure(gs, ctx: ThesisContext, runs: int, figdir: Path) -> Path | None:
    """Per τ row and variant: the SD a row of 4-run means has (median, central 95%), and the
    thesis' SD over q, for r_avg and safmet."""
    w, h = PRINT_WIDTH_IN, 4.3  # two panels, the key in a row under them
    fig = new_figure(w, h, left=0.75 / w, right=1 - 0.12 / w, bottom=0.95 / h,
                     top=top_margin(h, 0.15), wspace=0.4)
    for i, m in enumerate(METRICS):
        ax = fig.add_subplot(1, 2, i + 1)
        th = thesis_grid(ctx, m)
        dodge = 0.8 / max(1, len(gs))  # each variant's bars side by side in a τ row
        for g, (lab, taus, qs, cells) in enumerate(gs):
            rows = size(taus, qs, cells, th, m, runs)
            x = np.arange(len(rows)) + (g - (len(gs) - 1) / 2) * dodge
            med = np.array([r["median"] for r in rows])
            err = np.array([[r["median"] - r["lo"] for r in rows], [r["hi"] - r["median"] for r in rows]])
            ax.errorbar(x, med, yerr=err, fmt="o", ms=4, capsize=2, label=lab)
            if g == 0:
                ts = [r["thesis_sd"] for r in rows]
                ax.plot(np.arange(len(rows)), ts, "kD", ms=6, label="thesis")
                ax.set_xticks(np.arange(len(rows)), [f"τ = {r['tau']:g}" for r in rows])
        ax.set_ylabel(f"{spread_name(m)} of {m}\nover the q columns")
        ax.set_title(f"{m}: spread over q in each τ row")
        ax.grid(alpha=0.3)
        if i == 1:
            fig.legend(handles=ax.get_legend_handles_labels()[0], loc="lower left", ncol=4,
                       bbox_to_anchor=(0.1 / w, 0.02), frameon=False)
    heading(fig, "Table 7.2's spread over q", f"the thesis (◆), and rows of {runs}-run means of "
            "each variant by resampling its seeds (median, central 95%)")
    return save_figure(fig, figdir / "table7_2_qspread.png")
