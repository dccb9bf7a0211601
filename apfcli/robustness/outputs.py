"""A study's results: DIR/robustness.json and DIR/ROBUSTNESS.md (docs/robustness.md).

Per claim: on how many maps it holds, does not hold, is unclear; the fraction holding among
the maps where it was judged, with a 95% Wilson score interval over maps; its class —
"model property" (holds on at least 95% of the maps), "rare" (at most 20%), else
"map-dependent"; and its statistic on every map. Per map: its text, generator seed and
verdicts.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from ..atomic import atomic_write_bytes, atomic_write_json, finite

VERDICTS = ("holds", "does not hold", "unclear", "not run")
MODEL_PROPERTY, RARE = 0.95, 0.20
JSON, MARKDOWN = "robustness.json", "ROBUSTNESS.md"


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[Optional[float], Optional[float]]:
    """The 95% Wilson score interval of a proportion k/n (None, None for n = 0)."""
    if n == 0:
        return None, None
    p = k / n
    d = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / d
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, mid - half), min(1.0, mid + half)


def classify(fraction: Optional[float]) -> str:
    """model property (≥ 95% of the maps), rare (≤ 20%), else map-dependent."""
    if fraction is None:
        return "not judged"
    if fraction >= MODEL_PROPERTY:
        return "model property"
    if fraction <= RARE:
        return "rare"
    return "map-dependent"


def settled(fraction: Optional[float], lo: Optional[float], hi: Optional[float]) -> bool:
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


def claim_summary(claim: dict, results: Sequence[dict]) -> dict[str, Any]:
    """One claim over the maps: counts, fraction holding [interval], class, statistic."""
    cid = claim["id"]
    vs = [r["verdicts"].get(cid, {}) for r in results]
    counts = {v: sum(x.get("verdict") == v for x in vs) for v in VERDICTS}
    n = counts["holds"] + counts["does not hold"] + counts["unclear"]
    frac = counts["holds"] / n if n else None
    lo, hi = wilson(counts["holds"], n)
    stats = [x.get("statistic") for x in vs]
    vals = np.array([s for s in stats if s is not None], float)
    thr = next((x.get("threshold") for x in vs if x.get("threshold") is not None), None)
    what = next((x.get("statistic_is") for x in vs if x.get("statistic_is")), "")
    desc = None
    if len(vals):
        q25, med, q75 = np.percentile(vals, [25, 50, 75])
        desc = {"n": int(len(vals)), "mean": float(vals.mean()), "median": float(med),
                "q25": float(q25), "q75": float(q75), "min": float(vals.min()), "max": float(vals.max())}
    return {"id": cid, "experiment": claim.get("experiment"), "section": claim.get("section"),
            "claim": claim.get("claim"), "counts": counts, "judged": n, "fraction": frac,
            "ci95": [lo, hi], "class": classify(frac), "settled": settled(frac, lo, hi),
            "statistic": {"is": what, "threshold": thr, "summary": desc, "per_map": stats}}


def feature(claim_id: str, results: Sequence[dict]) -> Optional[dict[str, Any]]:
    """The family variable (or symmetry) whose values split the claim's holding most: per
    value with at least max(5, 10% of the maps) maps (2 to 8 such values), the fraction
    holding; the variable with the largest gap between its values' fractions, if that gap
    is at least 30 points."""
    best = None
    least = max(5, len(results) // 10)
    names = {k for r in results for k in (r.get("values") or {}) if k not in ("W", "H")}
    for name in sorted(names):
        groups: dict[Any, list[bool]] = {}
        for r in results:
            v = r["verdicts"].get(claim_id, {}).get("verdict")
            if name in (r.get("values") or {}) and v in ("holds", "does not hold", "unclear"):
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


def feature_text(f: Optional[dict]) -> str:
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
        "claims": [{**claim_summary(c, results), "feature": feature(c["id"], results)} for c in claims],
        "maps": [{"index": r["index"], "seed": r["seed"], "map": r["map"], "marks": r.get("marks", {}),
                  "values": r.get("values", {}),
                  "verdicts": {k: v["verdict"] for k, v in r["verdicts"].items()},
                  "wall_s": r.get("wall_s")} for r in results],
    })


def _pct(x: Optional[float]) -> str:
    return "—" if x is None else f"{100 * x:.0f}%"


def _g(x: Any) -> str:
    if x is None:
        return "—"
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_g(v) for v in x) + "]"
    return f"{x:.3g}" if isinstance(x, float) else str(x)


def statistic_sentence(c: dict) -> str:
    """What the claim's statistic does across the maps, in one sentence."""
    st = c["statistic"]
    d = st["summary"]
    if not d:
        return "no numeric statistic."
    thr = st["threshold"]
    text = (f"{st['is'] or 'statistic'}: median {_g(d['median'])} (middle half {_g(d['q25'])} to "
            f"{_g(d['q75'])}, range {_g(d['min'])} to {_g(d['max'])}) over {d['n']} maps")
    vals = np.array([v for v in st["per_map"] if v is not None], float)
    if isinstance(thr, (int, float)):
        text += f"; above {_g(float(thr))} on {_pct(float((vals > thr).mean()))} of them"
    elif isinstance(thr, (list, tuple)) and len(thr) == 2:
        inside = ((vals >= thr[0]) & (vals <= thr[1])).mean()
        text += f"; within [{_g(thr[0])}, {_g(thr[1])}] on {_pct(float(inside))} of them"
    return text + "."


def table(summary: dict) -> str:
    """The claim table of ROBUSTNESS.md (also the generated block of docs/robustness.md)."""
    lines = ["| claim | holds on | 95% interval | class | holds / not / unclear | the statistic across maps "
             "| the map feature it depends on most |", "|---|---|---|---|---|---|---|"]
    for c in summary["claims"]:
        lo, hi = c["ci95"]
        k = c["counts"]
        cls = c["class"] + ("" if c.get("settled") else " (unsettled)")
        lines.append(f"| `{c['id']}` | {_pct(c['fraction'])} | [{_pct(lo)}, {_pct(hi)}] | {cls} | "
                     f"{k['holds']} / {k['does not hold']} / {k['unclear']} | {statistic_sentence(c)} | "
                     f"{feature_text(c.get('feature'))} |")
    return "\n".join(lines) + "\n"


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


def markdown(summary: dict, figures: Sequence[str]) -> str:
    """ROBUSTNESS.md."""
    s = summary
    out = [f"# How much of the thesis survives another map? Family {s['family']}\n",
           header(s),
           "A claim is a **model property** if it holds on at least 95% of the maps, **rare** if "
           "on at most 20%, else **map-dependent**; the interval is the 95% Wilson score "
           "interval of the fraction over maps (unclear verdicts count as not holding), and a "
           "class is *unsettled* while that interval still reaches into another class. The last "
           "column names the family variable whose values split the verdicts most (fraction "
           "holding per value with enough maps; shown if the gap is 30 points or more). Every "
           "verdict is the claim's own rule, the one REPORT.md uses "
           "(apfcli/report/thesis/claims).\n",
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
