"""A study's results: DIR/robustness.json and DIR/ROBUSTNESS.md (docs/robustness.md).

Per claim, over the maps (the maps are the units; each map's seeds are inside its verdict):
how many maps it holds on, does not hold on, is undecided on (its own count, never folded
into "does not hold"); the fraction holding among the decided maps with its 95% Wilson
interval; the distribution of its effect (median, quartiles, the share of maps on the
claimed side of the threshold); one test across maps, an exact sign test of whether the
effect lies beyond its threshold on more maps than not; the design's power (the smallest
p a map's test can reach with the study's seeds); and its class — model property,
map-dependent, rare, or unsettled / undecided where the evidence does not settle it. Per
map: its text, generator seed and verdicts.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_write_bytes, atomic_write_json, finite
from ..report.thesis.context import ALPHA, beyond
from ..report.thesis.effects import clip_to, effect_range, finite_number, wilson

VERDICTS = ("holds", "does not hold", "unclear", "not run")
MODEL_PROPERTY, RARE = 0.95, 0.20
CLASSES = ("model property", "map-dependent", "rare", "unsettled", "undecided")
JSON, MARKDOWN = "robustness.json", "ROBUSTNESS.md"


def classify(fraction: float | None) -> str:
    """The class of a fraction holding: model property (≥ 95% of the decided maps), rare
    (≤ 20%), else map-dependent."""
    if fraction is None:
        return "undecided"
    if fraction >= MODEL_PROPERTY:
        return "model property"
    if fraction <= RARE:
        return "rare"
    return "map-dependent"


def settled(fraction: float | None, lo: float | None, hi: float | None) -> bool:
    """Does the whole interval lie in the class of the fraction? (Otherwise more maps could
    move the claim to a neighbouring class.)"""
    if fraction is None:
        return False
    cls = classify(fraction)
    if cls == "model property":
        return lo >= MODEL_PROPERTY
    if cls == "rare":
        return hi <= RARE
    return lo > RARE and hi < MODEL_PROPERTY


def sign_test(k: int, n: int) -> float | None:
    """One-sided exact sign test: P(X ≥ k) for X ~ Binomial(n, 1/2); None for n = 0."""
    if n == 0:
        return None
    return float(sum(math.comb(n, i) for i in range(k, n + 1)) / 2 ** n)


def across_maps(effects: Sequence[float | None], thresholds: Sequence[float | None],
                direction: str) -> dict[str, Any]:
    """The effect over the maps: median and quartiles, the share of maps on the claimed side
    of the threshold, and the sign test (maps as units) of the effect lying beyond the
    threshold on more maps than not (`p_beyond`) and short of it (`p_short`); maps exactly
    on a strict threshold count for neither."""
    pairs = [(e, t) for e, t in zip(effects, thresholds) if e is not None and t is not None]
    out: dict[str, Any] = {"n": len(pairs), "median": None, "q25": None, "q75": None,
                           "min": None, "max": None, "share_beyond": None, "beyond": 0,
                           "short": 0, "p_beyond": None, "p_short": None}
    if not pairs:
        return out
    vals = np.array([e for e, _ in pairs], float)
    q25, med, q75 = np.percentile(vals, [25, 50, 75])
    b = [beyond(e, t, direction) for e, t in pairs]
    on = [direction in ("above", "below") and e == t for e, t in pairs]
    k = sum(1 for x in b if x)
    m = sum(1 for x, o in zip(b, on) if not x and not o)
    out.update(median=float(med), q25=float(q25), q75=float(q75), min=float(vals.min()),
               max=float(vals.max()), share_beyond=k / len(pairs), beyond=k, short=m,
               p_beyond=sign_test(k, k + m), p_short=sign_test(m, k + m))
    return out


def claim_class(decides: bool, decided: int, frac: float | None, lo, hi,
                across: dict[str, Any], alpha: float = ALPHA) -> tuple[str, str]:
    """(class, why). Undecided: the seeds cannot reach α for the claim's test, or no map
    decided it. Otherwise the fraction's class — model property needs the sign test across
    maps significant (the effect beyond its threshold on more maps than chance), rare needs
    it not to be — and unsettled where the interval reaches into a neighbouring class or
    the two disagree."""
    if not decides:
        return "undecided", "the study's seeds cannot reach α for the claim's test"
    if decided == 0:
        return "undecided", "no map decided it"
    lean = classify(frac)
    p = across.get("p_beyond")
    sig = p is not None and p < alpha
    if lean == "model property" and not sig:
        return "unsettled", ("holds on the decided maps, but the effect is not beyond its threshold "
                             "on significantly more maps than not")
    if lean == "rare" and sig:
        return "unsettled", ("rarely holds, but the effect lies beyond its threshold on "
                             "significantly more maps than not")
    if not settled(frac, lo, hi):
        return "unsettled", f"the interval reaches beyond {lean}'s range: more maps could move it"
    return lean, ""


def claim_summary(claim: dict, results: Sequence[dict], power: dict | None = None,
                  alpha: float = ALPHA) -> dict[str, Any]:
    """One claim over the maps: counts, fraction among decided maps [interval], the effect
    across maps and its sign test, the design's power, the class."""
    cid = claim["id"]
    vs = [r["verdicts"].get(cid, {}) for r in results]
    counts = {v: sum(x.get("verdict") == v for x in vs) for v in VERDICTS}
    decided = counts["holds"] + counts["does not hold"]
    frac = counts["holds"] / decided if decided else None
    lo, hi = wilson(counts["holds"], decided)
    effects = [finite_number(x.get("effect")) for x in vs]
    thresholds = [finite_number(x.get("threshold")) for x in vs]
    direction = next((x.get("direction") for x in vs if x.get("direction")), "")
    across = across_maps(effects, thresholds, direction) if direction else across_maps([], [], "")
    pw = dict(power or {})
    decides = bool(pw.get("decides", True))
    cls, why = claim_class(decides, decided, frac, lo, hi, across, alpha)
    thr = {t for t in thresholds if t is not None}
    what = next((x.get("effect_is") for x in vs if x.get("effect_is")), "")
    rng = effect_range(what)  # the values the effect can take: each map's interval cut there
    return {"id": cid, "experiment": claim.get("experiment"), "section": claim.get("section"),
            "claim": claim.get("claim"), "counts": counts, "decided": decided,
            "undecided": counts["unclear"], "fraction": frac, "ci95": [lo, hi],
            "class": cls, "leaning": classify(frac), "class_why": why,
            "power": pw or None,
            "effect": {"is": what, "range": list(rng),
                       "threshold": thr.pop() if len(thr) == 1 else None,
                       "direction": direction, "across_maps": across, "per_map": effects,
                       "per_map_ci": [clip_to(x.get("effect_ci"), rng) for x in vs],
                       "per_map_threshold": thresholds}}



def feature(claim_id: str, results: Sequence[dict]) -> dict[str, Any] | None:
    """The family variable (or symmetry) whose values split the claim's holding (among the
    decided maps) most: per value with at least max(5, 10% of the maps) maps (2 to 8 such values), the fraction
    holding; the variable with the largest gap between its values' fractions, if that gap
    is at least 30 points."""
    best = None
    least = max(5, len(results) // 10)
    names = {k for r in results for k in (r.get("values") or {}) if k not in ("W", "H")}
    for name in sorted(names):
        groups: dict[Any, list[bool]] = {}
        for r in results:
            v = r["verdicts"].get(claim_id, {}).get("verdict")
            if name in (r.get("values") or {}) and v in ("holds", "does not hold"):
                groups.setdefault(r["values"][name], []).append(v == "holds")
        groups = {k: g for k, g in groups.items() if len(g) >= least}
        if not 2 <= len(groups) <= 8:
            continue
        fr = {k: sum(g) / len(g) for k, g in groups.items()}
        gap = max(fr.values()) - min(fr.values())
        if gap >= 0.3 and (best is None or gap > best["gap"]):
            best = {"variable": name, "gap": gap,
                    "by_value": [{"value": k, "maps": len(groups[k]), "fraction": fr[k]}
                                 for k in sorted(groups, key=str)]}
    return best


def feature_text(f: dict | None) -> str:
    """`width`: 3 → 40% of 5, 4 → 93% of 15."""
    if not f:
        return "—"
    return f"`{f['variable']}`: " + ", ".join(f"{b['value']} → {_pct(b['fraction'])} of {b['maps']}"
                                              for b in f["by_value"])


def summarize(meta: dict, claims: Sequence[dict], results: Sequence[dict]) -> dict[str, Any]:
    """robustness.json's content."""
    results = sorted(results, key=lambda r: r["index"])
    meta = {("maps_planned" if k == "maps" else k): v for k, v in meta.items()}
    return finite({
        **meta,
        "maps_done": len(results),
        "claims": [{**claim_summary(c, results, (meta.get("power") or {}).get(c["id"]),
                                    float(meta.get("alpha") or ALPHA)),
                    "feature": feature(c["id"], results)} for c in claims],
        "maps": [{"index": r["index"], "seed": r["seed"], "map": r["map"], "marks": r.get("marks", {}),
                  "values": r.get("values", {}),
                  "verdicts": {k: v["verdict"] for k, v in r["verdicts"].items()},
                  "wall_s": r.get("wall_s")} for r in results],
    })


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:.0f}%"


def _g(x: Any) -> str:
    if x is None:
        return "—"
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_g(v) for v in x) + "]"
    return f"{x:.3g}" if isinstance(x, float) else str(x)


def effect_sentence(c: dict) -> str:
    """The claim's effect across the maps, in one sentence."""
    e = c["effect"]
    a = e["across_maps"]
    if not a["n"]:
        return "no effect on any map."
    thr = e["threshold"]
    side = f"{e['direction']} {_g(thr)}" if thr is not None else f"{e['direction']} its threshold (per map)"
    return (f"median {_g(a['median'])} (quartiles {_g(a['q25'])} to {_g(a['q75'])}) over {a['n']} "
            f"maps; {side} on {_pct(a['share_beyond'])}")


def _class_text(c: dict) -> str:
    if c["class"] == "unsettled":
        return f"unsettled (leaning {c['leaning']})"
    return c["class"]


def table(summary: dict) -> str:
    """The claim table of ROBUSTNESS.md (also the generated block of docs/robustness.md)."""
    lines = ["| claim | holds / not / undecided | holds among decided [95% interval] | effect across "
             "maps | sign test across maps | smallest p per map | class | the map feature it "
             "depends on most |", "|---|---|---|---|---|---|---|---|"]
    for c in summary["claims"]:
        lo, hi = c["ci95"]
        k = c["counts"]
        a = c["effect"]["across_maps"]
        pw = c.get("power") or {}
        sp = pw.get("smallest_p")
        floor = ("no test" if sp is None else _p(sp)) + ("" if pw.get("decides", True) else " (cannot reach α)")
        lines.append(f"| `{c['id']}` | {k['holds']} / {k['does not hold']} / {k['unclear']} | "
                     f"{_pct(c['fraction'])} [{_pct(lo)}, {_pct(hi)}] | {effect_sentence(c)} | "
                     f"{_p(a['p_beyond'])} ({a['beyond']} beyond, {a['short']} short) | {floor} | "
                     f"**{_class_text(c)}** | {feature_text(c.get('feature'))} |")
    return "\n".join(lines) + "\n"


def _p(p: float | None) -> str:
    if p is None:
        return "—"
    return "< 0.0001" if p < 1e-4 else f"{p:.2g}"


def header(summary: dict) -> str:
    """One paragraph: what was studied, how big, how long."""
    s = summary
    shown = (f"{s['maps_done']} of {s['maps_planned']}" if s["maps_done"] != s["maps_planned"]
             else f"{s['maps_done']}")
    # a resumed study's last run is only part of it: the maps' own times add up to all of it
    wall, maps_wall = s.get("wall_time_s"), s.get("map_wall_s")
    when = f"; the maps' wall times add up to {maps_wall / 60:.1f} min" if maps_wall else ""
    when += f" (the last run took {wall / 60:.1f} min)" if wall and maps_wall and wall < 0.99 * maps_wall else ""
    return (f"Family `{s['family']}` (setup {s.get('setup')}): {shown} maps (generator seeds from "
            f"{s['map_seed']}), {s['seeds']} seeds × {s['episodes']} episodes per config, "
            f"{s['configs']} configs = {s['agents']} agents per map, {s.get('workers', '?')} "
            f"worker process(es){when}.\n")


CLASSES_TEXT = (
    "Per claim: on how many maps it holds, does not hold, or is undecided (its rule's test did "
    "not reach α on that map; never counted as \"does not hold\"); the fraction holding among "
    "the decided maps with its 95% Wilson interval; its effect across maps (the number its rule "
    "compares with its threshold, one per map) with the share of maps on the claimed side; an "
    "exact sign test over the maps of the effect lying beyond its threshold (maps as units); "
    "and the smallest p-value a map's test can reach with the study's seeds. A claim is a "
    "**model property** if it holds on at least 95% of the decided maps and the sign test is "
    "significant, **rare** if it holds on at most 20% and the sign test is not, else "
    "**map-dependent**; it is **unsettled** while the interval still reaches into a "
    "neighbouring class or the two disagree, and **undecided** if no map decided it or the "
    "seeds cannot reach α for its test. The last column names the family variable whose values "
    "split the decided verdicts most (shown if the gap is 30 points or more). Every verdict and "
    "effect is the claim's own rule, the one REPORT.md uses (apfcli/report/thesis/claims); "
    "docs/robustness.md explains each part.")


def power_text(summary: dict) -> str:
    """One sentence: whether the study's seeds let every claim's test reach α."""
    pw = summary.get("power") or {}
    if not pw:
        return ""
    weak = [k for k, p in pw.items() if not p.get("decides", True)]
    alpha = summary.get("alpha", ALPHA)
    if not weak:
        return f"With {summary['seeds']} seeds every claim's test can reach α = {alpha:g}.\n"
    need = max(p.get("seeds_needed") or 1 for p in pw.values())
    return (f"**With {summary['seeds']} seeds, {len(weak)} of {len(pw)} claims can never reach "
            f"α = {alpha:g}** ({', '.join(f'`{k}`' for k in weak)}): they are undecided on every "
            f"map; {need} seeds would let every claim decide.\n")


def markdown(summary: dict, figures: Sequence[str]) -> str:
    """ROBUSTNESS.md."""
    s = summary
    out = [f"# How much of the thesis survives another map? Family {s['family']}\n",
           header(s), power_text(s),
           CLASSES_TEXT + "\n",
           table(s)]
    if s.get("fixed_map"):
        fm = s["fixed_map"]
        out.append(f"\nThe family's fixed map (conf/setup/{s.get('setup')}.yaml) is a member "
                   f"of the family: {fm}.\n")
    out.append("\n## Claims\n")
    for c in s["claims"]:
        out.append(f"- **`{c['id']}`** ({c['section']}): {c['claim']}")
    if figures:
        out.append("\n## Figures\n")
        for f in figures:
            out.append(f"![{Path(f).stem}]({f})\n")
    out.append("\n## Maps\n")
    out.append("Each map's text, generator seed and verdicts are in robustness.json "
               "(`maps`), its full result (every rule's numbers) in maps/<index>.json.\n")
    return "\n".join(out) + "\n"


def write(out: Path, summary: dict, figures: Sequence[str]) -> None:
    """DIR/robustness.json and DIR/ROBUSTNESS.md, each written atomically."""
    atomic_write_json(out / JSON, summary)
    atomic_write_bytes(out / MARKDOWN, markdown(summary, figures).encode("utf-8"))
