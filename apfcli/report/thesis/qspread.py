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
from typing import Any, Optional

import numpy as np

from ...figures.canvas import new_figure, save_figure
from ...measure.stats import kendall_w, spearman_test, spread_of_cell_means
from ..jobs import Job
from ..numbers import fnum
from ..render import md_table
from ..sections.tau_q import q_invariance, tau_q_grid
from .context import ALPHA, ThesisContext, fp, pe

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
        null = spread_of_cell_means([_per_seed(cells[(t, q)], m) for q in row], runs,
                                    relative=rel)
        null = null[np.isfinite(null)]
        if not len(null):
            continue
        med, lo, hi = (float(np.quantile(null, x)) for x in (0.5, 0.025, 0.975))
        out.append({"tau": t, "thesis_sd": ts, "median": med, "lo": lo, "hi": hi,
                    "ratio": ts / med if med > 0 else math.inf,
                    "p": float((np.count_nonzero(null >= ts) + 1) / (len(null) + 1)),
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


def _rho(rho: Optional[float], p: Optional[float]) -> str:
    """ρ (p), or why there is none: the variant's cells do not vary within a τ row."""
    if rho is None or (isinstance(rho, float) and math.isnan(rho)):
        return "— (no q-dependence)"
    return f"{rho:.2f} ({fp(p)})"


def _rng(v: list[float]) -> str:
    v = [x for x in v if x is not None and math.isfinite(x)]
    if not v:
        return "—"
    return f"{min(v):.1f}–{max(v):.1f}×" if len(v) > 1 else f"{v[0]:.1f}×"


def _twice(ctx: ThesisContext, runs: int) -> Optional[tuple[str, float]]:
    """The configuration the thesis reports twice (3b, τ = 5, q = 40: Table 7.1 and 7.2)
    against how far apart two estimates of it are by apf's seeds: (text, p of two
    `runs`-run means that far apart)."""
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
            f"probability {pe(p4)}, one run and a {runs}-run mean with {pe(p1)} (Table "
            "7.1's number of runs is not stated)."), float(p4)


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
             "thesis / median", "p (at least the thesis')"],
            [[f"{r['tau']:g}", f"{r['thesis_sd']:.{dig}f}",
              f"{r['median']:.{dig}f} [{r['lo']:.{dig}f}, {r['hi']:.{dig}f}]",
              f"{r['ratio']:.1f}×", fp(r["p"])] for r in rows], "l"))
    md.append(
        "The thesis' spread over q is "
        + " and ".join(f"{_rng([r['ratio'] for r in sizes[m]])} the spread apf's seed noise gives "
                       f"a row of {runs}-run means for {m} ({sum(r['p'] < ALPHA for r in sizes[m])}"
                       f"/{len(sizes[m])} τ rows beyond it, p < {ALPHA:g})" for m in METRICS)
        + ". safmet's spread is taken relative to the row's mean because its scale differs "
          "between the thesis and apf. The comparison assumes that the thesis' runs varied from "
          "one seed to the next as much as apf's do on the reconstructed map (docs/model.md "
          "§1.4); runs that varied as many times more would show this spread with q "
          "cancelling.\n")
    twice = _twice(ctx, runs)
    if twice:
        md.append(twice[0] + "\n")
    t72 = ctx.thesis["table7_2"]
    tw = {m: kendall_w(t72[m]) for m in METRICS}
    md.append("An effect of q would order the q columns alike in every τ row; the thesis' rows do "
              "not: Kendall's W of its q-ordering over the five τ rows is "
              + ", ".join(f"{tw[m][0]:.2f} for {m} ({pe(tw[m][1])}, W = 0 no agreement, "
                          "1 the same order in every row)" if i == 0 else
                          f"{tw[m][0]:.2f} for {m} ({pe(tw[m][1])})"
                          for i, m in enumerate(METRICS)) + ".\n")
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
    md.append(_conclusion(verdicts, sizes, tw, twice[1] if twice else None) + "\n")
    figs = [_figure(gs, ctx, runs, figdir)] if figdir else []
    data["thesis_w"] = {m: {"w": tw[m][0], "p": tw[m][1]} for m in METRICS}
    data["thesis_vs_3b"] = sizes
    return "\n".join(md), [f for f in figs if f], data


def _seeds(ctx: ThesisContext) -> str:
    js = ctx.jobs.get(VARIANTS, [])
    if not js:
        return "not run"
    return f"{'/'.join(str(n) for n in sorted({len(j.seeds) for j in js}))} seeds per cell"


def _conclusion(verdicts: dict, sizes: dict, tw: dict, p_twice: Optional[float]) -> str:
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
                   "metrics; the thesis most likely ran an action-dependent 3b of that kind, not the "
                   "3b its equations describe.")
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
                      f"differ by more than apf's seed noise allows too ({pe(p_twice)})"
                      if p_twice is not None and p_twice < ALPHA else "")
                   + ". Most likely the thesis ran 3b as its equations say, with q cancelling, and "
                   "its runs varied from one seed to the next more than apf's do on the "
                   f"reconstructed map (about {ratio} as much, for r_avg); its differences between "
                   "q columns are then not an effect of q.")
    elif big:
        out.append("The thesis' spread over q is larger than apf's seed noise allows and its τ rows "
                   "agree on the q-ordering: q most likely acted in its implementation, in a way "
                   "none of the variants here reproduces.")
    else:
        out.append("The thesis' spread over q is within what apf's seed noise allows: it is "
                   "consistent with 3b as written, q cancelling.")
    return "".join(out)


def _figure(gs, ctx: ThesisContext, runs: int, figdir: Path) -> Optional[Path]:
    """Per τ row and variant: the SD a row of 4-run means has (median, central 95%), and the
    thesis' SD over q, for r_avg and safmet."""
    fig = new_figure(11.5, 4.0, left=0.07, right=0.8, bottom=0.14, top=0.86, wspace=0.3)
    for i, m in enumerate(METRICS):
        ax = fig.add_subplot(1, 2, i + 1)
        th = thesis_grid(ctx, m)
        w = 0.8 / max(1, len(gs))
        for g, (lab, taus, qs, cells) in enumerate(gs):
            rows = size(taus, qs, cells, th, m, runs)
            x = np.arange(len(rows)) + (g - (len(gs) - 1) / 2) * w
            med = np.array([r["median"] for r in rows])
            err = np.array([[r["median"] - r["lo"] for r in rows], [r["hi"] - r["median"] for r in rows]])
            ax.errorbar(x, med, yerr=err, fmt="o", ms=4, capsize=2, label=lab)
            if g == 0:
                ts = [r["thesis_sd"] for r in rows]
                ax.plot(np.arange(len(rows)), ts, "kD", ms=6, label="thesis")
                ax.set_xticks(np.arange(len(rows)), [f"τ = {r['tau']:g}" for r in rows])
        ax.set_ylabel(f"{spread_name(m)} of {m} over the q columns")
        ax.set_title(f"{m}: spread over q in each τ row", fontsize=9)
        ax.grid(alpha=0.3)
        if i == 1:
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle(f"Table 7.2's spread over q: the thesis (◆), and rows of {runs}-run means of each "
                 "variant by resampling its seeds (median, central 95%)", fontsize=10)
    return save_figure(fig, figdir / "table7_2_qspread.png")
