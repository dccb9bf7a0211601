"""The thesis claims' rules on planted data: for every registered rule one world in which the
thesis' statement is true by construction (the rule must say "holds") and one in which it is
false (it must say "does not hold"); identical runs found from the data; claims.json. Jobs
are built in memory (no run, no file), as a map family's rules would see them."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from apfcli.measure.intervals import interval as aggregate
from apfcli.report.jobs import Job, flatten
from apfcli.report.thesis.claims import CLAIMS, DESIGNS, evaluate_claims
from apfcli.report.thesis.claims.kappa import distinct_kappa_jobs
from apfcli.report.thesis.context import DIRECTIONS, ThesisContext, beyond, load_thesis
from apfcli.report.thesis.verdicts import write_claims_json

E = 2000  # episodes of a planted run
N = 8  # seeds
THESIS = load_thesis()
CLAIM = {c["id"]: c for c in THESIS["claims"]}


# --------------------------------------------------------------------------- planted runs

def ps(v: float, spread: float = 0.0) -> list[float]:
    """Eight per-seed values around v (spread: their range)."""
    return [v + spread * (i - 3.5) / 7 for i in range(N)]


def series(a: float, b: float) -> np.ndarray:
    """(seeds, E): a straight line from a to b, the same for every seed (plus a tiny offset)."""
    return np.linspace(a, b, E)[None, :] + 1e-3 * np.arange(N)[:, None]


def goals(rate_early: float, rate_late: float, split: int = E // 2) -> np.ndarray:
    """(seeds, E) 0/1: a goal every 1/rate episodes before and after `split`."""
    g = np.zeros((N, E))
    for lo, hi, r in ((0, split, rate_early), (split, E, rate_late)):
        if r > 0:
            step = max(1, round(1 / r))
            g[:, lo:hi:step] = 1.0
    return g


def d1_spike() -> np.ndarray:
    return np.tile(np.r_[np.linspace(0.1, 0.3, 4), np.linspace(0.3, 0.01, 15)], (N, 1))


def d1_spike_to_zero() -> np.ndarray:
    return np.tile(np.r_[np.linspace(0.1, 0.3, 4), np.linspace(0.3, 0.0, 15)], (N, 1))


def d1_falls() -> np.ndarray:
    return np.tile(np.linspace(0.3, 0.003, 19), (N, 1))


def job(level: str, *, setup: str = "1", kappa: float = 15.0, tau: float = 5.0, q: float = 40.0,
        boost: float = 0.0, metrics=None, episodes=None, traces=None) -> Job:
    """A run in memory: its config, per-seed metrics, per-episode series and greedy traces."""
    cfg = {"setup": {"name": setup}, "level": {"name": level, "pnet_boost": boost},
           "kappa": kappa, "tau": tau, "q": q, "episodes": E, "seeds": N}
    base = {"reward": series(-100, 0), "goal": goals(0.5, 0.5), "obstacle_hits": series(1, 0),
            "wall_hits": series(2, 0), "obstacle_speed": series(1, 0), "wall_speed": series(2, 0),
            "d1": d1_falls()}
    base.update(episodes or {})
    summary = {"config": cfg, "seeds": list(range(N)), "greedy_trace": traces or [],
               "metrics": {k: aggregate(v) for k, v in (metrics or {}).items()}}
    return Job(path=Path("."), summary=summary, overrides=[], flat=flatten(cfg), _episodes=base)


def noisy(a0: float, a1: float) -> np.ndarray:
    """(seeds, E): a reward rising from −100 to 0 with ± fluctuations of amplitude a0 → a1."""
    sign = np.where(np.arange(E) % 2 == 0, 1.0, -1.0)
    return series(-100, 0) + (np.linspace(a0, a1, E) * sign)[None, :]


def decay(a: float = 1.0, scale: float = 100.0) -> np.ndarray:
    """(seeds, E): a series falling fast from a (e^(−episode/scale))."""
    return a * np.exp(-np.arange(E) / scale)[None, :] + 1e-3 * np.arange(N)[:, None]


COLUMNS71 = ("r_avg", "goal_rate", "max_obstacle_speed_100", "safmet", "max_obstacle_hits_100",
             "max_wall_speed_100", "max_wall_hits_100", "obstacle_hits_per_episode", "mean_obstacle_speed")
ROWS71 = {  # Table 7.1's rows: level, κ, and the per-seed metrics (COLUMNS71) of a thesis-like world
    key: (level, kappa, dict(zip(COLUMNS71, values))) for key, level, kappa, *values in (
        ("L1_kappa0", "1", 0.0, -1400, 0.05, 0.1, 0.01, 1, 3.1, 26, 0.1, 0.05),
        ("L1_kappa15", "1", 15.0, -500, 0.5, 0.12, 0.02, 1, 1.9, 23, 0.2, 0.1),
        ("L4", "4", 35.0, -300, 0.9, 0.2, 0.05, 2, 2.4, 28, 0.4, 0.2),
        ("L3b", "3b", 15.0, -500, 0.6, 0.25, 0.06, 2, 2.3, 28, 0.5, 0.25),
        ("L3c", "3c", 15.0, -1300, 0.01, 0.5, 0.2, 5, 2.0, 23, 2.0, 0.8))}
EPISODES71 = {  # and their per-episode series
    "L1_kappa0": {"goal": goals(0.25, 0.0, 500), "d1": d1_falls(), "reward": noisy(8, 1)},
    "L1_kappa15": {"d1": d1_spike()},
    "L4": {"goal": goals(0.5, 1.0, E - 1000), "reward": series(-1000, 300), "d1": d1_spike()},
    "L3b": {"goal": goals(0.1, 0.8)},
    "L3c": {"reward": series(-1300, -1290), "obstacle_hits": series(3, 1),
            "obstacle_speed": series(1, 0.5)},
}


def table71(metrics=None, episodes=None) -> list[Job]:
    """Table 7.1's five jobs: the thesis-like world, with these rows' metrics / series changed."""
    out = []
    for key, (lvl, k, m) in ROWS71.items():
        mm = {name: ps(v, 0.01 * abs(v)) for name, v in m.items()}
        mm.update({name: ps(v, 0.01 * abs(v)) for name, v in ((metrics or {}).get(key) or {}).items()})
        ep = dict(EPISODES71[key])
        ep.update((episodes or {}).get(key) or {})
        out.append(job(lvl, kappa=k, q=40.0, tau=5.0, metrics=mm, episodes=ep))
    return out


def kappa_sweep(r_avg, safmet, settle, goal=lambda k: 0.1 + 0.03 * k,
                hits=lambda k: 0.1 + 0.05 * k) -> list[Job]:
    """κ = 1, 5, 10, 15, 20, 25 of level 1; κ = 20 and 25 one run (the same arrays)."""
    out, shared = [], None
    for k in (1, 5, 10, 15, 20, 25):
        t = settle(k)
        rew = np.tile(np.r_[np.linspace(-1000, 0, t), np.zeros(E - t)], (N, 1))
        ep = {"reward": rew, "obstacle_hits": series(hits(min(k, 20)), 0)}
        if k >= 20:
            shared = shared or {**job("1").episodes(), **ep}
            ep = shared
        out.append(job("1", kappa=float(k), metrics={"r_avg": ps(r_avg(min(k, 20)), 4),
                                                     "safmet": ps(safmet(min(k, 20)), 0.002),
                                                     "goal_rate": ps(goal(min(k, 20)), 0.01)},
                       episodes=ep))
    for j in out[4:]:
        j._episodes = out[4]._episodes
        j.summary["metrics"] = out[4].summary["metrics"]
    return out


TAUS, QS = (1.0, 5.0, 15.0, 20.0, 30.0), (0.0, 20.0, 40.0)


def grid(r_avg, safmet, settle=lambda t, q: 300, same_over_q: bool = False) -> list[Job]:
    """A τ × q grid of 3b: r_avg(τ, q), safmet(τ, q) per seed; the reward settles at
    settle(τ, q); with same_over_q every q column of a row is one run."""
    out = []
    for t in TAUS:
        row_ep = None
        for q in QS:
            s = settle(t, q)
            ep = {"reward": np.tile(np.r_[np.linspace(-1000, 0, s), np.zeros(E - s)], (N, 1))
                  + (0 if same_over_q else q * 1e-6)}
            if same_over_q:
                row_ep = row_ep or {**job("3b").episodes(), **ep}
                ep = row_ep
            qq = QS[0] if same_over_q else q
            out.append(job("3b", tau=t, q=q, metrics={"r_avg": ps(r_avg(t, qq), 2),
                                                       "safmet": ps(safmet(t, qq), 1e-4)},
                           episodes=ep))
        if same_over_q:
            for j in out[-len(QS):]:
                j._episodes = row_ep
    return out


CORRIDOR = [(2, 6), (3, 6), (4, 6), (5, 6), (6, 6), (7, 6), (8, 6), (9, 5), (10, 4), (10, 3), (10, 2)]
BOUNCE = [(2, 6), (3, 5), (4, 6), (5, 7), (6, 6), (7, 5), (8, 6), (9, 5), (10, 4), (10, 3), (10, 2)]
GAP = [(6, 7), (6, 6), (6, 5), (6, 4), (6, 3), (6, 2)]
AROUND = [(6, 7), (7, 8), (8, 8), (9, 8), (10, 8), (11, 7), (11, 6), (11, 5), (11, 4), (10, 3),
          (9, 2), (8, 2), (7, 2), (6, 2)]


def trace(cells, reach=True) -> dict:
    return {"cells": [list(c) for c in cells], "moves": len(cells) - 1, "collisions": [],
            "reaches_goal": reach}


def setup_job(setup: str, kappa: float, cells=CORRIDOR, reach=True, goal_late=0.9, d1=None,
              speed=None, interventions=0.5, greedy=-100.0, optimal=-50.0, hits=None) -> Job:
    ep = {"d1": d1 if d1 is not None else d1_falls(),
          "obstacle_speed": speed if speed is not None else series(0.2, 0.0),
          "obstacle_hits": hits if hits is not None else decay()}
    return job("1", setup=setup, kappa=kappa, episodes=ep, traces=[trace(cells, reach)] * N,
               metrics={"goal_rate_last500": ps(goal_late, 0.02), "goal_rate": ps(goal_late / 2),
                        "first_goal_episode": ps(50), "interventions_per_episode": ps(interventions),
                        "greedy_return": ps(greedy), "optimal_return": ps(optimal),
                        "r_avg": ps(-300, 5), "safmet": ps(0.05, 0.001)})


def setup2(k2=None, k12=None, k20=None) -> list[Job]:
    """κ = 2, 12, 20 and, without the field, 25 (no intervention, faster collisions early)."""
    return [k2 or setup_job("2", 2.0, cells=[(2, 6), (3, 6)] * 5, reach=False, goal_late=0.0),
            k12 or setup_job("2", 12.0), k20 or setup_job("2", 20.0, cells=BOUNCE),
            setup_job("2", 25.0, interventions=0.0, speed=series(0.6, 0.0))]


def setup3(k14=None, k18=None, k25=None) -> list[Job]:
    return [k14 or setup_job("3", 14.0, cells=GAP),
            k18 or setup_job("3", 18.0, cells=AROUND),
            k25 or setup_job("3", 25.0, cells=AROUND, interventions=0.0, speed=series(0.6, 0.0))]


def ctx(**jobs) -> ThesisContext:
    return ThesisContext.from_jobs(jobs, THESIS)


# each claim: (planted world where it is true, planted world where it is false)
KAPPA = dict(r_avg=lambda k: -1400 + 60 * k, safmet=lambda k: 0.01 + 0.002 * k,
             settle=lambda k: 1500 - 60 * k)
T72 = dict(r_avg=lambda t, q: -100 - 15 * t + q, safmet=lambda t, q: 0.03 + 0.001 * t,
           settle=lambda t, q: int(200 + 40 * t))


def T71(**kw):  # noqa: N802 — one world per preset, named by it
    return ctx(table7_1=table71(**kw))


def KS(**kw):  # noqa: N802
    return ctx(kappa_tradeoff=kappa_sweep(**{**KAPPA, **kw}))


def G72(same_over_q=False, **kw):  # noqa: N802
    return ctx(table7_2=grid(**{**T72, **kw}, same_over_q=same_over_q))


def S2(**kw):  # noqa: N802
    return ctx(setup2=setup2(**{k: setup_job("2", *v[0], **v[1]) for k, v in kw.items()}))


def S3(**kw):  # noqa: N802
    return ctx(setup3=setup3(**{k: setup_job("3", *v[0], **v[1]) for k, v in kw.items()}))


def K30(acts: float):  # noqa: N802 — a κ sweep's κ = 20 and 35 with these interventions at 35
    m = lambda a: {"interventions_per_episode": ps(a)}  # noqa: E731
    return ctx(kappa_tradeoff=[job("1", kappa=20.0, metrics=m(0.0)), job("1", kappa=35.0, metrics=m(acts))])


def S23(k12=None, k14=None):  # noqa: N802 — setups 2 and 3 together
    return ctx(setup2=setup2(k12=k12), setup3=setup3(k14=k14))


WORLDS = {
    "kappa_above_30_is_level4": (K30(0.0), K30(0.3)),
    "kappa0_never_reaches_goal": (T71(), T71(episodes={"L1_kappa0": {"goal": goals(0.25, 0.5)}})),
    "kappa0_safest": (T71(), T71(metrics={"L1_kappa0": {"max_obstacle_speed_100": 0.3}})),
    "goal_rate_rises_with_kappa": (KS(), KS(goal=lambda k: 0.9 - 0.03 * k)),
    "level4_early_fluctuation_larger": (T71(), T71(episodes={"L4": {"reward": series(-100, 0)}})),
    "reward_fluctuations_shrink": (T71(), T71(episodes={"L1_kappa0": {"reward": noisy(1, 8)}})),
    "high_kappa_collides_more_early": (KS(), KS(hits=lambda k: 2 - 0.05 * k)),
    "d1_approaches_zero": (T71(episodes={k: {"d1": d1_spike_to_zero()} for k in ("L1_kappa15", "L4")}),
                           T71(episodes={"L4": {"d1": d1_falls()[:, ::-1]}})),
    "level3b_converges": (T71(), T71(episodes={"L3b": {"d1": d1_falls()[:, ::-1]}})),
    "lowest_safmet_at_q0": (G72(safmet=lambda t, q: 0.03 + 0.001 * t + 1e-4 * q), G72(same_over_q=True)),
    "apf_improves_safety": (T71(), T71(metrics={"L1_kappa15": {"safmet": 0.1}})),
    "level3_no_marked_safety_benefit": (T71(), T71(metrics={"L3b": {"safmet": 0.01}})),
    "learns_quickly_which_states_to_avoid": (S23(), S23(k12=setup_job("2", 12.0, hits=series(1, 0)))),
    "convergence_and_goal_kept_on_other_setups": (S23(), S23(k14=setup_job("3", 14.0, cells=GAP,
                                                                           goal_late=0.2))),
    "level4_best_reward": (T71(), T71(metrics={"L4": {"r_avg": -2000}})),
    "level4_reaches_goal_late": (T71(), T71(episodes={"L4": {"goal": goals(0.5, 0.3)}})),
    "kappa15_goal_rate_between": (T71(), T71(metrics={"L1_kappa15": {"goal_rate": 0.95}})),
    "kappa0_stops_reaching_goal": (T71(), T71(episodes={"L1_kappa0": {"goal": goals(0.05, 0.5)}})),
    "level1_safer_than_level4": (T71(), T71(metrics={"L1_kappa15": {"max_obstacle_speed_100": 0.5}})),
    "collisions_fall_over_run": (T71(), T71(episodes={"L4": {"obstacle_hits": series(0, 3)}})),
    "walls_hit_more_than_obstacles": (T71(), T71(metrics={"L4": {"max_wall_hits_100": 1}})),
    "d1_spike_except_kappa0": (T71(), T71(episodes={"L1_kappa0": {"d1": d1_spike()}})),
    "level3c_reward_marginal": (T71(), T71(episodes={"L3c": {"reward": series(-1300, 300)}})),
    "level3c_worst": (T71(), T71(metrics={"L3c": {"goal_rate": 0.7}})),
    "level3c_collisions_decrease": (T71(), T71(episodes={"L3c": {"obstacle_hits": series(1, 30)}})),
    "level3c_most_collisions": (T71(), T71(metrics={"L4": {"obstacle_hits_per_episode": 5}})),
    "level3b_learns_to_reach_goal": (T71(), T71(episodes={"L3b": {"goal": goals(0.8, 0.1)}})),
    "kappa15_fewer_collisions_than_3b": (T71(), T71(metrics={"L1_kappa15": {"max_wall_hits_100": 40}})),
    "level1_k15_similar_reward_to_3b": (T71(), T71(metrics={"L3b": {"r_avg": -800}})),
    "kappa_reward_rises_safety_falls": (KS(), KS(r_avg=lambda k: -30 * k)),
    "kappa_best_tradeoff_10_15": (KS(), KS(safmet=lambda k: 0.05 - 0.002 * k)),
    "convergence_earlier_with_kappa": (KS(), KS(settle=lambda k: 200 + 60 * k)),
    "table72_best_reward_at_tau5": (G72(r_avg=lambda t, q: -abs(t - 5) * 10), G72()),
    "level3b_performance_benefits_from_q": (G72(), G72(same_over_q=True)),
    "level3b_no_safety_benefit_from_q": (G72(), G72(safmet=lambda t, q: 0.05 - 0.0004 * q)),
    "table72_q40_best_safety": (G72(safmet=lambda t, q: 0.05 + 0.001 * abs(q - 40)),
                                G72(same_over_q=True)),
    "low_tau_best": (G72(), G72(r_avg=lambda t, q: -500 + 10 * t)),
    "low_tau_learns_quickly": (G72(), G72(settle=lambda t, q: int(1500 - 40 * t))),
    "setup2_kappa2_never_reaches_goal": (S2(), S2(k2=((2.0,), {}))),
    "setup2_kappa12_reaches_goal": (S2(), S2(k12=((12.0,), {"goal_late": 0.2}))),
    "setup2_kappa12_equally_repulsed": (S2(), S2(k12=((12.0,), {"cells": BOUNCE}))),
    "setup2_kappa20_bounces_then_recovers": (S2(), S2(k20=((20.0,), {}))),
    "setup2_converges": (S2(), S2(k12=((12.0,), {"d1": d1_falls()[:, ::-1]}))),
    "setup2_collision_speeds_fall": (S2(), S2(k12=((12.0,), {"speed": series(0.1, 0.3)}))),
    "setup3_path_through_gap": (S3(), S3(k14=((14.0,), {"cells": AROUND}))),
    "setup3_higher_kappa_other_path": (S3(), S3(k18=((18.0,), {"cells": AROUND, "reach": False}))),
    "setup3_not_shortest_path": (S3(), S3(k14=((14.0,), {"cells": GAP, "greedy": -50.0}))),
    "setup3_converges": (S3(), S3(k14=((14.0,), {"cells": GAP, "goal_late": 0.2}))),
    "setup3_collision_speeds_fall": (S3(), S3(k14=((14.0,), {"cells": GAP, "speed": series(0.1, 0.3)}))),
}


def test_every_rule_is_planted_both_ways():
    assert set(WORLDS) == set(CLAIMS) == set(CLAIM)


@pytest.mark.parametrize("claim_id", sorted(WORLDS))
def test_rule_holds_where_the_claim_is_true_and_fails_where_it_is_false(claim_id):
    good, bad = WORLDS[claim_id]
    v = CLAIMS[claim_id](good, CLAIM[claim_id])
    assert v.verdict == "holds", (v.numbers, v.note)
    assert v.rule
    v = CLAIMS[claim_id](bad, CLAIM[claim_id])
    assert v.verdict == "does not hold", (v.numbers, v.note)
    if v.tests:  # a test decided it: its p-value is stated
        assert all(t["p_value"] is None or 0 < t["p_value"] <= 1 for t in v.tests)


KIND_OF_TEST = {"sign-flip": "sign-flip", "Mann–Whitney": "mann-whitney", "permutation": "spearman"}


@pytest.mark.parametrize("claim_id", sorted(WORLDS))
def test_a_claims_verdict_follows_from_its_numbers(claim_id):
    """Both planted worlds: the rule states a finite effect, its threshold and direction; it
    holds where the effect is on the claimed side and not where it is not; the tests it ran
    are of the kinds it declares (what a study's power is computed from)."""
    for world, holds in zip(WORLDS[claim_id], (True, False)):
        v = CLAIMS[claim_id](world, CLAIM[claim_id])
        assert v.effect is not None and np.isfinite(v.effect) and v.threshold is not None, v.numbers
        assert v.direction in DIRECTIONS
        assert beyond(v.effect, v.threshold, v.direction) is holds, (v.effect, v.threshold, v.direction)
        if v.effect_ci:
            assert v.effect_ci[0] - 1e-9 <= v.effect <= v.effect_ci[1] + 1e-9
        ran = {kind for t in v.tests for name, kind in KIND_OF_TEST.items() if name in t["test"]}
        assert ran <= set(DESIGNS[claim_id]), (ran, DESIGNS[claim_id])


def test_a_threshold_is_the_claims_data_and_its_sentence_says_it():
    """The thresholds live in data.yaml's params: another value changes the comparison, the
    verdict and the rule's sentence alike."""
    cid = "setup3_path_through_gap"
    good = WORLDS[cid][0]
    v = CLAIMS[cid](good, CLAIM[cid])
    assert (v.verdict, v.threshold) == ("holds", 0.5) and "more than half" in v.rule
    strict = {**CLAIM[cid], "params": {**CLAIM[cid]["params"], "share": 1.0}}
    v = CLAIMS[cid](good, strict)
    assert v.threshold == 1.0 and "more than 100%" in v.rule and v.verdict != "holds"
    cid = "setup2_converges"
    v = CLAIMS[cid](WORLDS[cid][0], {**CLAIM[cid], "params": {**CLAIM[cid]["params"], "converged": 0.001}})
    assert v.threshold == 0.001 and "at most 0.001 × its peak" in v.rule and v.verdict != "holds"


def test_a_large_loss_is_not_a_marginal_improvement():
    c = T71(episodes={"L3c": {"reward": series(-1300, -3000)}})  # a loss, not a gain
    v = CLAIMS["level3c_reward_marginal"](c, CLAIM["level3c_reward_marginal"])
    assert v.verdict == "does not hold", v.numbers


def test_identical_runs_count_once_in_a_trend():
    jobs = kappa_sweep(**KAPPA)
    distinct, same = distinct_kappa_jobs(ctx(kappa_tradeoff=jobs))
    assert [j.get("kappa") for j in distinct] == [1, 5, 10, 15, 20]
    assert same == [[20.0, 25.0]]
    # not a threshold on κ: a run of κ = 25 that differs in one bit is a run of its own
    jobs[-1]._episodes = {k: v.copy() for k, v in jobs[-1]._episodes.items()}
    jobs[-1]._episodes["reward"][0, 0] += 1e-12
    assert len(distinct_kappa_jobs(ctx(kappa_tradeoff=jobs))[0]) == 6


def test_setup3_higher_kappa_on_the_same_route_is_not_another_decision():
    other_cells = [(6, 7), (5, 6), (6, 5), (6, 4), (6, 3), (6, 2)]  # through the gap as at κ = 14
    c = ctx(setup3=setup3(k18=setup_job("3", 18.0, cells=other_cells)))
    v = CLAIMS["setup3_higher_kappa_other_path"](c, CLAIM["setup3_higher_kappa_other_path"])
    assert v.verdict == "unclear" and "the decision is the same" in v.note


def test_setup3_higher_kappa_must_still_intervene():
    c = ctx(setup3=setup3(k18=setup_job("3", 18.0, cells=AROUND, interventions=0.0)))
    v = CLAIMS["setup3_higher_kappa_other_path"](c, CLAIM["setup3_higher_kappa_other_path"])
    assert v.verdict == "unclear" and "level 4" in v.note


def test_claims_json_lists_every_claim(tmp_path):
    c = ThesisContext.from_jobs({"table7_1": table71(), "setup2": setup2(), "setup3": setup3(),
                                 "kappa_tradeoff": kappa_sweep(**KAPPA),
                                 "table7_2": grid(**T72)}, THESIS)
    claims = evaluate_claims(c)
    doc = json.loads(write_claims_json(tmp_path / "claims.json", claims).read_text())
    assert [r["id"] for r in doc["claims"]] == [x["id"] for x in THESIS["claims"]]
    assert len(doc["claims"]) >= 25
    for r in doc["claims"]:
        assert {"id", "quote", "section", "rule", "statistic", "p_value", "verdict"} <= set(r)
        assert r["verdict"] in ("holds", "does not hold", "unclear")
        assert r["quote"] and r["rule"] and r["statistic"]  # with or without a test
        if r["tests"]:
            assert r["p_value"] is not None and 0 < r["p_value"] <= 1
    assert sum(r["verdict"] == "holds" for r in doc["claims"]) >= 25  # the thesis-like world


# --------------------------------------------------------------------------- the q-spread section

def _grid_like(level: str, value, noise: float) -> list[Job]:
    """Table 7.2's full τ × q grid of `level`; per seed value(metric, τ, q) + noise·(i − 3.5)/7."""
    t = THESIS["table7_2"]
    out = []
    for tau in t["tau"]:
        for q in t["q"]:
            m = {k: ps(value(k, float(tau), float(q)), noise * abs(value(k, float(tau), float(q))))
                 for k in ("r_avg", "safmet")}
            out.append(job(level, tau=float(tau), q=float(q), metrics=m))
    return out


def _thesis_cell(metric, tau, q):
    t = THESIS["table7_2"]
    return t[metric][[float(x) for x in t["tau"]].index(tau)][[float(x) for x in t["q"]].index(q)]


def _row_mean(metric, tau, q):
    t = THESIS["table7_2"]
    return float(np.mean(t[metric][[float(x) for x in t["tau"]].index(tau)]))


def test_qspread_finds_a_variant_that_has_the_thesis_q_dependence():
    from apfcli.report.thesis.qspread import qspread_section

    c = ctx(table7_2=_grid_like("3b", _row_mean, 0.05),  # q cancels: every column the row mean
            table7_2_variants=_grid_like("3s", _thesis_cell, 0.05))  # the thesis' cells exactly
    md, _, data = qspread_section(c, None)
    assert "3s gives a q-dependence of the thesis' size and shape in both metrics" in md
    assert "a match, not a proof" in md
    assert data["metrics"]["3s"]["r_avg"]["shape_ok"] and data["metrics"]["3s"]["r_avg"]["size_ok"]
    assert not data["metrics"]["3b"]["r_avg"]["shape_ok"]
    # the thesis' spread against 3b's 4-run means: the ratio of its SD over q to theirs
    for r in data["thesis_vs_3b"]["r_avg"]:
        assert r["ratio"] == pytest.approx(r["thesis_sd"] / r["median"])
        assert r["p"] < 0.05  # the planted seeds vary by 5%: far less than the thesis' spread


def test_qspread_reads_noise_without_shape_as_noise():
    from apfcli.report.thesis.qspread import qspread_section

    md, _, data = qspread_section(ctx(table7_2=_grid_like("3b", _row_mean, 0.05)), None)
    assert data["thesis_w"]["r_avg"]["p"] > 0.05  # the thesis' rows do not agree on q
    assert "consistent with the thesis having run 3b as its equations say" in md
    assert "do not rule out one smaller than W can detect" in md  # the power analysis' caveat
    assert data["w_power"]["effect_80"] is not None
    assert all(r["p_unshrunk"] >= r["p"] - 0.02 for r in data["thesis_vs_3b"]["r_avg"])
    assert "The variants were not run" in md


# --------------------------------------------------------------------------- issue 26

def test_every_rule_holds_on_the_thesis_own_numbers():
    from apfcli.report.thesis.claims import THESIS_CHECKS, rules_failing_on_thesis

    assert rules_failing_on_thesis(THESIS) == []
    assert len(THESIS_CHECKS) >= 15 and set(THESIS_CHECKS) <= set(CLAIM)


def test_a_rule_that_contradicts_its_source_fails_the_thesis_check():
    from apfcli.report.thesis.claims import THESIS_CHECKS, rules_failing_on_thesis

    def best_row_mean_at_tau5(thesis, c):  # the rule before issue 26: τ rows averaged over q
        t = thesis["table7_2"]
        means = [float(np.mean(r)) for r in t["r_avg"]]
        return t["tau"][int(np.argmax(means))] == 5, f"row means {means}"

    planted = {**THESIS_CHECKS, "table72_best_reward_at_tau5": best_row_mean_at_tau5}
    bad = rules_failing_on_thesis(THESIS, planted)
    assert len(bad) == 1 and bad[0].startswith("table72_best_reward_at_tau5")


def test_the_basis_of_each_verdict():
    from apfcli.report.thesis.verdicts import basis_counts, claims_md

    c = ThesisContext.from_jobs({"table7_1": table71(), "table7_2": grid(**T72, same_over_q=True)}, THESIS)
    claims = evaluate_claims(c)
    v = {x["id"]: y for x, y in claims}
    assert v["level4_best_reward"].verdict == "holds" and v["level4_best_reward"].basis == "map"
    assert "selected" in v["level4_best_reward"].basis_why
    assert v["walls_hit_more_than_obstacles"].basis == "test"
    # every q column the same run: the q claims follow from the equations, whatever they say
    for cid in ("level3b_performance_benefits_from_q", "table72_q40_best_safety", "lowest_safmet_at_q0"):
        assert (v[cid].verdict, v[cid].basis) == ("does not hold", "equations"), cid
    assert (v["level3b_no_safety_benefit_from_q"].verdict,
            v["level3b_no_safety_benefit_from_q"].basis) == ("holds", "equations")
    bc = basis_counts(claims)["holds"]
    md = claims_md(c, claims)
    assert (f"hold: {bc['test']} by test, {bc['map']} by map construction, {bc['equations']} by the "
            "equations") in md
    assert bc["map"] >= 4 and bc["equations"] >= 1
    # a "holds" by map construction is only a holds: where the data say no, the basis is the test
    c2 = T71(metrics={"L4": {"r_avg": -2000}})
    v2 = dict((x["id"], y) for x, y in evaluate_claims(c2))["level4_best_reward"]
    assert (v2.verdict, v2.basis) == ("does not hold", "test")


def test_equivalence_rules_need_evidence_of_no_difference():
    # the same means, but seeds spread so widely that nothing is shown: unclear, not "holds"
    wide = {"L1_kappa15": {"r_avg": -500}, "L3b": {"r_avg": -500}}
    c = T71(metrics=wide)
    for j in c.jobs["table7_1"]:
        if j.get("level") in ("1", "3b") and j.get("kappa") != 0.0:
            j.summary["metrics"]["r_avg"] = aggregate([-500 + 3000 * (i % 2 * 2 - 1) for i in range(N)])
    v = CLAIMS["level1_k15_similar_reward_to_3b"](c, CLAIM["level1_k15_similar_reward_to_3b"])
    assert v.verdict == "unclear" and "TOST" in v.rule, v.numbers


def test_claims_json_records_basis_thesis_numbers_and_provenance(tmp_path):
    from apfcli.report.thesis.provenance import provenance, provenance_md

    jobs = table71()
    for j in jobs:  # what a run directory records
        cfg = {**j.summary["config"], "alpha": 0.1, "gamma": 0.9, "max_steps": 50,
               "epsilon": {"name": "thesis", "kind": "decay", "a": 0.6, "b": 1.0015, "c": 0.0}}
        j.summary.update(config=cfg, seeds=list(range(100, 100 + N)),
                         world={"map": ["S..", ".#.", "..G"]}, versions={"apf": "9.9"})
        j.flat = flatten(cfg)
    c = ThesisContext.from_jobs({"table7_1": jobs}, THESIS)
    prov = provenance(c, tmp_path, {"overrides": ["episodes=300"], "finished": "x"})
    md = provenance_md(prov)
    for text in ("commit", "100–107", "| 0.1 |", "| 0.9 |", "decay: a = 0.6",
                 "| 50 |", "pnet_boost = 0.0", "S..", ".#.", "--set episodes=300", "cores", "9.9"):
        assert text in md, text
    claims = evaluate_claims(c)
    doc = json.loads(write_claims_json(tmp_path / "claims.json", claims, THESIS, prov).read_text())
    assert doc["provenance"]["presets"]["table7_1"]["seeds"] == list(range(100, 100 + N))
    rec = {r["id"]: r for r in doc["claims"]}
    assert rec["level4_best_reward"]["on_thesis_numbers"] == "holds"
    assert rec["setup3_converges"]["on_thesis_numbers"] == "n/a"
    assert all(r["basis"] in ("test", "map", "equations") for r in doc["claims"])
    sim = rec["level1_k15_similar_reward_to_3b"]  # an equivalence rule carries its numbers
    assert sim["direction"] == "inside ±" and sim["threshold"] == pytest.approx(0.1 * 1100, rel=0.05)
    assert abs(sim["effect"]) <= sim["threshold"] and sim["verdict"] == "holds"
    assert doc["not_testable"] and doc["disagreements"]


def test_coverage_and_disagreements_name_real_claims():
    ids = {c["id"] for c in THESIS["claims"]}
    assert len(ids) >= 45 and len(ids) == len(THESIS["claims"])
    for d in THESIS["disagreements"]:
        assert d["claims"] and set(d["claims"]) <= ids, d["what"]
    for x in THESIS["not_testable"]:
        assert x["quote"] and x["why"] and x["section"]
    for c in THESIS["claims"]:
        assert c.get("basis", "test") in ("test", "map", "equations")
        assert c.get("basis") != "map" or c.get("basis_why"), c["id"]


def test_softmax_without_the_max_shift_underflows_where_q_pushes_the_logits_below_745():
    from apfcli.report.thesis.qpower import naive_softmax_failures, w_power

    q0 = np.zeros((3, 9))
    p = np.array([0.0, -3.0, -7.5])
    assert naive_softmax_failures(q0, p, 1.0, 60.0) == {"none": 0.0, "off": 0.0}  # −450: fine
    f = naive_softmax_failures(q0, p, 1.0, 100.0)  # −750 at P = −7.5: 0/0
    assert f["none"] == pytest.approx(1 / 3) and f["off"] == pytest.approx(1 / 3)
    # the largest logit just above the edge, the others just below: defined, but wrong
    q1 = np.full((1, 9), -745.5)
    q1[0, 0] = -744.0
    assert naive_softmax_failures(q1, np.array([0.0]), 1.0, 0.0) == {"none": 0.0, "off": 1.0}
    # W on a 5 × 6 table: no power against nothing, full power against a large effect
    pw = w_power(5, 6, 0.05, effects=(0.0, 3.0), reps=2000)
    assert pw[0]["power"] < 0.08 and pw[1]["power"] > 0.95


def test_underflow_on_setup1_is_a_q100_matter():
    from hydra import compose, initialize_config_dir

    from apfcli.report.thesis.qpower import underflow_grid
    from apfcli.run.config import register_configs
    from apfcli.run.training import world_from_config

    register_configs()
    with initialize_config_dir(config_dir=str(Path(__file__).resolve().parents[1] / "conf"),
                               version_base=None):
        cfg = compose(config_name="config", overrides=["level=3b"])
    ug = underflow_grid(world_from_config(cfg), float(cfg.gamma), [1.0, 30.0], [0.0, 60.0, 100.0])
    start = ug["cells"]["Q = 0 (start)"]
    assert start[(1.0, 100.0)]["none"] > 0 and start[(1.0, 60.0)]["off"] == 0
    assert all(v["off"] == 0 for (t, q), v in start.items() if q < 100)
    assert ug["p_min"] == -7.5
