"""Every rule that reads a number the thesis prints, in point form on the thesis' own Tables
7.1 and 7.2 (data.yaml): the same comparisons as the rule, on one value per cell, without
their tests (the thesis gives no per-run values). A rule that does not hold here contradicts
the source it operationalises (claims.rules_failing_on_thesis; a test fails on any)."""
from __future__ import annotations

from typing import Any

import numpy as np

from ....measure.stats import spearman
from .registry import on_thesis

OBST = ("max_obstacle_speed_100", "max_obstacle_hits_100")
LABEL = {"L1_kappa0": "κ = 0", "L1_kappa15": "κ = 15", "L4": "4", "L3b": "3b", "L3c": "3c"}


def table71_printed(thesis: dict[str, Any]) -> dict[str, dict[str, float]]:
    """Table 7.1 as printed: row key -> column -> value."""
    return {r["key"]: r["values"] for r in thesis["table7_1"]["rows"]}


def t72(thesis: dict[str, Any], m: str) -> tuple[list[float], list[float], np.ndarray]:
    """Table 7.2 as printed: (τ values, q values, the τ × q array of metric m)."""
    t = thesis["table7_2"]
    return [float(x) for x in t["tau"]], [float(x) for x in t["q"]], np.asarray(t[m], float)


def _col(rows, keys, m) -> str:
    return ", ".join(f"{LABEL[k]} {rows[k][m]:g}" for k in keys)


@on_thesis("level4_best_reward")
def th_level4_best(thesis, c):
    r = table71_printed(thesis)
    return (all(r["L4"]["r_avg"] > v["r_avg"] for k, v in r.items() if k != "L4"),
            "Table 7.1 r_avg: " + _col(r, r, "r_avg"))


@on_thesis("level1_safer_than_level4")
def th_level1_safer(thesis, c):
    r = table71_printed(thesis)
    ok = all(r["L4"][m] > r[k][m] for m in OBST for k in ("L1_kappa0", "L1_kappa15"))
    return ok, "; ".join(f"{m}: {_col(r, ('L1_kappa0', 'L1_kappa15', 'L4'), m)}" for m in OBST)


@on_thesis("walls_hit_more_than_obstacles")
def th_walls(thesis, c):
    r = table71_printed(thesis)
    keys = ("L1_kappa0", "L1_kappa15", "L4")
    ok = all(r[k]["max_wall_hits_100"] > r[k]["max_obstacle_hits_100"]
             and r[k]["max_wall_speed_100"] > r[k]["max_obstacle_speed_100"] for k in keys)
    return ok, "; ".join(f"{LABEL[k]}: wall / obstacle number {r[k]['max_wall_hits_100']:g} / "
                         f"{r[k]['max_obstacle_hits_100']:g}, velocity {r[k]['max_wall_speed_100']:g}"
                         f" / {r[k]['max_obstacle_speed_100']:g}" for k in keys)


@on_thesis("level3c_most_collisions")
def th_3c_most(thesis, c):
    r = table71_printed(thesis)
    ok = all(r["L3c"][m] > r[k][m] for m in OBST for k in r if k != "L3c")
    return ok, ("the thesis prints no averages; its maxima (Table 7.1): "
                + "; ".join(f"{m}: {_col(r, r, m)}" for m in OBST))


@on_thesis("kappa15_fewer_collisions_than_3b")
def th_k15_vs_3b(thesis, c):
    r = table71_printed(thesis)
    cols = ("max_obstacle_speed_100", "max_obstacle_hits_100", "max_wall_speed_100",
            "max_wall_hits_100")
    return (all(r["L3b"][m] > r["L1_kappa15"][m] for m in cols),
            "; ".join(f"{m}: {_col(r, ('L1_kappa15', 'L3b'), m)}" for m in cols))


@on_thesis("level1_k15_similar_reward_to_3b")
def th_similar(thesis, c):
    r = table71_printed(thesis)
    share = float((c.get("params") or {}).get("margin", 0.10))
    bar = share * abs(r["L4"]["r_avg"] - r["L1_kappa0"]["r_avg"])
    d = abs(r["L1_kappa15"]["r_avg"] - r["L3b"]["r_avg"])
    return d <= bar, f"|Δ r_avg| = {d:.4g}, the margin {share:g} × |4 − κ = 0| = {bar:.4g}"


@on_thesis("kappa0_safest")
def th_k0_safest(thesis, c):
    r = table71_printed(thesis)
    m = "max_obstacle_speed_100"
    return all(r["L1_kappa0"][m] < v[m] for k, v in r.items() if k != "L1_kappa0"), _col(r, r, m)


@on_thesis("apf_improves_safety")
def th_apf_safety(thesis, c):
    r = table71_printed(thesis)
    m = "max_obstacle_speed_100"
    return (r["L1_kappa15"][m] < r["L4"][m],
            f"the thesis prints no safmet for Table 7.1's rows; its {m}: "
            + _col(r, ("L1_kappa15", "L4"), m))


@on_thesis("level3_no_marked_safety_benefit")
def th_level3_safety(thesis, c):
    r = table71_printed(thesis)
    share = float((c.get("params") or {}).get("margin", 0.2))
    m = "max_obstacle_speed_100"
    ok = all(r[k][m] > (1 - share) * r["L4"][m] for k in ("L3b", "L3c"))
    return ok, (f"the thesis prints no safmet for Table 7.1's rows; its {m}: "
                + _col(r, ("L3b", "L3c", "L4"), m) + f"; a marked benefit: below "
                f"{1 - share:g} × level 4's")


@on_thesis("table72_best_reward_at_tau5")
def th_best_tau5(thesis, c):
    taus, qs, r = t72(thesis, "r_avg")
    t0 = float((c.get("params") or {}).get("tau", 5))
    i, k = np.unravel_index(np.argmax(r), r.shape)
    return taus[i] == t0, f"best cell {r[i, k]:g} at τ = {taus[i]:g}, q = {qs[k]:g}"


def _best_q_rows(thesis, m: str, better) -> tuple[int, int, list[str]]:
    taus, qs, r = t72(thesis, m)
    k0 = qs.index(0.0)
    wins, txt = 0, []
    for i, t in enumerate(taus):
        others = [r[i, k] for k, q in enumerate(qs) if q > 0]
        best = max(others) if better == "higher" else min(others)
        won = best > r[i, k0] if better == "higher" else best < r[i, k0]
        wins += won
        txt.append(f"τ = {t:g}: best q > 0 {best:g} vs q = 0 {r[i, k0]:g}")
    return wins, len(taus), txt


@on_thesis("level3b_performance_benefits_from_q")
def th_q_perf(thesis, c):
    wins, n, txt = _best_q_rows(thesis, "r_avg", "higher")
    return wins * 2 > n, f"{wins}/{n} τ rows: " + "; ".join(txt)


@on_thesis("level3b_no_safety_benefit_from_q")
def th_q_safety(thesis, c):
    taus, qs, s = t72(thesis, "safmet")
    share = float((c.get("params") or {}).get("margin", 0.2))
    k0 = qs.index(0.0)
    rel = [(np.mean([s[i, k] for k, q in enumerate(qs) if q > 0]) - s[i, k0]) / s[i, k0]
           for i in range(len(taus))]
    return (float(np.mean(rel)) > -share,
            "relative change of safmet, q > 0 against q = 0, per τ row: "
            + ", ".join(f"{x:+.1%}" for x in rel) + f"; mean {np.mean(rel):+.1%}; a benefit: "
            f"below −{share:.0%}")


@on_thesis("table72_q40_best_safety")
def th_q40(thesis, c):
    taus, qs, s = t72(thesis, "safmet")
    q0 = float((c.get("params") or {}).get("q", 40))
    ks = [k for k, q in enumerate(qs) if q > 0]
    best = {qs[k]: float(s[:, k].min()) for k in ks}
    q_best = min(best, key=best.get)
    return q_best == q0, "lowest cell of each q > 0 column: " + ", ".join(
        f"q = {q:g}: {v:g}" for q, v in best.items())


@on_thesis("lowest_safmet_at_q0")
def th_lowest_q0(thesis, c):
    taus, qs, s = t72(thesis, "safmet")
    i, k = np.unravel_index(np.argmin(s), s.shape)
    return qs[k] == 0.0, f"lowest safmet cell {s[i, k]:g} at τ = {taus[i]:g}, q = {qs[k]:g}"


@on_thesis("low_tau_best")
def th_low_tau(thesis, c):
    taus, _, r = t72(thesis, "r_avg")
    _, _, s = t72(thesis, "safmet")
    rm, sm = r.mean(axis=1), s.mean(axis=1)
    rr, rs = spearman(taus, rm), spearman(taus, sm)
    ok = rr < 0 and rm[-1] < rm[0] and rs > 0 and sm[-1] > sm[0]
    return ok, (f"row means over q, r_avg by τ: {', '.join(f'{x:.1f}' for x in rm)} (ρ = {rr:.2f}); "
                f"safmet: {', '.join(f'{x:.4f}' for x in sm)} (ρ = {rs:.2f})")
