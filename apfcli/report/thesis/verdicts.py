"""REPORT.md's claims section and claims.json: every claim with its quote, rule, test and verdict.

Also which runs of the presets are the same run bit for bit (e.g. level 1 with κ above every
|P_act| of setup 1 and level 4): a claim counts such runs once.
"""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..jobs import swept_keys
from ..render import md_table, write_text
from .claims import DESIGNS, on_thesis_numbers
from .context import ALPHA, BASES, PRESETS, ThesisContext, Verdict, fp, p_equals
from .qspread import VARIANTS, variant_label
from .series import same_runs

VERDICTS = ("holds", "does not hold", "unclear", "not run")


def claim_record(c: dict[str, Any], v: Verdict, thesis: dict[str, Any] | None = None) -> dict[str, Any]:
    """One claim as claims.json lists it."""
    clean = lambda x: None if isinstance(x, float) and not math.isfinite(x) else x  # noqa: E731
    th = on_thesis_numbers(thesis, c) if thesis is not None else ("n/a", "")
    return {"id": c["id"], "experiment": c.get("experiment"), "section": c.get("section"),
            "claim": c.get("claim"), "quote": c.get("quote"), "rule": v.rule,
            "statistic": v.statistic or None, "p_value": clean(v.p_value),
            "tests": [{k: clean(x) for k, x in t.items()} for t in v.tests],
            "numbers": v.numbers, "note": v.note or None,
            "known_cause": c.get("known_cause") if v.verdict == "does not hold" else None,
            "verdict": v.verdict, "basis": v.basis, "basis_why": v.basis_why or None,
            "effect": clean(v.effect), "threshold": clean(v.threshold),
            "direction": v.direction or None,
            "effect_ci": [clean(x) for x in v.effect_ci] if v.effect_ci else None,
            "effect_is": v.effect_is or None, "test_kinds": list(DESIGNS.get(c["id"], ())),
            "on_thesis_numbers": th[0], "on_thesis_numbers_read": th[1] or None,
            "params": c.get("params") or None}


def write_claims_json(path: Path, claims: Sequence[tuple[dict, Verdict]],
                      thesis: dict[str, Any] | None = None,
                      provenance: dict[str, Any] | None = None) -> Path:
    """outputs/thesis/claims.json: the provenance, every claim of data.yaml in its order (with
    its basis and its rule on the thesis' own numbers), the statements not tested and the
    disagreements with the thesis."""
    doc = {"provenance": provenance, "alpha": ALPHA, "counts": counts(claims),
           "counts_by_basis": basis_counts(claims),
           "claims": [claim_record(c, v, thesis) for c, v in claims],
           "not_testable": (thesis or {}).get("not_testable", []),
           "disagreements": (thesis or {}).get("disagreements", [])}
    write_text(path, json.dumps(doc, indent=2, ensure_ascii=False) + "\n")
    return path


def counts(claims) -> dict[str, int]:
    """How many claims have each verdict."""
    return {k: sum(1 for _, v in claims if v.verdict == k) for k in VERDICTS}


def basis_counts(claims) -> dict[str, dict[str, int]]:
    """Per verdict, how many claims rest on each basis (test / map / equations)."""
    return {k: {b: sum(1 for _, v in claims if v.verdict == k and v.basis == b) for b in BASES}
            for k in VERDICTS}


BASIS_WORDS = {"test": "by test", "map": "by map construction", "equations": "by the equations"}


def _by_basis(bc: dict[str, int]) -> str:
    parts = [f"{bc[b]} {BASIS_WORDS[b]}" for b in BASES if bc.get(b)]
    return f" ({', '.join(parts)})" if parts else ""


def _cap(t: str) -> str:
    return t[:1].upper() + t[1:]


def claims_md(ctx: ThesisContext, claims: Sequence[tuple[dict, Verdict]]) -> str:
    """The `## Claims` section: the count, the summary table, the claims one by one, the same
    runs, and where the toolkit disagrees."""
    n, bc = counts(claims), basis_counts(claims)
    th = [on_thesis_numbers(ctx.thesis, c) for c, _ in claims]
    n_th = sum(1 for s, _ in th if s != "n/a")
    bad_th = [c["id"] for (c, _), (s, _) in zip(claims, th) if s == "does not hold"]
    md = [f"## Claims\n\n{len(claims)} claims of the thesis, each tested by a stated rule: "
          f"**{n['holds']} hold: " + ", ".join(f"{bc['holds'][b]} {BASIS_WORDS[b]}" for b in BASES)
          + f"**; {n['does not hold']} do not hold{_by_basis(bc['does not hold'])}, "
          f"{n['unclear']} unclear" + (f", {n['not run']} not run" if n["not run"] else "")
          + ". *By test*: the runs decided it; *by map construction*: it holds because of how the "
          "map was built or selected (which, the claim says); *by the equations*: it follows from "
          "the model's algebra (e.g. identical runs), whatever the data. "
          f"{n_th} of the rules read numbers the thesis prints (Tables 7.1, 7.2); on them, "
          + ("every one holds (the column \"thesis' numbers\")" if not bad_th else
             f"{len(bad_th)} do not: {', '.join(bad_th)}") + ". Every comparison between "
          f"runs is a rank test on the per-seed values at α = {ALPHA:g} (one-sided Mann–Whitney "
          "between runs, a sign-flip test on per-seed differences within runs, Spearman's ρ with a "
          "permutation p-value for trends; exact where the seeds allow); a claim that needs several "
          "comparisons needs each of them (an intersection–union test: its p-value is the largest). "
          "Every claim is also in `claims.json` beside this report.\n"]
    md.append(md_table(["thesis", "claim", "toolkit", "basis", "p", "thesis' numbers"],
                       [[c["section"], c["claim"], f"**{v.verdict}**",
                         v.basis if v.verdict in ("holds", "does not hold") else "—", fp(v.p_value),
                         t[0]]
                        for (c, v), t in zip(claims, th)], "lllll"))
    md.append(same_runs_md(ctx))
    md.append("\n### The claims one by one: quote, rule, numbers\n")
    for i, (c, v) in enumerate(claims, 1):
        md.append(f"{i}. **{c['claim']}** ({c['section']}) — **{v.verdict}**.  \n"
                  f"   Thesis: “{c.get('quote', '')}”  \n"
                  + (f"   Rule: {v.rule}.  \n" if v.rule else "")
                  + (f"   Test: {v.statistic}, {p_equals(v.p_value)}.  \n" if v.p_value is not None
                     else "")
                  + (f"   Effect: {effect_text(v)}.  \n" if v.effect is not None else "")
                  + (f"   Basis: {BASIS_WORDS[v.basis]}" + (f": {v.basis_why}" if v.basis_why else "")
                     + ".  \n" if v.verdict in ("holds", "does not hold") else "")
                  + (f"   On the thesis' own numbers: {th[i - 1][0]} ({th[i - 1][1]}).  \n"
                     if th[i - 1][0] != "n/a" else "")
                  + f"   Numbers: {v.numbers}."
                  + (f"  \n   Why not “holds”: {_cap(v.note)}." if v.note and v.verdict != "holds"
                     else "")
                  + (f"  \n   Why: {c['known_cause']}" if v.verdict == "does not hold"
                     and c.get("known_cause") else "") + "\n")
    dis = [(c, v) for c, v in claims if v.verdict != "holds"]
    md.append("\n### Where the toolkit disagrees with the thesis\n")
    if not dis:
        md.append("No claim fails: every claim holds by its rule.\n")
    for c, v in dis:
        why = " ".join(x for x in (_cap(v.note) + "." if v.note else "",
                                   c.get("known_cause", "") if v.verdict == "does not hold" else "")
                       if x)
        md.append(f"- **{c['claim']}** — {v.verdict}. " + (why or "See the numbers above.") + "\n")
    md.append(disagreements_md(ctx.thesis))
    md.append(not_testable_md(ctx.thesis))
    return "\n".join(md)


def effect_text(v: Verdict) -> str:
    """`0.75 [0.4, 1] (what it is), claimed above 0`."""
    ci = (f" [{v.effect_ci[0]:.3g}, {v.effect_ci[1]:.3g}]" if v.effect_ci
          and None not in v.effect_ci else "")
    what = f" ({v.effect_is})" if v.effect_is else ""
    thr = f", claimed {v.direction} {v.threshold:.3g}" if v.threshold is not None else ""
    return f"{v.effect:.3g}{ci}{what}{thr}"


def disagreements_md(thesis: dict[str, Any]) -> str:
    """Where apf's model differs from the thesis' text in a way that changes a reading."""
    ds = thesis.get("disagreements") or []
    if not ds:
        return ""
    out = ["\n### Where apf's model differs from the thesis' text\n",
           "Each difference changes how a claim reads here; the claims it touches are named.\n"]
    for d in ds:
        out.append(f"- **{d['what']}.** Thesis: {d['thesis']}. apf: {d['apf']}. Touches: "
                   + ", ".join(f"`{x}`" for x in d.get("claims", [])) + ".")
    return "\n".join(out) + "\n"


def not_testable_md(thesis: dict[str, Any]) -> str:
    """The statements of chs. 7–9 and the conclusions that are no claim, each with why."""
    nt = thesis.get("not_testable") or []
    if not nt:
        return ""
    out = [f"\n### Statements not tested here ({len(nt)})\n"]
    for x in nt:
        out.append(f"- {x['section']}: “{x['quote']}” — {x['why']}.")
    return "\n".join(out) + "\n"


def same_runs_md(ctx: ThesisContext) -> str:
    """Which runs of the presets are one run bit for bit (seeds and every per-episode array)."""
    labelled = []  # (job, preset, {key: value} that names it in its preset)
    for p in PRESETS:
        jobs = ctx.jobs.get(p, [])
        sw = swept_keys(jobs) if len(jobs) > 1 else []
        rows = {id(j): r["label"] for r in ctx.thesis["table7_1"]["rows"]
                for j in [ctx.table71_jobs().get(r["key"])] if j is not None} if p == "table7_1" else {}
        for j in jobs:
            name = ({"row": f"row {rows[id(j)]}"} if id(j) in rows else
                    {k: j.get(k) for k in sw if k != "setup"} or {"level": j.get("level")})
            if p == VARIANTS and "level" in name:  # its 3b variant is the one with the boost
                name["level"] = variant_label(j)
            labelled.append((j, p, name))
    groups = [g for g in same_runs([j for j, _, _ in labelled]) if len(g) > 1]
    if not groups:
        return "\n**Same runs.** No two runs of the presets are the same run bit for bit.\n"
    where = {id(j): (p, name) for j, p, name in labelled}
    lines = ["\n**Same runs.** These runs are one run bit for bit (same seeds, every array of "
             "episodes.npz equal); a claim counts them once, and a trend takes one point for "
             "them:\n"]
    for g in groups:
        parts = []
        for p in dict.fromkeys(where[id(j)][0] for j in g):
            names = [where[id(j)][1] for j in g if where[id(j)][0] == p]
            keys = list(dict.fromkeys(k for n in names for k in n))
            fixed = [k for k in keys if len({_v(n.get(k)) for n in names}) == 1]
            vary = [k for k in keys if k not in fixed]
            txt = ", ".join(f"{_v(names[0].get(k))}" if k == "row" else
                            f"{SYM.get(k, k)} = {_v(names[0].get(k))}" for k in fixed)
            if vary:
                txt += (", " if txt else "") + "; ".join(
                    f"{SYM.get(k, k)} = {', '.join(_v(n.get(k)) for n in names)}" for k in vary)
            parts.append(f"{p} ({txt})")
        lines.append("- " + " = ".join(parts))
    return "\n".join(lines) + "\n"


SYM = {"kappa": "κ", "tau": "τ"}


def _v(x: Any) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)
