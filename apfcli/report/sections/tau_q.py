"""The τ × q grid (thesis Table 7.2, Figs. 7.11–7.12) and the q-invariance check of 3a/3b.

In levels 3a and 3b the term q·P(s) is the same for every action and cancels in the
softmax (docs/model.md §6.4): with the same seeds every q column of a τ row is the same
run. `q_invariance` checks exactly that, bit for bit where episodes.npz is there.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...figures.canvas import heading, new_figure, save_figure, styled, top_margin
from ...figures.style import PRINT_WIDTH_IN, family_colours
from ...measure.metrics import RUN_METRICS
from ..charts import errorbar
from ..jobs import Job, group_by, group_title
from ..numbers import fmt_ci
from ..render import md_table, rich_table
from .base import Section, section, unswept


def tau_q_grid(jobs: Sequence[Job]) -> tuple[list[float], list[float], dict[tuple[float, float], Job]]:
    """The τ and q values of the jobs and the job of each (τ, q) cell."""
    taus = sorted({float(j.get("tau")) for j in jobs})
    qs = sorted({float(j.get("q")) for j in jobs})
    cells: dict[tuple[float, float], Job] = {}
    for j in jobs:
        cells.setdefault((float(j.get("tau")), float(j.get("q"))), j)
    return taus, qs, cells


def q_invariance(taus, qs, cells) -> list[dict[str, Any]]:
    """For each τ row: are the runs of every q column identical? Compares the seeds, every
    per-seed metric and, where episodes.npz is there, every per-episode series bit for bit."""
    out = []
    for t in taus:
        row = [cells[(t, q)] for q in qs if (t, q) in cells]
        if len(row) < 2:
            continue
        ref = row[0]
        same_seeds = all(j.seeds == ref.seeds for j in row)
        metric_diff = 0.0
        metrics_same = True
        for j in row[1:]:
            for name in RUN_METRICS:
                a, b = ref.metric(name).get("per_seed"), j.metric(name).get("per_seed")
                if a != b:
                    metrics_same = False
                    if name in ("r_avg", "safmet") and a and b and len(a) == len(b):
                        metric_diff = max(metric_diff, max(abs((x or 0) - (y or 0)) for x, y in zip(a, b)))
        eps_checked = all(j.episodes() for j in row)
        eps_same = None
        if eps_checked:
            e0 = ref.episodes()
            eps_same = all(set(j.episodes()) == set(e0) and
                           all(np.array_equal(j.episodes()[k], e0[k]) for k in e0 if k not in ("phi",))
                           for j in row[1:])
        identical = same_seeds and metrics_same and (eps_same is not False)
        out.append({"tau": t, "q": [float(j.get("q")) for j in row], "identical": identical,
                    "same_seeds": same_seeds, "metrics_same": metrics_same,
                    "episodes_compared": eps_checked, "episodes_same": eps_same,
                    "max_diff": metric_diff})
    return out


def q_invariance_text(inv: list[dict[str, Any]]) -> str:
    """The q-invariance check as Markdown."""
    if not inv:
        return ""
    lines = []
    for r in inv:
        what = ("seeds, every per-seed run metric and every per-episode series (episodes.npz, "
                "bit for bit)" if r["episodes_compared"] else "seeds and every per-seed run metric")
        if r["identical"]:
            qs = ", ".join(f"{q:g}" for q in r["q"])
            lines.append(f"- τ = {r['tau']:g}: **identical** over q ∈ {{{qs}}} ({what}).")
        else:
            why = []
            if not r["same_seeds"]:
                why.append("different seeds")
            if not r["metrics_same"]:
                why.append(f"per-seed metrics differ (max |Δ| in r_avg/safmet {r['max_diff']:.3g})")
            if r["episodes_same"] is False:
                why.append("per-episode series differ")
            lines.append(f"- τ = {r['tau']:g}: **not identical** over q — {'; '.join(why)}.")
    allsame = all(r["identical"] for r in inv)
    head = ("q-invariance check (docs/model.md §6.4: in 3a/3b the term q·P(s) is the same for every action "
            "and cancels in the softmax, so these levels are plain softmax whatever q is): ")
    head += ("**every q column of every τ row is the same run** — the spread over q is nil.\n\n"
             if allsame else
             "**some q columns differ** (see below).\n\n")
    return head + "\n".join(lines) + "\n"


@section("tau_q", order=30)
def tau_q_section(jobs: Sequence[Job], swept: Sequence[str], figdir: Path) -> Section | None:
    """A τ × q grid: r_avg and safmet as tables and figures, and the q-invariance check."""
    if "tau" not in swept or "q" not in swept:
        return None
    md, console, figs, data = [], [], [], {}
    groups = group_by(jobs, unswept(swept, ("tau", "q")))
    for gi, (g, gjobs) in enumerate(groups):
        taus, qs, cells = tau_q_grid(gjobs)
        if len(taus) < 2 or len(qs) < 2:
            continue
        gt = group_title(g)
        levels = {str(j.get("level")) for j in gjobs}
        text = [f"### τ × q grid (Table 7.2){' — ' + gt if gt else ''}\n"]
        for m in ("r_avg", "safmet"):
            headers = [f"{m}: τ \\ q"] + [f"{q:g}" for q in qs]
            rows = [[f"{t:g}"] + [fmt_ci(cells[(t, q)].metric(m)) if (t, q) in cells else "—"
                                  for q in qs] for t in taus]
            text.append(f"**{m}** (rows τ, columns q)\n\n" + md_table(headers, rows, "l"))
            console.append(rich_table(f"{m} over τ × q{' — ' + gt if gt else ''}", headers, rows))
        inv = q_invariance(taus, qs, cells) if levels <= {"3a", "3b"} else []
        if inv:
            text.append(q_invariance_text(inv))
        md.append("\n".join(text))
        sfx = f"_{gi}" if len(groups) > 1 else ""
        for m in ("r_avg", "safmet"):
            figs.append(fig_tau_q(taus, qs, cells, m, figdir / f"tau_q_{m}{sfx}.png",
                                  f"level {'/'.join(sorted(levels))}: {m} over τ and q"
                                  + (f" — {gt}" if gt else "")))
        data[gt] = {"taus": taus, "qs": qs, "cells": cells, "invariance": inv}
    if not md:
        return None
    return Section("tau_q", "τ × q grid", "\n".join(md), console, figs, data)


DODGE_IN = 0.045  # inches between the error bars of neighbouring lines at one x


@styled
def fig_tau_q(taus, qs, cells, metric: str, path: Path, title: str,
              thesis: dict | None = None) -> Path:
    """Figs. 7.11/7.12: the metric against q (one line per τ) and against τ (one line per
    q), 95% intervals; the thesis' values dashed when given ({(tau, q): value}). q runs
    on a symmetric-log axis when it spans 0 and large values, so q = 0 and q = 1 stand apart;
    a legend names each line's colour once and the two line styles once."""
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator
    from matplotlib.transforms import ScaledTranslation

    # two panels at two columns' width (style.PRINT_WIDTH_IN), each with its key under it
    n_key = max(len(taus), len(qs)) + 1 + bool(thesis)
    key_in = 0.19 * -(-n_key // 2) + 0.15
    w, h = PRINT_WIDTH_IN, 3.9 + key_in
    fig = new_figure(w, h, left=0.75 / w, right=1 - 0.12 / w, bottom=(0.55 + key_in) / h,
                     top=top_margin(h, 0.35), wspace=0.4)
    vals = [cells[k].metric(metric)["mean"] for k in cells] + list((thesis or {}).values())
    vals = [v for v in vals if v is not None]
    logy = bool(vals) and min(vals) > 0 and max(vals) / min(vals) > 20
    inv = q_invariance(taus, qs, cells)
    same_over_q = bool(inv) and all(r["identical"] for r in inv)

    for i, (along, lines, xname) in enumerate(((qs, taus, "q"), (taus, qs, "τ"))):
        ax = fig.add_subplot(1, 2, i + 1)
        handles = []
        for li, (line, col) in enumerate(zip(lines, family_colours(len(lines)))):
            keys = [((line, x) if i == 0 else (x, line)) for x in along]
            pts = [(x, cells[k].metric(metric)) for x, k in zip(along, keys) if k in cells]
            # each line shifted sideways by a few points: bars of one x side by side, not
            # stacked on each other (the shift is in inches, the same at every x and scale)
            shift = ScaledTranslation(DODGE_IN * (li - (len(lines) - 1) / 2), 0,
                                      fig.dpi_scale_trans)
            if pts:
                errorbar(ax, [p[0] for p in pts], [p[1] for p in pts], fmt="o-", color=col,
                         ms=4, lw=1.2, transform=ax.transData + shift)
            if thesis:
                tp = [(x, thesis[k]) for x, k in zip(along, keys) if k in thesis]
                if tp:
                    ax.plot([p[0] for p in tp], [p[1] for p in tp], "x--", color=col, lw=0.9,
                            alpha=0.8)
            handles.append(Line2D([], [], color=col, lw=3,
                                  label=f"{'τ' if i == 0 else 'q'} = {line:g}"))
        handles.append(Line2D([], [], color="0.3", marker="o", ms=4, lw=1.2,
                              label="toolkit (95% CI)"))
        if thesis:
            handles.append(Line2D([], [], color="0.3", marker="x", ls="--", lw=0.9,
                                  label="thesis"))
        if xname == "q" and min(along) == 0 and max(along) > 10:
            ax.set_xscale("symlog", linthresh=1.0, linscale=0.6)
            ax.xaxis.set_major_locator(FixedLocator(along))
            ax.xaxis.set_minor_locator(NullLocator())
            ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        _room_for_dodge(ax, along, DODGE_IN * (len(lines) - 1) / 2 + 0.05)
        ax.set_xlabel(xname + (" (symmetric log scale: linear below 1)" if ax.get_xscale()
                               == "symlog" else ""), fontsize=9)
        ax.set_ylabel(metric + (" (log scale)" if logy else ""), fontsize=9)
        if logy:
            ax.set_yscale("log")
        ax.set_title(f"{metric} against {xname}, one line per {'τ' if i == 0 else 'q'}"
                     + ("\n(toolkit: the q lines coincide, the same runs)" if i == 1 and same_over_q
                        else ""), fontsize=9, loc="left")
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=8)
        ax.legend(handles=handles, fontsize=7, loc="upper left", ncol=2, frameon=False,
                  bbox_to_anchor=(-0.02, -0.5 / (h * (fig.subplotpars.top
                                                     - fig.subplotpars.bottom))))
    heading(fig, title, "mean over seeds with its 95% interval" +
            ("; solid: toolkit, dashed: thesis" if thesis else ""))
    return save_figure(fig, path)


def _room_for_dodge(ax, xs, inches: float) -> None:
    """Leave `inches` between the outermost x of `xs` and the axes' edges: the lines' bars
    are dodged sideways by up to that much (less the caps), and the first and last would
    otherwise stand on the edges. Only what the axes' own margins lack is added."""
    pad = inches * ax.figure.dpi
    lo, hi = ax.get_xlim()
    to_px, to_data = ax.transData.transform, ax.transData.inverted().transform
    (a0, _), (a1, _), (x0, _), (x1, _) = to_px([(lo, 0.0), (hi, 0.0), (min(xs), 0.0),
                                                 (max(xs), 0.0)])
    a0, a1 = min(a0, x0 - pad), max(a1, x1 + pad)
    ax.set_xlim(to_data((a0, 0.0))[0], to_data((a1, 0.0))[0])
