"""apf-robustness (apfcli/robustness): a small study end to end (a multirun of two shards),
with a planted claim whose fraction is known, the claim rules reused from the report's
registry, resume, bad input."""
from __future__ import annotations

import copy
import json
import os
from pathlib import Path

import pytest
import yaml
from robustness_cli import run_cli

from apfcli.report.thesis.claims import CLAIMS, DESIGNS, claim
from apfcli.report.thesis.context import ThesisContext, Verdict, load_thesis, with_effect
from apfcli.robustness import link, outputs
from apfcli.robustness.plan import make_plan
from apfcli.robustness.runner import judge_map, train_map
from apfcli.run.rundir import write_run
from apfcli.world.families import Family, sample_many

ROOT = Path(__file__).resolve().parents[1]
PLANTED = "planted_goal_left"
MAPS = 5
ARGS = ["family=setup3", f"maps={MAPS}", "seeds=1", "episodes=8", "workers=1", "progress=false",
        f"claims=[{PLANTED},setup3_path_through_gap]"]


def setup3() -> dict:
    return yaml.safe_load((ROOT / "conf" / "mapfamily" / "setup3.yaml").read_text())


def planted_rule(ctx, c) -> Verdict:
    """Holds where G lies left of the middle column, does not hold right of it, unclear on it."""
    gx = ctx.jobs["setup3"][0].summary["world"]["goal"][0]
    v = Verdict("holds" if gx < 6 else "does not hold" if gx > 6 else "unclear", "G left of x = 6",
                f"G at x = {gx}")
    return with_effect(v, float(gx), 6.0, "below")


@pytest.fixture(scope="module")
def thesis():
    """The thesis data with the planted claim, and the claim in the registry meanwhile."""
    claim(PLANTED)(planted_rule)
    data = copy.deepcopy(load_thesis())
    data["claims"].append({"id": PLANTED, "experiment": "setup3", "section": "test",
                           "claim": "G lies left of the middle", "quote": "-"})
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("apfcli.robustness.plan.load_thesis", lambda: data)
        yield data
    CLAIMS.pop(PLANTED)
    DESIGNS.pop(PLANTED)


@pytest.fixture(scope="module")
def study(thesis, tmp_path_factory):
    """A small study as a multirun: two shard jobs, then the Aggregate callback."""
    out = tmp_path_factory.mktemp("study") / "s3"
    run_cli(["-m", *ARGS, "shards=2", f"out={out}"])
    return out, json.loads((out / outputs.JSON).read_text())


def test_the_planted_claim_holds_on_the_fraction_of_maps_it_was_planted_on(study):
    """The planted rule holds where G lies left of the middle: the study must count exactly
    the maps where it does (its fraction among the decided maps), and the effect it reports
    is each map's G column."""
    out, s = study
    maps = sample_many(Family.of(setup3()), MAPS)
    gx = [m.rows[[i for i, r in enumerate(m.rows) if "G" in r][0]].index("G") + 1 for m in maps]
    holds, fails = sum(x < 6 for x in gx), sum(x > 6 for x in gx)
    c = next(c for c in s["claims"] if c["id"] == PLANTED)
    assert c["counts"] == {"holds": holds, "does not hold": fails, "unclear": MAPS - holds - fails,
                           "not run": 0}
    assert c["decided"] == holds + fails and c["undecided"] == MAPS - holds - fails
    assert c["fraction"] == pytest.approx(holds / (holds + fails))
    lo, hi = c["ci95"]
    assert lo <= c["fraction"] <= hi and (lo, hi) == pytest.approx(outputs.wilson(holds, holds + fails))
    assert c["leaning"] == outputs.classify(holds / (holds + fails))
    e = c["effect"]
    assert e["per_map"] == [float(x) for x in gx] and e["threshold"] == 6.0 and e["direction"] == "below"
    a = e["across_maps"]
    assert (a["beyond"], a["short"]) == (holds, fails)  # G on x = 6 is on the threshold: neither
    assert a["p_beyond"] == pytest.approx(outputs.sign_test(holds, holds + fails))
    assert [m["map"] for m in s["maps"]] == [list(m.rows) for m in maps]
    assert [m["seed"] for m in s["maps"]] == [m.seed for m in maps]
    assert [m["verdicts"][PLANTED] for m in s["maps"]] == [
        "holds" if x < 6 else "does not hold" if x > 6 else "unclear" for x in gx]


def test_a_study_writes_its_json_its_page_its_figures_and_one_file_per_map(study):
    out, s = study
    assert s["family"] == "setup3" and s["maps_done"] == s["maps_planned"] == MAPS
    assert s["agents"] == 3 and s["configs"] == 3  # κ = 14, 18 and 25, one seed each
    assert len(list((out / "maps").glob("*.json"))) == MAPS
    assert sorted(p.name for p in (out / "shards").iterdir() if p.is_dir()) == ["0", "1"]
    gap = next(c for c in s["claims"] if c["id"] == "setup3_path_through_gap")
    assert sum(gap["counts"].values()) == MAPS and gap["counts"]["not run"] == 0
    assert all(m["marks"]["gap"] for m in s["maps"])
    md = (out / outputs.MARKDOWN).read_text()
    assert f"| `{PLANTED}` |" in md and "gallery.png" in md and "forest.png" in md
    assert "is a member of the family: yes" in md
    for f in ("gallery.png", "forest.png"):
        assert (out / f).read_bytes()[:4] == b"\x89PNG"


def test_verdicts_are_the_report_rules_on_the_same_runs_read_from_disk(thesis, tmp_path):
    """The in-memory Jobs give every registered rule exactly what run directories give it."""
    plan = make_plan(setup3(), {"maps": 1, "map_seed": 5, "seeds": 1, "seed": 0, "episodes": 8, "set": []},
                     "all", thesis=thesis)
    assert {c["id"] for c in plan.claims} == {c["id"] for c in load_thesis()["claims"]
                                              if c["experiment"] == "setup3"} | {PLANTED}
    runs, _ = train_map(plan, 0)
    mine = judge_map(plan, 0, runs)
    for pj in plan.jobs:
        write_run(tmp_path / pj.preset / str(pj.num), runs[pj.config], plots=False)
        (tmp_path / pj.preset / "multirun.yaml").touch()  # what makes it a sweep for apf-report
    ctx = ThesisContext(tmp_path, thesis)
    for c in plan.claims:
        p = dict(c.get("params") or {})
        p.update({k: v for k, v in plan.maps[0].marks.items() if k in p})
        v = CLAIMS[c["id"]](ctx, {**c, "params": p})
        assert (c["id"], mine[c["id"]]["verdict"], mine[c["id"]]["numbers"],
                mine[c["id"]]["note"]) == (c["id"], v.verdict, v.numbers, v.note)


def test_resume_continues_a_study_and_refuses_another_one(study, thesis, capsys):
    out, s = study
    files = sorted((out / "maps").glob("*.json"))
    kept = {p: p.stat().st_mtime_ns for p in files[:-1]}
    files[-1].unlink()
    run_cli([*ARGS, f"out={out}", "resume=true", "plots=false"])
    assert all(p.stat().st_mtime_ns == t for p, t in kept.items())  # not studied again
    assert files[-1].exists()
    again = json.loads((out / outputs.JSON).read_text())
    assert [m["verdicts"] for m in again["maps"]] == [m["verdicts"] for m in s["maps"]]
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        run_cli([*ARGS[:-1], f"out={out}", "resume=true", "claims=[setup3_path_through_gap]"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "another claims" in err


@pytest.mark.parametrize("args,message", [
    (["maps=0"], "maps: must be >= 1"),
    (["family=nope"], "mapfamily"),
    (["claims=[nope]", "maps=1"], "claims: unknown claim 'nope'"),
    (["shard=3", "shards=2"], "shard: must be in 0..1"),
    (["maps=lots"], "maps"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_on_disk(args, message, tmp_path, capsys):
    out = tmp_path / "bad"
    with pytest.raises(SystemExit) as e:
        run_cli(["family=setup3", "episodes=5", "seeds=1", "progress=false", *args, f"out={out}"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("apf-robustness: error:") and message in err
    assert not out.exists()


def test_the_thesis_report_links_each_family_study_once(study, tmp_path):
    out, s = study
    report = tmp_path / "REPORT.md"
    report.write_text("# REPORT\n\ntext\n")
    link.link_report(report, [out, tmp_path / "not-studied"])
    link.link_report(report, [out])  # again: replaced, not appended twice
    text = report.read_text()
    assert text.count("## Across map families") == 1 and text.startswith("# REPORT\n\ntext\n")
    assert f"({os.path.relpath(out / outputs.MARKDOWN, tmp_path)})" in text and f"`{PLANTED}`" in text
    page = tmp_path / "robustness.md"
    page.write_text(f"x\n<!-- begin generated: {link.DOC_BLOCK} -->\n<!-- end generated -->\ny\n")
    link.main(["--doc", str(page), str(out)])
    assert f"| `{PLANTED}` |" in page.read_text() and page.read_text().endswith("y\n")


def test_the_report_puts_each_claims_map_sensitivity_beside_its_verdict(study, tmp_path):
    """Issue 26: per claim, its verdict here (and basis) in the same row as its fraction of
    maps and class, and claims.json records the same numbers."""
    out, s = study
    report = tmp_path / "REPORT.md"
    report.write_text("# REPORT\n")
    (tmp_path / "claims.json").write_text(json.dumps({"claims": [
        {"id": PLANTED, "verdict": "holds", "basis": "map"}, {"id": "other", "verdict": "unclear"}]}))
    link.link_report(report, [out])
    stored = json.loads((out / outputs.JSON).read_text())
    c = next(c for c in stored["claims"] if c["id"] == PLANTED)
    row = next(ln for ln in report.read_text().splitlines() if ln.startswith(f"| `{PLANTED}` |"))
    assert "holds (map)" in row and outputs._pct(c["fraction"]) in row and c["class"] in row
    doc = json.loads((tmp_path / "claims.json").read_text())
    sens = doc["claims"][0]["map_sensitivity"][stored["family"]]
    assert sens["fraction"] == c["fraction"] and sens["class"] == c["class"]
    assert sens["maps"] == stored["maps_done"] and doc["claims"][1]["map_sensitivity"] is None


def test_wilson_interval_and_classes():
    z2 = 1.959963984540054 ** 2
    assert outputs.wilson(0, 45) == pytest.approx((0.0, z2 / (45 + z2)))
    lo, hi = outputs.wilson(19, 45)
    assert lo < 19 / 45 < hi and outputs.wilson(0, 0) == (None, None)
    assert [outputs.classify(f) for f in (1.0, 0.95, 0.5, 0.2, 0.0)] == [
        "model property", "model property", "map-dependent", "rare", "rare"]
    assert outputs.settled(1.0, *outputs.wilson(200, 200)) and not outputs.settled(1.0, *outputs.wilson(20, 20))


def test_the_feature_a_claim_depends_on_is_found():
    res = [{"values": {"width": w, "top": t},
            "verdicts": {"c": {"verdict": "holds" if w == 4 else "does not hold"}}}
           for w in (3, 4) for t in range(2, 8)]
    f = outputs.feature("c", res)
    assert f["variable"] == "width" and [b["fraction"] for b in f["by_value"]] == [0.0, 1.0]
    undecided = [{**r, "verdicts": {"c": {"verdict": "unclear"}}} if r["values"]["width"] == 3 else r
                 for r in res]
    assert outputs.feature("c", undecided) is None  # undecided maps are no maps where it fails
    assert outputs.feature("c", res[:8]) is None  # 6 maps of width 3, 2 of width 4: too few


@pytest.mark.parametrize("n_claims", [1, 36, 60])
def test_the_gallery_draws_with_any_number_of_claims(tmp_path, n_claims):
    """The key under the maps has room for every claim: at 36 claims (the setup-1 family's)
    its bottom margin, then a fraction per claim, passed the top and matplotlib refused."""
    from apfcli.robustness import figures

    claims = [{"id": f"claim_{i}"} for i in range(n_claims)]
    rows = ["S.........G"] + ["..........."] * 10
    maps = [{"index": i, "seed": i, "map": rows,
             "verdicts": {c["id"]: ("holds", "does not hold", "unclear")[(i + j) % 3]
                          for j, c in enumerate(claims)}} for i in range(16)]
    out = figures.gallery(tmp_path / "gallery.png", {"family": "setup1", "maps": maps,
                                                     "claims": claims})
    assert out.is_file() and out.stat().st_size > 0


def _figure_summary(n_maps=30):
    """A study's summary as the figures read it: three claims, one a ratio whose per-map
    interval reaches below 0, one without an effect description."""
    from apfcli.report.thesis.claims.setups import CONVERGE_EFFECT

    rows = ["S....", ".##..", "....G"]
    ids = ["c_share", "c_converges", "c_blank"]
    verdicts = ("holds", "does not hold", "unclear")
    maps = [{"index": i, "seed": i, "map": rows,
             "verdicts": {c: verdicts[(i + j) % 3] for j, c in enumerate(ids)}}
            for i in range(n_maps)]
    def effect(what, ci_lo):
        return {"is": what, "threshold": 0.5, "direction": "above",
                "across_maps": {"p_beyond": 0.055}, "per_map": [0.1 + 0.01 * i for i in range(n_maps)],
                "per_map_ci": [[ci_lo, 0.3 + 0.01 * i] for i in range(n_maps)],
                "per_map_threshold": [0.5] * n_maps}
    claims = [{"id": c, "class": "map-dependent",
               "counts": {v: sum(m["verdicts"][c] == v for m in maps) for v in verdicts},
               "effect": effect(what, lo)}
              for c, what, lo in (("c_share", "share of greedy paths reaching G", -0.2),
                                  ("c_converges", CONVERGE_EFFECT, -0.015),
                                  ("c_blank", "", 0.0))]
    return {"family": "setup2", "maps": maps, "claims": claims, "maps_done": 200,
            "seeds": 8, "episodes": 2500}


def _texts(fig):
    out = [t.get_text() for t in fig.texts]
    for ax in fig.axes:
        out += [ax.get_title(loc=w) for w in ("left", "center", "right")] + [ax.get_ylabel()]
        out += [t.get_text() for t in ax.texts]
    for lg in fig.legends + [a.get_legend() for a in fig.axes if a.get_legend()]:
        out += [t.get_text() for t in lg.get_texts()]
    return out


def test_forest_panels_name_their_effect_cut_it_to_its_range_and_say_p_equals():
    """Review: every y label was the generic "effect (above the dashed line)"; a d1 ratio's
    interval went below 0; "sign test p 1" lacked its "="; the house style's heading."""
    import numpy as np

    from apfcli.robustness import figures

    s = _figure_summary()
    fig = figures.forest_figure(s)
    panels = [ax for ax in fig.axes if ax.get_ylabel()]
    labels = [ax.get_ylabel().replace("\n", " ") for ax in panels]
    assert labels[0] == "share of greedy paths reaching G"
    assert labels[1].startswith("mean over seeds of d1's")
    assert labels[2] == "c_blank"  # no description: the claim's id
    for ax in panels:
        assert "sign\u00a0test\u00a0p\u00a0=\u00a00.055" in ax.get_title(loc="left")
    for ax, lo in zip(panels, (0.0, 0.0, 0.0)):  # shares and ratios: never below 0
        for c in ax.collections:
            segs = c.get_segments()
            if segs:
                assert min(float(np.min(seg[:, 1])) for seg in segs) >= lo - 1e-12
    # the house style: a bold title on the left, its caption line under it
    title, caption = fig.texts[:2]
    assert title.get_fontweight() == "bold" and title.get_ha() == "left"
    assert "8 seeds × 2500 episodes" in caption.get_text()
    assert not any("unclear" in t for t in _texts(fig))


def test_gallery_keys_s_and_g_says_which_maps_and_strips_hold_one_cell_per_claim():
    """Review: no key for S and G; "first 24 of 200 maps" said nowhere; the verdict strip
    as wide as the map, its spare cells white like "not run"; "unclear" for undecided."""
    from apfcli.robustness import figures

    s = _figure_summary()
    fig = figures.gallery_figure(s)
    texts = _texts(fig)
    assert {"S (start)", "G (goal)", "undecided"} <= set(texts)
    assert not any("unclear" in t for t in texts)
    assert "the first 24 of 200 maps" in fig.texts[-1].get_text()
    for ax in fig.axes:
        strips = [im for im in ax.images if im.get_array().shape[0] == 1]
        assert len(strips) == 1 and strips[0].get_array().shape[1] == len(s["claims"])
    title, _ = fig.texts[-2:]
    assert title.get_fontweight() == "bold" and title.get_ha() == "left"
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    for t in fig.texts + fig.legends:
        e = t.get_window_extent(r)
        assert e.x0 >= 0 and e.x1 <= fig.bbox.x1 + 1 and e.y0 >= 0, t
