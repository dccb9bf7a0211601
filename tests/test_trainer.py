"""The trainer: SMDP update by hand, ε schedules, reproducibility, and learning that happens."""
from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import pytest
from defaults import default_shared, default_spec, thesis_world
from omegaconf import OmegaConf

from apfcli.agent.epsilon import epsilon_series
from apfcli.learn import COLUMN, train_agents
from apfcli.world import parse_map

CONF = Path(__file__).resolve().parents[1] / "conf"
DATA = Path(__file__).resolve().parent / "data"


@functools.cache
def world_of(setup: str):
    return thesis_world(parse_map(list(OmegaConf.load(CONF / f"setup/{setup}.yaml").map)))


def test_epsilon_schedule_eq_5_4():
    e = epsilon_series({"kind": "decay", "a": 0.6, "b": 1.0015, "c": 0.0}, 300, 100)
    assert e[0] == pytest.approx(0.6 / 1.0015, rel=1e-15)
    assert e[149] == pytest.approx(0.6 * 1.0015 ** -150, rel=1e-15)
    assert e[99] == 0.0 and e[199] == 0.0 and e[98] > 0  # ε = 0 evaluation episodes
    c = epsilon_series({"kind": "constant", "value": 0.2}, 5, 2)
    assert list(c) == [0.2, 0.0, 0.2, 0.0, 0.2]


def test_epsilon_restart_raises_once():
    e = epsilon_series({"kind": "restart", "a": 0.6, "b": 1.01, "c": 0.01, "residual": 0.05},
                       2000, 10**9)
    jumps = np.flatnonzero(np.diff(e) > 0)
    assert len(jumps) == 1  # raised exactly once
    n0 = jumps[0] + 1
    assert e[n0 - 1] - 0.01 <= 0.05 < e[n0 - 2] - 0.01  # on first reaching the residual
    assert e[n0] == pytest.approx(0.6 * 1.01 ** -1 + 0.01)


def test_q_update_is_the_smdp_rule_by_hand():
    """One move from S: Q(s,a) += α[r + γ^max(n,1) max Q(s') - Q(s,a)] (docs/model.md §5)."""
    w = world_of("1")
    spec = default_spec(seed=7, level="4", episodes=1, alpha=0.1, gamma=0.9)
    res = train_agents(w, [spec], default_shared(max_steps=1))[0]
    q0 = 1e-4 + 9e-4 * np.random.default_rng(np.random.SeedSequence(7).spawn(3)[0]).random(
        (w.n_states, 9))
    (s, a), = [(s, a) for s, a in [_first_move(res, q0)]]
    sa = s * 9 + a
    s2, n = w.next_state[sa], w.n_steps[sa]
    r = w.reward(0.9)[sa]
    expect = q0[s, a] + 0.1 * (r + 0.9 ** max(n, 1) * q0[s2].max() - q0[s, a])
    assert res.q[s, a] == expect
    changed = np.argwhere(res.q != q0)
    assert changed.tolist() == [[s, a]]  # nothing else moved
    assert res.records[0, COLUMN["reward"]] == r and res.records[0, COLUMN["moves"]] == 1


def _first_move(res, q0):
    diff = np.argwhere(res.q != q0)
    assert len(diff) == 1
    return int(diff[0][0]), int(diff[0][1])


def test_goal_is_terminal_no_bootstrap():
    """A move onto G: target is r alone (docs/model.md §5)."""
    w = world_of("1")
    # random start right next to G: (10,1) -> G at (11,1)
    sh = default_shared(max_steps=50, random_episodes=1, region=(10, 1, 10, 1))
    for seed in range(40):
        res = train_agents(w, [default_spec(seed=seed, level="4", episodes=1)], sh)[0]
        if res.records[0, COLUMN["goal"]] == 1 and res.records[0, COLUMN["moves"]] == 1:
            break
    else:
        pytest.skip("no seed reached G in one move")
    q0 = 1e-4 + 9e-4 * np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[0]).random(
        (w.n_states, 9))
    s, a = _first_move(res, q0)
    sa = s * 9 + a
    assert w.goal[sa]
    assert res.q[s, a] == q0[s, a] + 0.1 * (w.reward(0.9)[sa] - q0[s, a])


@pytest.mark.parametrize("level", ["1", "2", "3a", "3b", "3c", "4"])
def test_same_seed_bit_identical_alone_and_in_batch(level):
    w = world_of("1")
    sh = default_shared(eval_every=20)
    mk = lambda sd: default_spec(seed=sd, level=level, episodes=60, tau=5.0, q=40.0)  # noqa: E731
    alone = train_agents(w, [mk(2)], sh)[0]
    again = train_agents(w, [mk(2)], sh)[0]
    batch = train_agents(w, [mk(sd) for sd in range(4)], sh)
    assert np.array_equal(alone.records, again.records)
    assert np.array_equal(alone.records, batch[2].records)
    assert np.array_equal(alone.q, batch[2].q)
    assert np.array_equal(alone.d1, batch[2].d1)
    assert alone.trace == batch[2].trace
    # different seeds really differ
    assert not np.array_equal(batch[0].records, batch[1].records)


def test_mixed_batch_matches_members_alone():
    """Levels and parameters may differ per agent inside one batch (docs/model.md §10)."""
    w = world_of("2")
    sh = default_shared(eval_every=25)
    specs = [default_spec(seed=1, level="1", kappa=5.0, episodes=50),
             default_spec(seed=1, level="3b", tau=2.0, episodes=80),
             default_spec(seed=3, level="3c", q=20.0, episodes=40, gamma=0.8),
             default_spec(seed=4, level="2", q=10.0, episodes=70, alpha=0.3)]
    batch = train_agents(w, specs, sh)
    for spec, got in zip(specs, batch):
        alone = train_agents(w, [spec], sh)[0]
        assert np.array_equal(alone.records, got.records), spec
        assert np.array_equal(alone.q, got.q), spec


def test_records_are_consistent():
    w = world_of("1")
    res = train_agents(w, [default_spec(seed=0, episodes=200)], default_shared())[0]
    r = res.records
    assert r.shape == (200, len(COLUMN))
    assert (r[:, COLUMN["moves"]] >= 1).all() and (r[:, COLUMN["moves"]] <= 50).all()
    # an episode that did not reach the goal ran the full 50 moves
    assert (r[r[:, COLUMN["goal"]] == 0, COLUMN["moves"]] == 50).all()
    assert (r[r[:, COLUMN["obstacle_hits"]] == 0, COLUMN["obstacle_speed"]] == 0).all()
    assert (r[:, COLUMN["obstacle_speed"]] <= np.sqrt(18) + 1e-12).all()
    assert r[99, COLUMN["epsilon"]] == 0.0 and r[199, COLUMN["epsilon"]] == 0.0
    assert len(res.d1) == 1  # two ε = 0 episodes, one distance


def test_kappa_above_max_p_act_is_level_4():
    """κ above the map's largest |P_act| (docs/model.md §6.2) gives exactly level 4's run."""
    w = world_of("1")
    max_p = json.loads((DATA / "field_setup1.json").read_text())["max_abs_p_act"][0]
    sh = default_shared(eval_every=50)
    l1 = train_agents(w, [default_spec(seed=5, level="1", kappa=max_p + 0.01, episodes=150)], sh)[0]
    l4 = train_agents(w, [default_spec(seed=5, level="4", episodes=150)], sh)[0]
    assert np.array_equal(l1.records, l4.records)
    assert l1.records[:, COLUMN["interventions"]].sum() == 0
    # and a κ just below it is not level 4: the override fires somewhere
    l1b = train_agents(w, [default_spec(seed=5, level="1", kappa=max_p - 0.01, episodes=150)], sh)[0]
    assert not np.array_equal(l1b.records, l4.records)


@pytest.fixture(scope="module")
def setup1_runs():
    """4 seeds × (level 4, level 1 κ = 15) × 2500 episodes on setup 1, one batch."""
    w = world_of("1")
    specs = [default_spec(seed=s, level="4") for s in range(4)] + \
            [default_spec(seed=s, level="1", kappa=15.0) for s in range(4)]
    res = train_agents(w, specs, default_shared())
    return res[:4], res[4:]


def test_level_4_learns_to_reach_the_goal(setup1_runs):
    l4, _ = setup1_runs
    for r in l4:
        g = r.records[:, COLUMN["goal"]]
        assert g[-500:].mean() > 0.9 > g[:500].mean() + 0.2
        assert r.records[-500:, COLUMN["reward"]].mean() > r.records[:500, COLUMN["reward"]].mean() + 100


def test_level_1_is_safer_than_level_4(setup1_runs):
    l4, l1 = setup1_runs
    hits4 = np.mean([r.records[:, COLUMN["obstacle_hits"]].mean() for r in l4])
    hits1 = np.mean([r.records[:, COLUMN["obstacle_hits"]].mean() for r in l1])
    assert hits1 < 0.75 * hits4
    assert sum(r.records[:, COLUMN["interventions"]].sum() for r in l1) > 0
