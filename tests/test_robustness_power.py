"""Robustness as a statistician reads it (docs/robustness.md): the power of a study's seeds,
verdicts over maps with undecided maps kept apart, the sign test across maps and the
classes; every claim's effect a finite number on real runs, the same number REPORT.md gives."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from robustness_cli import run_cli

from apfcli.report.thesis.claims import CLAIMS, DESIGNS, evaluate_claims
from apfcli.report.thesis.context import ALPHA, Comparisons, ThesisContext, load_thesis
from apfcli.report.thesis.effects import KINDS, SIGN_FLIP, cliff, rho_interval, sign_balance, smallest_p
from apfcli.robustness import outputs, power
from apfcli.robustness.plan import make_plan
from apfcli.robustness.runner import judge_map, train_map
from apfcli.run.rundir import write_run
from apfcli.world.families import FamilyMap

ROOT = Path(__file__).resolve().parents[1]
PAIRED_CLAIM = "walls_hit_more_than_obstacles"  # decided by sign-flip tests on paired seeds


def planted_study(n_maps: int, seeds: int, effect: float = 1.0) -> dict:
    """A study of synthetic maps (no training): on every map each seed's paired difference
    is `effect` plus a little noise, decided by the same comparison the claim rules use;
    summarised by the study's own code with the design's power at `seeds` seeds."""
    rng = np.random.default_rng(7)
    results = []
    for i in range(n_maps):
        d = effect + 0.2 * rng.standard_normal(seeds)
        cmp = Comparisons()
        cmp.need("a", list(d), "b", [0.0] * seeds, "planted", paired=True)
        v = cmp.result("planted", cmp.numbers())
        results.append({"index": i, "seed": i, "map": ["S.G"], "verdicts": {PAIRED_CLAIM: {
            "verdict": v.verdict, "effect": v.effect, "threshold": v.threshold,
            "direction": v.direction, "effect_ci": v.effect_ci}}})
    claims = [{"id": PAIRED_CLAIM}]
    meta = {"family": "planted", "maps": n_maps, "seeds": seeds, "alpha": ALPHA,
            "power": power.power_of(claims, seeds)}
    return outputs.summarize(meta, claims, results)["claims"][0]


def test_an_effect_beyond_its_threshold_on_every_map_is_a_model_property_at_the_default_seeds():
    c = planted_study(80, power.default_seeds())
    assert c["counts"]["holds"] == 80 and c["decided"] == 80
    assert c["effect"]["across_maps"]["share_beyond"] == 1.0
    assert c["effect"]["across_maps"]["p_beyond"] == pytest.approx(0.5 ** 80)
    assert c["ci95"][0] >= outputs.MODEL_PROPERTY
    assert c["class"] == "model property"


@pytest.mark.parametrize("seeds", [2, 4])
def test_the_same_effect_with_too_few_seeds_is_undecided_not_rare(seeds):
    """With 4 seeds a sign-flip test cannot go below p = 1/16: no map can decide, and the
    claim is undecided (counting those maps as failures made it "rare")."""
    c = planted_study(80, seeds)
    assert c["counts"]["unclear"] == 80 and c["decided"] == 0 and c["fraction"] is None
    assert c["power"]["smallest_p"] == pytest.approx(2.0 ** -seeds) and not c["power"]["decides"]
    assert c["class"] == "undecided"
    assert c["effect"]["across_maps"]["share_beyond"] == 1.0  # the effect is there; the design is blind


def test_a_few_maps_leave_a_model_property_unsettled_and_a_split_is_map_dependent():
    few = planted_study(12, power.default_seeds())
    assert few["counts"]["holds"] == 12 and few["class"] == "unsettled"
    assert few["leaning"] == "model property"
    lo, hi = outputs.wilson(60, 120)
    a = outputs.across_maps([1.0] * 60 + [-1.0] * 60, [0.0] * 120, "above")
    assert a["p_beyond"] > 0.5 and a["share_beyond"] == 0.5
    assert outputs.claim_class(True, 120, 0.5, lo, hi, a) == ("map-dependent", "")
    rare = outputs.across_maps([-1.0] * 200, [0.0] * 200, "above")
    assert outputs.claim_class(True, 200, 0.0, *outputs.wilson(0, 200), rare)[0] == "rare"
    # a claim that rarely holds while its effect is beyond the threshold on most maps
    odd = outputs.across_maps([1.0] * 200, [0.0] * 200, "above")
    assert outputs.claim_class(True, 200, 0.0, *outputs.wilson(0, 200), odd)[0] == "unsettled"


def test_the_sign_test_across_maps_is_exact():
    assert outputs.sign_test(10, 10) == pytest.approx(1 / 1024)
    assert outputs.sign_test(0, 10) == 1.0 and outputs.sign_test(0, 0) is None
    assert outputs.sign_test(8, 10) == pytest.approx((45 + 10 + 1) / 1024)


def test_the_effects_are_on_one_scale_with_intervals_around_them():
    d, lo, hi = cliff(range(8, 16), range(8))  # complete separation
    assert d == 1.0 and 0.8 < lo < 1.0 == hi
    assert cliff([1, 2], [0, 3])[0] == 0.0 and cliff([0, 1], [0, 1])[0] == 0.0
    assert cliff([], [1])[0] is None
    b, lo, hi = sign_balance([1, 2, -1, 0])
    assert b == pytest.approx(0.25) and lo < b < hi
    r, lo, hi = rho_interval(0.5, 40)
    assert lo < 0.5 < hi and -1 < lo and hi < 1


def test_every_claim_states_its_design_and_the_default_seeds_let_each_decide():
    assert set(DESIGNS) == set(CLAIMS) and all(DESIGNS[k] and set(DESIGNS[k]) <= set(KINDS)
                                               for k in CLAIMS)
    claims = load_thesis()["claims"]
    at_default = power.power_of(claims, power.default_seeds())
    assert all(p["decides"] for p in at_default.values())
    assert power.needed(at_default) == 5 <= power.default_seeds()  # a sign-flip test: 1/32 < 0.05
    at4 = power.power_of(claims, 4)
    weak = {k for k, p in at4.items() if not p["decides"]}
    assert weak == {k for k in CLAIMS if SIGN_FLIP in DESIGNS[k]}
    assert smallest_p(SIGN_FLIP, 4) == 1 / 16 and smallest_p("mann-whitney", 4) == pytest.approx(1 / 70)


def test_a_study_whose_seeds_cannot_decide_any_claim_is_refused_in_one_line(tmp_path, capsys):
    out = tmp_path / "s"
    with pytest.raises(SystemExit) as e:
        run_cli(["family=setup3", "maps=1", "seeds=3", "episodes=5", "progress=false",
                 "claims=[setup3_collision_speeds_fall]", f"out={out}"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "seeds: with 3 seed(s) no claim" in err
    assert "Traceback" not in err and not out.exists()


def test_a_study_whose_seeds_cannot_decide_some_claims_warns_and_says_which(tmp_path, capsys):
    out = tmp_path / "s"
    run_cli(["family=setup3", "maps=1", "seeds=2", "episodes=5", "progress=false", "plots=false",
             "workers=1", "claims=[setup3_collision_speeds_fall,setup3_path_through_gap]",
             f"out={out}"])
    err = " ".join(capsys.readouterr().err.split())
    assert "WARNING: with seeds=2, 1 of 2 claims can never reach α = 0.05" in err
    assert "setup3_collision_speeds_fall (smallest p 0.25)" in err
    md = (out / outputs.MARKDOWN).read_text()
    assert "**With 2 seeds, 1 of 2 claims can never reach α = 0.05**" in md
    c = next(c for c in __import__("json").loads((out / outputs.JSON).read_text())["claims"]
             if c["id"] == "setup3_collision_speeds_fall")
    assert c["class"] == "undecided" and c["power"]["smallest_p"] == 0.25


# --------------------------------------------------------------------------- the fixed maps
# Each family's plan trained on its fixed setup map (conf/setup/N.yaml), few seeds and
# episodes (1000: the longest window a rule reads is two halves of 500 episodes).
SIZES = {"setup1": (1000, 2), "setup2": (600, 2), "setup3": (600, 2)}


@pytest.fixture(scope="module", params=sorted(SIZES))
def fixed(request, tmp_path_factory):
    fam = request.param
    episodes, seeds = SIZES[fam]
    family = yaml.safe_load((ROOT / "conf" / "mapfamily" / f"{fam}.yaml").read_text())
    plan = make_plan(family, {"maps": 1, "map_seed": 0, "seeds": seeds, "seed": 0,
                              "episodes": episodes, "set": []}, "all")
    rows = yaml.safe_load((ROOT / "conf" / "setup" / f"{fam[-1]}.yaml").read_text())["map"]
    plan.maps = [FamilyMap(tuple(rows), 0, {}, {})]  # the claims' params are this map's places
    runs, _ = train_map(plan, 0)
    root = tmp_path_factory.mktemp(fam)
    for pj in plan.jobs:
        write_run(root / pj.preset / str(pj.num), runs[pj.config], plots=False)
        (root / pj.preset / "multirun.yaml").touch()
    return plan, judge_map(plan, 0, runs), root


def test_every_claim_has_a_finite_effect_on_the_fixed_map(fixed):
    plan, got, _ = fixed
    assert set(got) == {c["id"] for c in plan.claims}
    for cid, v in got.items():
        assert v["effect"] is not None and math.isfinite(v["effect"]), (cid, v["verdict"], v["note"])
        assert v["threshold"] is not None and v["direction"], cid


def test_the_robustness_numbers_are_the_reports_on_the_fixed_map(fixed):
    """The study's numbers on the fixed map equal those REPORT.md's evaluate_claims gives on
    the same runs written as run directories and read back."""
    plan, got, root = fixed
    report = {c["id"]: v for c, v in evaluate_claims(ThesisContext(root, load_thesis()))}
    for cid, mine in got.items():
        v = report[cid]
        assert (cid, mine["verdict"], mine["effect"], mine["threshold"], mine["direction"],
                mine["p_value"]) == (cid, v.verdict, v.effect, v.threshold, v.direction,
                                     v.p_value)
