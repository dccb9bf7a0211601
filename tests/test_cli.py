"""The Hydra CLI end to end, every shipped config composing, and the library without Hydra."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_module

import apfcli
from apfcli.learn import FIELDS
from apfcli.run.config import GROUPS, register_configs, validate
from apfcli.run.overrides import quote_group_numbers

ROOT = Path(__file__).resolve().parents[1]
APF = str(Path(sys.executable).with_name("apf"))
CONF = ROOT / "conf"

FIGURES = ["reward", "goal", "collisions", "convergence", "ptable", "trace", "map", "potential"]
METRICS = ["r_avg", "safmet", "goal_rate", "goal_rate_last500", "first_goal_episode",
           "obstacle_hits_per_episode", "wall_hits_per_episode", "interventions_per_episode",
           "max_obstacle_speed_100", "max_obstacle_hits_100", "max_wall_speed_100",
           "max_wall_hits_100", "final_d1"]


def options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


@pytest.mark.parametrize("group,option", [(g, o) for g in
                                          ("setup", "level", "potential", "reward", "epsilon")
                                          for o in options(g)])
def test_every_shipped_option_composes_and_validates(group, option):
    register_configs()
    overrides = quote_group_numbers([f"{group}={option}"], GROUPS.__contains__)
    if group == "setup" and option == "file":
        overrides.append(f"setup.path={CONF.parent / 'tests' / 'data' / 'tiny_map.txt'}")
    with initialize_config_module(config_module="apfcli.conf", version_base="1.3"):
        cfg = compose(config_name="config", overrides=overrides)
    validate(cfg)
    assert str(cfg[group].name) == option


def test_defaults_are_the_thesis_defaults():
    register_configs()
    with initialize_config_module(config_module="apfcli.conf", version_base="1.3"):
        cfg = compose(config_name="config")
    assert (cfg.setup.name, cfg.level.name, cfg.kappa, cfg.episodes, cfg.seeds) == ("1", "1", 15, 2500, 1)
    assert (cfg.max_steps, cfg.eval_every, cfg.vmax, cfg.alpha, cfg.gamma) == (50, 100, 3, 0.1, 0.9)
    assert dict(cfg.potential.table) == {0: -10.0, 1: -5.0, 2: -3.0} and cfg.potential.merge == 0.75
    assert (cfg.epsilon.a, cfg.epsilon.b, cfg.epsilon.c) == (0.6, 1.0015, 0.0)
    r = cfg.reward
    assert (r.step, r.obstacle_hit, r.wall_hit, r.goal, r.near_obstacle) == (-10, -50, -50, 500, -50)


def test_library_without_hydra():
    run = apfcli.train(level="4", setup="3", episodes=40, seeds=3, eval_every=10)
    assert run.seeds == [0, 1, 2]
    m = run.metrics["r_avg"]
    assert m["mean"] == pytest.approx(np.mean([r.records[:, 0].mean() for r in run.results]))
    assert m["per_seed"] == [float(r.records[:, 0].mean()) for r in run.results]
    lo, hi = m["ci95"]
    assert lo <= m["mean"] <= hi
    assert run.moves_total == int(sum(r.records[:, FIELDS.index("moves")].sum() for r in run.results))


def _apf(args, cwd, **kw):
    return subprocess.run([APF, *args], cwd=cwd, capture_output=True, text=True, timeout=300, **kw)


@pytest.fixture(scope="module")
def run_3b(tmp_path_factory):
    d = tmp_path_factory.mktemp("run3b")
    p = _apf(["level=3b", "tau=5", "q=40", "setup=2", "episodes=60", "seeds=2", "eval_every=20",
              f"hydra.run.dir={d / 'out'}"], cwd=d)
    assert p.returncode == 0, p.stderr
    return d / "out", p


def test_run_directory_holds_every_file(run_3b):
    out, p = run_3b
    assert (out / ".hydra" / "config.yaml").is_file()
    for f in FIGURES:
        assert (out / "figures" / f"{f}.png").stat().st_size > 1000, f
    s = json.loads((out / "summary.json").read_text())
    assert s["complete"] is True
    assert s["seeds"] == [0, 1]
    assert s["config"]["level"]["name"] == "3b" and s["config"]["setup"]["name"] == "2"
    assert s["config"]["tau"] == 5 and s["config"]["q"] == 40
    for key in ("wall_time_s", "train_time_s", "moves_total", "versions"):
        assert key in s
    assert s["train_time_s"] <= s["wall_time_s"]
    for name in METRICS:
        m = s["metrics"][name]
        assert set(m) >= {"mean", "ci95", "per_seed"} and len(m["per_seed"]) == 2, name
    ep = np.load(out / "episodes.npz")
    for f in FIELDS:
        assert ep[f].shape == (2, 60), f
    assert s["moves_total"] == int(ep["moves"].sum())
    assert s["metrics"]["r_avg"]["per_seed"] == [float(x) for x in ep["reward"].mean(1)]
    assert ep["d1"].shape == (2, 2)
    # the summary table is printed
    assert "r_avg" in p.stdout and "safmet" in p.stdout


def test_same_seed_gives_identical_episodes_npz(run_3b, tmp_path):
    out, _ = run_3b
    p = _apf(["level=3b", "tau=5", "q=40", "setup=2", "episodes=60", "seed=1", "eval_every=20",
              "plots=false", f"hydra.run.dir={tmp_path / 'again'}"], cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    a, b = np.load(out / "episodes.npz"), np.load(tmp_path / "again" / "episodes.npz")
    for f in FIELDS:  # seed 1 alone equals seed 1 of the seeds=2 run
        assert np.array_equal(a[f][1], b[f][0]), f
    assert not (tmp_path / "again" / "figures").exists()  # plots=false


def test_multirun_sweep(tmp_path):
    p = _apf(["-m", "level=1", "kappa=0,35", "episodes=30", "plots=false", "progress=false",
              f"hydra.sweep.dir={tmp_path / 'sw'}"], cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    s0 = json.loads((tmp_path / "sw" / "0" / "summary.json").read_text())
    s1 = json.loads((tmp_path / "sw" / "1" / "summary.json").read_text())
    assert (s0["config"]["kappa"], s1["config"]["kappa"]) == (0, 35)
    # κ = 0 follows the field wherever it is felt; κ = 35 never does on setup 1
    assert s0["metrics"]["interventions_per_episode"]["mean"] > 0
    assert s1["metrics"]["interventions_per_episode"]["mean"] == 0


def test_numeric_group_choices_are_quoted_for_hydra():
    q = lambda args: quote_group_numbers(args, GROUPS.__contains__)  # noqa: E731
    assert q(["level=1", "setup=2", "kappa=15", "level=3b"]) == \
        ["level='1'", "setup='2'", "kappa=15", "level=3b"]
    assert q(["level=1,4,3b", "+experiment=table7_1"]) == ["level='1','4',3b", "+experiment=table7_1"]
    assert q(["level=choice(1,4)"]) == ["level='1','4'"]  # the same discrete sweep
    # the library takes the thesis' names too
    assert apfcli.from_dict(level=1, setup=2).level.name == "1"


def test_library_progress_key_is_not_the_callback():
    run = apfcli.train(progress=False, episodes=5, level="4")
    assert run.config["progress"] is False and len(run.results[0].records) == 5
