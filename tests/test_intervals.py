"""The one interval rule (apfcli/measure/intervals.py, docs/model.md §7.7): a metric's 95%
interval over seeds stays inside the values it can take, there is none below three seeds,
and every table prints it with the digits its half-width supports."""
from __future__ import annotations

import math

import numpy as np
import pytest

from apfcli.measure.intervals import band, fmt_interval, interval, interval_parts
from apfcli.measure.metrics import ESCAPE_METRICS, RANGES, RUN_METRICS, metric_range

SPEED = 3 * math.sqrt(2)


def test_every_metric_has_its_range_declared_once():
    assert set(RUN_METRICS + ESCAPE_METRICS) <= set(RANGES)
    assert metric_range("goal_rate_last500", vmax=3) == (0.0, 1.0)
    assert metric_range("max_obstacle_speed_100", vmax=3) == (0.0, pytest.approx(SPEED))
    assert metric_range("safmet", vmax=2) == (0.0, 8.0)
    assert metric_range("first_goal_episode", episodes=300, vmax=3) == (1.0, 300.0)
    assert metric_range("r_avg", vmax=3) == (None, None)


def test_the_issue_s_intervals_stay_in_range():
    # the seeds behind `goal_rate_last500 0.9467 [0.8208, 1.073]` and `[-14.41, 36.41]`
    g = interval([0.84, 1.0, 1.0], metric_range("goal_rate_last500", vmax=3))
    assert g["ci95"][1] == 1.0 and 0 <= g["ci95"][0] < g["mean"]
    f = interval([1, 1, 31], metric_range("first_goal_episode", episodes=2500, vmax=3))
    assert f["ci95"][0] == 1.0 and f["ci95"][1] > f["mean"]
    s = interval([0.5, 4.2, 0.3], metric_range("max_wall_speed_100", vmax=3))
    assert s["ci95"][1] == pytest.approx(SPEED) and s["ci95"][0] == 0.0
    assert fmt_interval(g) == "0.95 [0.72, 1.00]"
    assert fmt_interval(f) == "11 [1, 54]"


def test_below_three_seeds_the_seeds_stand_alone():
    two = interval([0.5, 0.7], (0.0, 1.0))
    assert two["ci95"] == [None, None] and two["n"] == 2 and two["per_seed"] == [0.5, 0.7]
    assert fmt_interval(two) == "0.60 (seeds 0.50, 0.70)"
    assert interval_parts(two) == ("0.60", "—")
    one = interval([3.0, None])  # a seed without the metric is left out
    assert one["ci95"] == [None, None] and one["n"] == 1 and fmt_interval(one) == "3 (1 seed)"
    ys = np.array([[0.2, 0.9], [0.4, 1.0]])
    mean, lo, hi = band(ys, (0.0, 1.0))
    assert np.allclose(mean, [0.3, 0.95]) and np.isnan(lo).all() and np.isnan(hi).all()
    mean, lo, hi = band(np.vstack([ys, [0.3, 1.0]]), (0.0, 1.0))
    assert np.isfinite(lo).all() and (hi <= 1.0).all() and hi[1] == 1.0


def test_digits_come_from_the_half_width():
    m = lambda mean, half: {"mean": mean, "ci95": [mean - half, mean + half], "n": 4}  # noqa: E731
    assert fmt_interval(m(0.9995, 0.001591)) == "0.9995 ± 0.0016"  # docs/escape.md had 0.001591
    assert fmt_interval(m(-2363.2, 12.14)) == "-2363 ± 12"
    assert fmt_interval(m(0.241, 0.7669)) == "0.24 ± 0.77"
    assert fmt_interval(m(1.0, 0.0)) == "1 ± 0"
    assert interval_parts(m(-774.2, 119.6)) == ("-774", "[-894, -655]")


def test_a_run_s_summary_keeps_every_interval_in_range():
    import apfcli

    run = apfcli.train(setup="1", episodes=60, seeds=3, eval_every=10)
    for name, m in run.metrics.items():
        lo, hi = metric_range(name, 3, 60)
        if m["ci95"][0] is None:
            continue
        assert (lo is None or m["ci95"][0] >= lo) and (hi is None or m["ci95"][1] <= hi), name


def test_returns_are_cut_at_the_optimal_episode_and_collision_speeds_at_1():
    """Review: the reward band reached +661 where no episode can earn more than the optimal
    episode's +397.8, and collision-speed bands went down to 0.2 where every collision has
    |v'| ≥ 1. The ranges say so, for every consumer of the one rule."""
    assert metric_range("collision_speed", 3) == (1.0, pytest.approx(SPEED))
    assert metric_range("greedy_return", 3, optimal=397.8) == (None, 397.8)
    assert metric_range("r_avg", 3, optimal=397.8) == (None, 397.8)
    assert metric_range("reward", 3, optimal=397.8) == (None, 397.8)
    # episodes off S may earn more than the optimal episode from S: no bound; the greedy
    # episode always starts on S
    assert metric_range("r_avg", 3, optimal=397.8, random_starts=True) == (None, None)
    assert metric_range("greedy_return", 3, optimal=397.8, random_starts=True) == (None, 397.8)
    g = interval([397.8, 397.8, -2000.0], metric_range("greedy_return", 3, optimal=397.8))
    assert g["ci95"][1] == 397.8 and g["mean"] < 397.8
    assert fmt_interval(g, metric_range("greedy_return", 3, optimal=397.8)).endswith(", 398]")
    s = interval([1.0, 1.0, 1.4], metric_range("collision_speed", 3))
    assert s["ci95"][0] == 1.0


def test_a_run_s_greedy_return_interval_stops_at_its_optimal_return():
    """run_metrics cuts greedy_return (and r_avg) at the run's own optimal return, and
    only r_avg's cut goes with random starts."""
    import dataclasses
    from pathlib import Path

    from defaults import default_shared, default_spec, thesis_world
    from omegaconf import OmegaConf

    from apfcli.learn import train_agents
    from apfcli.measure.metrics import run_metrics
    from apfcli.world import optimal, parse_map

    cfg = OmegaConf.load(Path(__file__).resolve().parents[1] / "conf" / "setup" / "1.yaml")
    world = thesis_world(parse_map(list(cfg.map)))
    res = train_agents(world, [default_spec(seed=i, episodes=20) for i in range(3)],
                default_shared(eval_every=10))
    best = optimal.best_episode(world, res[0].spec.gamma, res[0].max_steps)
    fake = [dataclasses.replace(r, trace=best.trace if i < 2 else []) for i, r in enumerate(res)]
    m = run_metrics(world, fake, 0)
    opt = m["optimal_return"]["per_seed"][0]
    assert m["greedy_return"]["per_seed"][:2] == [pytest.approx(opt)] * 2
    assert m["greedy_return"]["ci95"][1] == opt  # the raw t-interval reaches far above it
    raw = interval(m["greedy_return"]["per_seed"])
    assert raw["ci95"][1] > opt
    assert m["r_avg"]["ci95"][1] is None or m["r_avg"]["ci95"][1] <= opt
