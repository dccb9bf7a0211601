"""Beyond the thesis (docs/model.md §6.7–§6.10): levels 3s, shield and pbrs, q_init = potential,
the optimal yardsticks of every run, and the `beyond` preset and its report.

Level tests run on hand-made beliefs: a 5x3 map whose P-table is set by hand, so every
predicted cell and path can be checked against a hand computation.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from defaults import belief_kwargs, default_shared, default_spec, thesis_world
from probabilities import softmax_probs

from apfcli.agent import levels as lv
from apfcli.agent import shell
from apfcli.agent.belief import Belief
from apfcli.learn import COLUMN, fastpath, lockstep, train_agents
from apfcli.learn.batch import Batch
from apfcli.measure import metrics as mt
from apfcli.report.sections import beyond
from apfcli.world import optimal, parse_map

ROOT = Path(__file__).resolve().parents[1]
THESIS = {0: -10.0, 1: -5.0, 2: -3.0}
W5 = thesis_world(parse_map(["S...G", ".....", "....."]))  # 5x3, no obstacles


def action(dvx, dvy):
    return 3 * (dvx + 1) + (dvy + 1)


def hand_belief(values: dict, n: int = 1) -> Belief:
    """Agents on W5 whose P-table is 0 but at the cells given {(x, y): P}."""
    b = Belief(W5, n, **belief_kwargs())
    for (x, y), v in values.items():
        b.ptable[:, W5.grid.pos(x, y)] = v
    return b


def ctx_at(belief, states, *, q=40.0, tau=5.0, cutoff=-10.0):
    s = np.array([W5.state(*st) for st in states], np.int64)
    n = len(s)
    full = lambda v: np.full(n, float(v))  # noqa: E731
    par = dict(kappa=full(15.0), q=full(q), tau=full(tau), pnet_boost=full(0.0),
               cutoff=full(cutoff))
    return lv.StepContext(belief, np.arange(n), s, par)


def softmax(x):
    e = [math.exp(v - max(x)) for v in x]
    return [v / sum(e) for v in e]


# --------------------------------------------------------------------------- 3s

P3S = {(2, 1): -3.0, (3, 1): -5.0, (4, 1): -10.0, (2, 2): -5.0, (4, 2): -3.0, (3, 3): -5.0,
       (4, 3): -10.0}


def test_3s_is_softmax_of_q_over_tau_plus_q_times_p_of_the_predicted_cell():
    """At (3,2) standing still, action (dvx, dvy) predicts the cell (3+dvx, 2+dvy)."""
    b = hand_belief(P3S)
    qrow = np.array([[0.5, -1.0, 2.0, 0.0, 1.5, -0.5, 3.0, 1.0, -2.0]])
    ctx = ctx_at(b, [(3, 2, 0, 0)], q=0.3, tau=2.0)
    logits = []
    for a in range(9):
        dvx, dvy = a // 3 - 1, a % 3 - 1
        logits.append(qrow[0, a] / 2.0 + 0.3 * P3S.get((3 + dvx, 2 + dvy), 0.0))
    # e.g. a = 0 (dv = (-1,-1)) -> (2,1): 0.5/2 + 0.3*(-3) = -0.65
    assert logits[0] == pytest.approx(-0.65)
    ch = lv.level_3s(qrow, ctx)
    assert ch.kind == "softmax"
    np.testing.assert_allclose(softmax_probs(ch.values)[0], softmax(logits), rtol=1e-12)


def test_3s_predicted_cell_is_clipped_to_the_grid():
    """At (5,1) with v = (-1, 1): dv = (1,1) gives v' = (0, 2) -> (5, 3); dv = (-1,1) gives
    v' = (-2, 2) -> (3, 3); dv = (1,-1) gives v' = (0, 0) -> (5, 1); dv = (0,0) -> (4, 2);
    the rest clip: dv = (1, 0) -> v' = (0, 1) -> (5, 2)."""
    vals = {(5, 3): -5.0, (3, 3): -10.0, (5, 1): -3.0, (4, 2): -1.0, (5, 2): -2.0}
    b = hand_belief(vals)
    ctx = ctx_at(b, [(5, 1, -1, 1)], q=1.0, tau=1.0)
    q0 = np.zeros((1, 9))
    v = lv.level_3s(q0, ctx).values[0]
    assert v[action(1, 1)] == -5.0 and v[action(-1, 1)] == -10.0
    assert v[action(1, -1)] == -3.0 and v[action(0, 0)] == -1.0 and v[action(1, 0)] == -2.0


def test_3s_differs_from_3b_only_by_its_action_dependent_term():
    b = hand_belief(P3S)
    ctx = ctx_at(b, [(3, 2, 0, 0)], q=0.0, tau=3.0)
    qrow = np.arange(9.0)[None] / 7
    np.testing.assert_allclose(softmax_probs(lv.level_3s(qrow, ctx).values),
                               softmax_probs(lv.level_3b(qrow, ctx).values), rtol=1e-14)


# --------------------------------------------------------------------------- shield

def test_shield_removes_actions_entering_a_known_obstacle():
    # at (3,2) standing still: dv = (1,0) -> (4,2) and dv = (-1,-1) -> (2,1) are obstacles
    b = hand_belief({(4, 2): -10.0, (2, 1): -10.0, (3, 3): -7.5})
    ctx = ctx_at(b, [(3, 2, 0, 0)])
    allowed = lv.shield_mask(ctx)[0]
    assert [a for a in range(9) if not allowed[a]] == [action(-1, -1), action(1, 0)]
    # a cell at -7.5 (two fields merged) is not <= -10; with cutoff -7 it is
    ctx7 = ctx_at(b, [(3, 2, 0, 0)], cutoff=-7.0)
    assert not lv.shield_mask(ctx7)[0][action(0, 1)]


def test_shield_checks_every_sub_step_of_the_path():
    """From (1,2) with v = (1,0), dv = (1,0) plans v' = (2,0): sub-steps (2,2), (3,2). An
    obstacle on (3,2) removes it; v' = (2,1) goes (2,3), (3,3) (1/2 rounds away from 0) and
    v' = (1,0) stops on (2,2): both stay allowed."""
    b = hand_belief({(3, 2): -10.0})
    allowed = lv.shield_mask(ctx_at(b, [(1, 2, 1, 0)]))[0]
    assert [a for a in range(9) if not allowed[a]] == [action(1, 0)]
    # from (1,2) with v = (2,0), dv = (1,0) plans v' = (3,0): (2,2), (3,2), (4,2). Its end
    # cell (4,2) is free, its path is not: removed (the predicted cell alone would keep it)
    allowed = lv.shield_mask(ctx_at(b, [(1, 2, 2, 0)]))[0]
    assert not allowed[action(1, 0)] and not allowed[action(0, 0)]


def test_shield_leaves_out_cells_outside_the_grid():
    """From (5,2) with v = (1,1): dv = (1,0) plans v' = (2,1) whose sub-steps (6,3), (7,3)
    are outside (a wall hit: walls carry no potential), so it stays allowed even with an
    obstacle on (5,3), the cell clipping would read; dv = (-1,0), v' = (0,1), enters (5,3)."""
    b = hand_belief({(5, 3): -10.0})
    allowed = lv.shield_mask(ctx_at(b, [(5, 2, 1, 1)]))[0]
    assert allowed[action(1, 0)]
    assert not allowed[action(-1, 0)]


def test_shield_greedy_and_exploration_range_over_the_allowed_actions_only():
    n = 900
    b = hand_belief({(4, 2): -10.0, (2, 1): -10.0}, n)
    removed = {action(-1, -1), action(1, 0)}
    ctx = ctx_at(b, [(3, 2, 0, 0)] * n)
    q = np.zeros((n, 9))
    q[:, action(1, 0)] = 5.0  # the best action is removed
    q[:, action(0, 1)] = 2.0  # the best allowed one
    ch = lv.level_shield(q, ctx)
    assert ch.intervened.all()
    u1 = (np.arange(n) + 0.5) / n
    a, fired = shell.choose(ch, np.zeros(n), u1, np.zeros(n), ctx)  # ε = 0: greedy
    assert (a == action(0, 1)).all() and fired.all()
    a, _ = shell.choose(ch, np.zeros(n), u1, np.ones(n), ctx)  # ε = 1: explore
    assert not set(a.tolist()) & removed
    counts = np.bincount(a, minlength=9)[[x for x in range(9) if x not in removed]]
    assert counts.max() - counts.min() <= 1  # uniform among the 7 allowed
    # greedy trace (mode) too
    a, _ = shell.act(ch, np.zeros((n, 2)), np.zeros(n), ctx, greedy=True)
    assert (a == action(0, 1)).all()


def test_shield_exploration_with_everything_allowed_is_the_plain_shell():
    n = 500
    b = hand_belief({}, n)
    ctx = ctx_at(b, [(3, 2, 0, 0)] * n)
    rng = np.random.default_rng(1)
    q, u0, u1 = rng.normal(size=(n, 9)), rng.random(n), rng.random(n)
    eps = np.full(n, 0.5)
    a_sh, fired = shell.choose(lv.level_shield(q, ctx), u0, u1, eps, ctx)
    a_4, _ = shell.choose(lv.level_4(q, ctx), u0, u1, eps, ctx)
    np.testing.assert_array_equal(a_sh, a_4)
    assert not fired.any()


def test_shield_fallback_takes_the_highest_predicted_cell():
    """From (1,2) with v = (2,0) every v' has vx >= 1, so every path starts on column 2,
    all obstacles: nothing is allowed. The predicted cells are pos + v' (clipped); (4,3),
    for v' = (3,1), i.e. dv = (1,1), has the highest P (-1)."""
    vals = {(2, y): -10.0 for y in (1, 2, 3)}
    vals.update({(3, y): -5.0 for y in (1, 2, 3)})
    vals.update({(4, 1): -5.0, (4, 2): -5.0, (4, 3): -1.0})
    n = 50
    b = hand_belief(vals, n)
    ctx = ctx_at(b, [(1, 2, 2, 0)] * n)
    assert not lv.shield_mask(ctx).any()
    q = np.zeros((n, 9))
    q[:, 0] = 9.0
    ch = lv.level_shield(q, ctx)
    rng = np.random.default_rng(0)
    for eps in (0.0, 1.0):
        a, fired = shell.choose(ch, rng.random(n), rng.random(n), np.full(n, eps), ctx)
        assert (a == action(1, 1)).all() and fired.all()


# --------------------------------------------------------------------------- pbrs

def test_shaping_is_the_potential_difference():
    b = hand_belief({(2, 2): -5.0, (3, 2): -3.0, (4, 2): -10.0}, n=3)
    p = lambda x, y: W5.grid.pos(x, y)  # noqa: E731
    pos = np.array([p(2, 2), p(3, 2), p(4, 2)])
    pos2 = np.array([p(3, 2), p(1, 1), p(4, 2)])
    disc = np.array([0.9, 0.81, 0.729])
    gain = np.array([40.0, 2.0, 0.5])
    f = lockstep.shaping(b, np.arange(3), pos, pos2, disc, np.zeros(3), gain)
    np.testing.assert_allclose(f, [0.9 * 40 * -3.0 - 40 * -5.0,  # 92
                                   0.81 * 2 * 0.0 - 2 * -3.0,  # 6
                                   0.729 * 0.5 * -10 - 0.5 * -10], rtol=1e-14)
    # at the goal the next potential is that of a terminal state: 0
    f = lockstep.shaping(b, np.arange(3), pos, pos2, disc, np.ones(3), gain)
    np.testing.assert_allclose(f, [200.0, 6.0, 5.0], rtol=1e-14)


TINY = thesis_world(parse_map(["S.G", "...", ".#."]))  # Φ(S) = -3, Φ(2,2) = -5 ...


def _q0(seed, S):
    return 1e-4 + 9e-4 * np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[0]).random((S, 9))


@pytest.mark.parametrize("seed", [0, 3, 5])
def test_pbrs_one_move_target_has_f_and_the_reward_has_not(seed):
    """One move from S with the whole map known (P-table = Φ): level 4 and pbrs make the
    same move and record the same reward (the environment's); pbrs' Q-update target is
    r + F + γ^n max Q(s'), F = γ^n·q·Φ(s') − q·Φ(s)."""
    w, sh = TINY, default_shared(max_steps=1, prior="full")
    l4 = train_agents(w, [default_spec(seed=seed, level="4", episodes=1)], sh)[0]
    pb = train_agents(w, [default_spec(seed=seed, level="pbrs", q=40.0, episodes=1)], sh)[0]
    q0 = _q0(seed, w.n_states)
    (s, a), = np.argwhere(l4.q != q0).tolist()
    assert np.argwhere(pb.q != q0).tolist() == [[s, a]]
    assert l4.records.tobytes() == pb.records.tobytes()  # reported reward unchanged
    sa = s * 9 + a
    r = w.reward(0.9)[sa]
    assert pb.records[0, COLUMN["reward"]] == r
    assert pb.ptable.tolist() == w.phi.tolist()
    s2 = w.next_state[sa]
    disc = 0.9 ** max(int(w.n_steps[sa]), 1)
    phi, phi2 = w.phi[s % w.n_pos], w.phi[s2 % w.n_pos]
    assert phi == -3.0  # S by hand: Chebyshev distance 2 from the obstacle (2,3)
    shaping = disc * 40.0 * phi2 - 40.0 * phi
    boot = disc * q0[s2].max()
    assert l4.q[s, a] == pytest.approx(q0[s, a] + 0.1 * (r + boot - q0[s, a]), rel=1e-13)
    assert pb.q[s, a] == pytest.approx(q0[s, a] + 0.1 * (r + shaping + boot - q0[s, a]),
                                       rel=1e-13)
    assert pb.q[s, a] - l4.q[s, a] == pytest.approx(0.1 * shaping, rel=1e-9)


def test_pbrs_with_q_zero_is_level_4_bit_for_bit():
    w = TINY
    sh = default_shared(eval_every=10, prior="full")
    a = train_agents(w, [default_spec(seed=s, level="4", episodes=40) for s in (1, 2)], sh)
    b = train_agents(w, [default_spec(seed=s, level="pbrs", q=0.0, episodes=40) for s in (1, 2)], sh)
    for x, y in zip(a, b):
        assert x.records.tobytes() == y.records.tobytes()
        assert x.q.tobytes() == y.q.tobytes()


# --------------------------------------------------------------------------- q_init

def test_q_init_potential_is_noise_plus_q_times_p_of_the_predicted_cell():
    w = TINY
    specs = [default_spec(seed=4, level="4", q=40.0, q_init="potential"),
             default_spec(seed=4, level="4", q=40.0)]
    run = Batch(w, specs, default_shared(prior="full"))
    noise = _q0(4, w.n_states)
    assert run.Q[1].tobytes() == noise.tobytes()  # uniform: the same draws as before
    pred = run.belief.pred_pos  # (S, 9) cell pos + v' clipped
    np.testing.assert_array_equal(run.Q[0], noise + 40.0 * w.phi[pred])
    # by hand: from S = (1,1) standing still, dv = (0,1) predicts (1,2), Φ = -5
    s0 = w.start_state
    assert run.Q[0][s0, action(0, 1)] == noise[s0, action(0, 1)] + 40.0 * -5.0
    # the agent's initial belief: all zeros unless prior = full, then q_init changes nothing
    run = Batch(w, specs, default_shared())
    assert run.Q[0].tobytes() == noise.tobytes()


def test_q_init_config_key():
    from apfcli.run.config import ConfigError, from_dict

    assert from_dict(q_init="potential").q_init == "potential"
    with pytest.raises(ConfigError, match="q_init"):
        from_dict(q_init="optimistic")


# --------------------------------------------------------------------------- bit-identity

def _same(x, y):
    assert x.records.tobytes() == y.records.tobytes(), x.spec
    assert x.q.tobytes() == y.q.tobytes(), x.spec
    assert np.asarray(x.d1).tobytes() == np.asarray(y.d1).tobytes(), x.spec
    assert x.d_qstar.tobytes() == y.d_qstar.tobytes(), x.spec
    assert x.trace == y.trace, x.spec


W1 = None


def world1():
    global W1
    if W1 is None:
        from conftest import load_world
        W1 = load_world(1)
    return W1


@pytest.mark.parametrize("level", ["3s", "shield", "pbrs"])
def test_new_levels_same_bits_alone_and_in_a_batch(level):
    w, sh = world1(), default_shared(eval_every=20)
    mk = lambda sd: default_spec(seed=sd, level=level, episodes=60, tau=5.0, q=40.0)  # noqa: E731
    alone = train_agents(w, [mk(2)], sh)[0]
    batch = train_agents(w, [mk(sd) for sd in range(4)], sh)
    _same(alone, batch[2])
    assert not np.array_equal(batch[0].records, batch[1].records)


def test_mixed_wide_batch_with_the_new_levels_matches_members_alone():
    """33 agents (the wide softmax layout from 32 on), every new level and q_init mixed."""
    w, sh = world1(), default_shared(eval_every=10, prior="full")
    kinds = [("3s", "uniform"), ("shield", "uniform"), ("pbrs", "uniform"), ("4", "potential"),
             ("2", "uniform"), ("3b", "uniform")]
    specs = [default_spec(seed=s, level=kinds[s % 6][0], q_init=kinds[s % 6][1], episodes=20,
                       q=[10.0, 40.0][s % 2]) for s in range(33)]
    batch = train_agents(w, specs, sh)
    for i in (0, 1, 2, 3, 8, 32):
        _same(train_agents(w, [specs[i]], sh)[0], batch[i])


def test_new_levels_run_batched_and_q_init_is_in_both_paths(monkeypatch):
    w = world1()
    for level in ("3s", "shield", "pbrs"):
        assert not fastpath.eligible(Batch(w, [default_spec(seed=0, level=level)], default_shared()))
    # even if pbrs had a scalar twin, shaped learning has none: it stays batched
    with_twin = dataclasses.replace(lv.LEVELS["pbrs"], twin=lv.LEVELS["4"].twin)
    monkeypatch.setitem(lv.LEVELS, "pbrs", with_twin)
    assert not fastpath.eligible(Batch(w, [default_spec(seed=0, level="pbrs")], default_shared()))
    monkeypatch.setitem(lv.LEVELS, "pbrs", dataclasses.replace(with_twin, twin=None))
    # level 4 + q_init: the fast path (init is shared) gives the batched path's bits
    specs = [default_spec(seed=s, level="4", q_init="potential", episodes=50) for s in (0, 1)]
    sh = default_shared(eval_every=10, prior="full")
    assert fastpath.eligible(Batch(w, specs, sh))
    fast = train_agents(w, specs, sh)
    monkeypatch.setattr(fastpath, "FAST_MAX", 0)
    for x, y in zip(fast, train_agents(w, specs, sh)):
        _same(x, y)


# --------------------------------------------------------------------------- yardsticks

def test_every_run_reports_its_distance_to_the_optimum():
    from apfcli.run.rundir import episodes_arrays
    from apfcli.run.training import train_config

    run = train_config(level="shield", setup="3", episodes=40, eval_every=10, seeds=3)
    m = run.metrics
    for k in ("optimal_return", "safest_return", "safest_collisions", "final_d_qstar",
              "greedy_return"):
        assert k in mt.RUN_METRICS and m[k]["mean"] is not None, k
    best = optimal.best_episode(run.world, 0.9, 50)
    assert m["optimal_return"]["per_seed"] == [best.ret] * 3
    for g, o in zip(m["greedy_return"]["per_seed"], m["optimal_return"]["per_seed"]):
        assert o >= g
    assert m["safest_collisions"]["mean"] == 0.0
    for r, d in zip(run.results, m["final_d_qstar"]["per_seed"]):
        assert len(r.d_qstar) == 4  # one per ε = 0 evaluation
        assert r.d_qstar[-1] == d  # the last episode is an evaluation: Q then is the final Q
    arr = episodes_arrays(run)
    assert arr["d_qstar"].shape == (3, 4)


def test_q_star_is_cached_per_world_and_gamma():
    w = TINY
    a = optimal.q_star_of(w, 0.9)
    assert optimal.q_star_of(w, 0.9) is a and not a.flags.writeable
    assert optimal.q_star_of(w, 0.8) is not a
    y = optimal.yardsticks(w, 0.9, 50)
    assert y["optimal_return"] == optimal.best_episode(w, 0.9, 50).ret


# --------------------------------------------------------------------------- the preset

def test_beyond_preset_sweeps_every_level_on_every_setup():
    from hydra import compose, initialize_config_module

    from apfcli.run.config import register_configs, validate

    exp = yaml.safe_load((ROOT / "conf/experiment/beyond.yaml").read_text())
    params = exp["hydra"]["sweeper"]["params"]
    variants = params["+variant"].split(",")
    assert [s.strip('"') for s in params["setup"].split(",")] == ["1", "2", "3"]
    assert exp["seeds"] == 8
    register_configs()
    levels = {}
    with initialize_config_module(config_module="apfcli.conf", version_base="1.3"):
        for v in variants:
            cfg = compose(config_name="config",
                          overrides=["+experiment=beyond", f"+variant={v}", 'setup="2"'])
            validate(cfg)
            levels[v] = (str(cfg.level.name), cfg.potential.prior, cfg.q_init, cfg.kappa)
    assert {lv_ for lv_, *_ in levels.values()} == {"1", "2", "3b", "3c", "3s", "shield",
                                                    "pbrs", "4"}
    assert levels["L1_kappa15"][3] == 15.0
    assert levels["L2_full"][:3] == ("2", "full", "uniform")
    assert levels["L4_qinit_full"][:3] == ("4", "full", "potential")


def _job(setup, level, r, s, **extra):
    from apfcli.report.jobs import Job, flatten

    cfg = {"setup": {"name": setup}, "level": {"name": level}, "kappa": 15.0,
           "potential": {"prior": extra.pop("prior", "sensed")},
           "q_init": extra.pop("q_init", "uniform"), "episodes": 2500}
    met = lambda m, h: {"mean": m, "ci95": [m - h, m + h], "n": 8}  # noqa: E731
    metrics = {"r_avg": met(*r), "safmet": met(*s), "goal_rate_last500": met(0.5, 0.1),
               "obstacle_hits_per_episode": met(1.0, 0.1), "greedy_return": met(100.0, 5.0),
               "final_d_qstar": met(50.0, 1.0), "optimal_return": met(400.0, 0.0),
               "safest_return": met(400.0, 0.0), "safest_collisions": met(0.0, 0.0)}
    return Job(path=Path(f"/x/{setup}{level}"), summary={"config": cfg, "metrics": metrics,
                                                         "seeds": list(range(8))},
               overrides=[], flat=flatten(cfg))


def test_beyond_answers_from_the_intervals(tmp_path):
    jobs = [_job("1", "1", (-100, 10), (2.0, 0.2)),
            _job("1", "shield", (-50, 10), (1.0, 0.2)),   # beats 1 on both
            _job("1", "4", (-20, 40), (3.0, 0.5)),        # best mean r_avg, overlaps shield
            _job("1", "2", (-90, 20), (1.9, 0.5), prior="full"),
            _job("1", "4", (-95, 20), (2.2, 0.5), prior="full", q_init="potential"),
            _job("2", "1", (-100, 10), (2.0, 0.2)),
            _job("2", "3s", (-105, 10), (1.0, 0.2)),      # safer, not better
            _job("2", "2", (-300, 10), (0.7, 0.05), prior="full"),
            _job("2", "4", (100, 10), (0.46, 0.02), prior="full", q_init="potential")]
    from apfcli.report.jobs import swept_keys

    swept = swept_keys(jobs)
    sec = beyond.beyond_section(jobs, swept, tmp_path)
    a1, a2 = sec.data["1"], sec.data["2"]
    assert a1["beats_baseline"] == ["shield"] and a1["safest"] == "shield"
    assert a1["best"] == "4" and not a1["best_clear"]
    assert a1["twin"]["r_avg"]["better"] is None  # -90 ± 20 against -95 ± 20
    assert a1["twin"]["r_avg"]["level 2"] == -90
    assert a2["beats_baseline"] == [] and a2["safer"] == ["3s"]
    # lower is better for safmet: q_init's lower safmet makes it the better one
    assert a2["twin"]["r_avg"]["better"] == a2["twin"]["safmet"]["better"] == "4 + q_init"
    assert "no level" in beyond.answers_md("2", a2)
    assert [beyond.label(j) for j in jobs[3:5]] == [beyond.TWIN_A, beyond.TWIN_B]
    assert all(f.exists() for f in sec.figures) and len(sec.figures) == 2
    assert "| 1 (κ = 15) | 8 | -100 [-110, -90] |" in sec.md
