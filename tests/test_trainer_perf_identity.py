"""The trainer's fast paths give the same bits as the plain computation (issue #3, docs/model.md §10).

- the small-batch path (apfcli/fastpath.py: one agent at a time in Python) against the
  lock-step numpy path, for every level and the unusual settings;
- each level's scalar twin against its level function, on random rows;
- the wide (actions-major) softmax sampler against the row-wise one, NaN and ±inf included;
- the per-state belief table against the lookups it replaces;
- digests of runs recorded with the trainer before it was made fast (greedy levels).
"""
from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import numpy as np
import pytest
from defaults import belief_kwargs, default_shared, default_spec, thesis_world
from omegaconf import OmegaConf

from apfcli.agent import levels as lv
from apfcli.agent import portable_exp, shell
from apfcli.agent.belief import Belief
from apfcli.learn import fastpath, lockstep, snapshots, train_agents
from apfcli.world import optimal, parse_map

CONF = Path(__file__).resolve().parents[1] / "conf"
THESIS = {0: -10.0, 1: -5.0, 2: -3.0}


@functools.cache
def world_of(setup: str, goal: str = "no_overshoot"):
    rows = list(OmegaConf.load(CONF / f"setup/{setup}.yaml").map)
    return thesis_world(parse_map(rows), goal_condition=goal)


def same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.records.tobytes() == y.records.tobytes(), x.spec
        assert x.q.tobytes() == y.q.tobytes(), x.spec
        assert np.asarray(x.d1).tobytes() == np.asarray(y.d1).tobytes(), x.spec
        assert x.ptable.tobytes() == y.ptable.tobytes(), x.spec
        assert x.trace == y.trace, x.spec


def both_paths(monkeypatch, world, specs, shared):
    monkeypatch.setattr(fastpath, "FAST_MAX", 10**6)
    fast = train_agents(world, specs, shared)
    monkeypatch.setattr(fastpath, "FAST_MAX", 0)
    batched = train_agents(world, specs, shared)
    return fast, batched


@pytest.mark.parametrize("level", ["1", "2", "3a", "3b", "3c", "4"])
def test_fast_path_is_the_batched_path(monkeypatch, level):
    specs = [default_spec(seed=s, level=level, episodes=120, kappa=[0.0, 8.0, 15.0][s],
                       tau=[0.5, 5.0, 30.0][s], q=[0.0, 10.0, 40.0][s]) for s in range(3)]
    same(*both_paths(monkeypatch, world_of("1"), specs, default_shared(eval_every=20)))


@pytest.mark.parametrize("case", ["boost", "random_start_full_prior", "zero_outside_stop",
                                  "gammas_alphas", "eps_kinds"])
def test_fast_path_unusual_settings(monkeypatch, case):
    w, sh = world_of("1"), default_shared(eval_every=25)
    if case == "boost":
        w = world_of("3")
        specs = [default_spec(seed=s, level=lv_, pnet_boost=[0.0, 0.01, 0.5][s], episodes=80)
                 for s in range(3) for lv_ in ("3a", "3b", "3c")]
    elif case == "random_start_full_prior":
        sh = default_shared(eval_every=25, random_episodes=40, region=(1, 1, 11, 11), prior="full")
        specs = [default_spec(seed=s, level=lv_, episodes=80) for s in (4, 5) for lv_ in ("1", "2")]
    elif case == "zero_outside_stop":
        w = world_of("2", "stop")
        sh = default_shared(eval_every=10, outside="zero", max_steps=30)
        specs = [default_spec(seed=s, level=lv_, kappa=0.0, episodes=60)
                 for s in (1, 2) for lv_ in ("1", "3c")]
    elif case == "gammas_alphas":
        specs = [default_spec(seed=1, level="3b", gamma=0.8, alpha=0.3, episodes=90),
                 default_spec(seed=2, level="1", gamma=0.95, episodes=70),
                 default_spec(seed=3, level="4", gamma=0.9, alpha=1.0, episodes=50)]
    else:
        specs = [default_spec(seed=3, level="1", episodes=90,
                           epsilon={"kind": "constant", "value": 0.2}),
                 default_spec(seed=3, level="3a", episodes=90,
                           epsilon={"kind": "restart", "a": 0.6, "b": 1.05, "c": 0.01,
                                    "residual": 0.05})]
    same(*both_paths(monkeypatch, w, specs, sh))


def test_wide_batch_matches_members_alone():
    """A batch wide enough for the actions-major softmax gives each seed's solo bits."""
    w, sh = world_of("1"), default_shared(eval_every=20)
    n = shell.WIDE + 8
    specs = [default_spec(seed=s, level=("3b", "3c", "1", "2")[s % 4], episodes=40 + s % 5)
             for s in range(n)]
    batch = train_agents(w, specs, sh)
    for k in (0, 1, 2, 3, n - 1):
        same([train_agents(w, [specs[k]], sh)[0]], [batch[k]])


def test_boost_is_per_agent_in_a_batch():
    """pnet_boost applies per agent: a boost-free agent batched with a boosted one is alone."""
    w, sh = world_of("3"), default_shared(eval_every=20)
    plain = default_spec(seed=9, level="3b", episodes=60)
    boosted = default_spec(seed=9, level="3b", episodes=60, pnet_boost=0.05)
    pair = train_agents(w, [plain, boosted] * 20, sh)  # wide enough for the batched path
    same([train_agents(w, [plain], sh)[0]], [pair[0]])
    same([train_agents(w, [boosted], sh)[0]], [pair[1]])


# --------------------------------------------------------------------------- level twins

@pytest.mark.parametrize("level", sorted(lv.LEVELS))
def test_every_level_twin_matches_its_level(level):
    if lv.LEVELS[level].twin is None:
        pytest.skip(f"level {level} has no scalar twin: it always runs batched")
    w = world_of("1")
    S, P = w.n_states, w.n_pos
    rng = np.random.default_rng(0)
    n = 300
    belief = Belief(w, n, **belief_kwargs(prior="full"))
    belief.known[::3] = 0  # some agents know nothing
    belief.recompute(np.arange(n))
    ids, s = np.arange(n), rng.integers(0, S, n)
    par = {"kappa": rng.choice([0.0, 5.0, 15.0, 1e9], n), "q": rng.choice([0.0, 1.0, 40.0], n),
           "tau": rng.choice([0.3, 5.0, 50.0], n), "pnet_boost": np.zeros(n),
           "cutoff": np.full(n, -10.0)}
    q = rng.normal(0, 50, (n, 9))
    q[::7] = q[::7, :1]  # ties
    ctx = lv.StepContext(belief, ids, s, par)
    ch = lv.LEVELS[level].choose(q, ctx)
    shared = belief.pot_action_table.tolist(), belief.pred_pos.tolist()  # every agent's, once
    for i in range(n):
        spec = default_spec(seed=0, level=level, kappa=par["kappa"][i], q=par["q"][i],
                         tau=par["tau"][i])
        c = lv.ScalarContext(spec, P, *shared)
        c.ptable, c.pnorm = belief.ptable[i].tolist(), belief.pnorm[i].tolist()
        c.pstar = belief.pstar[i].tolist()
        kind, values, over = lv.LEVELS[level].twin(q[i].tolist(), int(s[i]), c)
        assert kind == ch.kind
        assert np.array(values).tobytes() == np.ascontiguousarray(ch.values[i]).tobytes()
        fired = ch.override is not None and bool(ch.override[i])
        assert (over is not None) == fired
        if fired:
            assert over == ch.override_action[i]


def test_scalar_softmax_sample_matches_batched():
    w = world_of("1")
    rng = np.random.default_rng(1)
    n = 400
    v = rng.normal(0, 30, (n, 9))
    v[::5] = v[::5, :1]  # flat rows
    v[1::11, 3] = -np.inf
    u1 = rng.random(n)
    u1[::13] = 0.0
    belief = Belief(w, n, **belief_kwargs(prior="full"))
    par = {k: np.zeros(n) for k in ("kappa", "q", "tau", "cutoff")}
    par["pnet_boost"] = np.where(np.arange(n) % 3 == 0, 0.02, 0.0)
    s = rng.integers(0, w.n_states, n)
    ctx = lv.StepContext(belief, np.arange(n), s, par)
    want = shell.sample_softmax(v, u1, ctx)
    for i in range(n):
        c = lv.ScalarContext(default_spec(seed=0, pnet_boost=par["pnet_boost"][i]), w.n_pos,
                          belief.pot_action_table.tolist(), belief.pred_pos.tolist())
        c.ptable, c.pnorm = belief.ptable[i].tolist(), belief.pnorm[i].tolist()
        c.pstar = belief.pstar[i].tolist()
        got = shell.sample_softmax_one(v[i].tolist(), float(u1[i]), int(s[i]), c)
        if got is None:  # non-finite: the fast path hands the row to the batched code
            assert not np.isfinite(v[i]).all()
        else:
            assert got == want[i], i


# --------------------------------------------------------------------------- the shell

def test_wide_softmax_sampler_is_the_row_sampler():
    rng = np.random.default_rng(2)
    for n in (shell.WIDE, 100, 1000):
        v = rng.normal(0, 20, (n, 9)) * rng.choice([1e-3, 1.0, 1e3], (n, 1))
        v[::9] = 0.0
        u1 = rng.random(n)
        row = shell._sample_cdf(shell.softmax_cdf(v), u1)
        wide = shell._sample_softmax_wide(np.asfortranarray(v), u1)
        assert np.array_equal(row, wide)
        assert np.array_equal(row, shell._sample_softmax_wide(v, u1))
    v[3, 2] = np.nan  # then the sampler falls back to the row-wise one, NaN as 0
    assert shell._sample_softmax_wide(v, u1) is None
    ctx = lv.StepContext(None, np.arange(n), np.zeros(n, np.int64),
                 {k: np.zeros(n) for k in ("kappa", "q", "tau", "pnet_boost", "cutoff")})
    a = shell.sample_softmax(v, u1, ctx)
    z = np.nan_to_num(v - v.max(1, keepdims=True), nan=0.0, neginf=-np.inf)
    c = np.cumsum(portable_exp.exp(z), axis=1)
    assert np.array_equal(a, np.minimum((c < u1[:, None] * c[:, -1:]).sum(1), 8))


def test_softmax_cdf_with_nan_and_inf_as_before():
    v = np.array([[0.0, 1.0, 2.0, np.nan, 0, 0, 0, 0, 0],
                  [np.inf, 1.0, -np.inf, 0, 0, 0, 0, 0, 0],
                  [-np.inf] * 9,
                  [1.0, 2.0, -np.inf, 3, 4, 5, 6, 7, 8]])
    with np.errstate(invalid="ignore"):
        z = np.nan_to_num(v - v.max(1, keepdims=True), nan=0.0, neginf=-np.inf)
        assert np.array_equal(shell.softmax_cdf(v), np.cumsum(portable_exp.exp(z), axis=1))


def test_per_state_pot_action_is_the_lookup():
    w = world_of("3")
    b = Belief(w, 3, **belief_kwargs(prior="full"))
    flat = b.per_state("pot_action")
    b.known[1] = 0
    b.recompute(np.array([1]))  # kept current
    S = w.n_states
    ids, s = np.repeat(np.arange(3), S), np.tile(np.arange(S), 3)
    par = {k: np.zeros(3 * S) for k in ("kappa", "q", "tau", "pnet_boost", "cutoff")}
    direct = lv.StepContext(b, ids, s, par).pot_action
    fast = lv.StepContext(b, ids, s, par, rows=ids * S + s, pos=s % w.n_pos)
    assert np.array_equal(flat, direct) and np.array_equal(fast.pot_action, direct)
    assert np.array_equal(fast.p_here, b.ptable[ids, s % w.n_pos])
    assert np.array_equal(fast.p_act_norm, b.pnorm[ids, s % w.n_pos])


# --------------------------------------------------------------------------- old bits

def _digest(results) -> str:
    h = hashlib.sha256()
    for r in results:
        for x in (r.records, r.q, r.d1, r.ptable):
            h.update(np.ascontiguousarray(x).tobytes())
        h.update(repr(r.trace).encode())
    return h.hexdigest()


# recorded with the trainer of commit a6f38c1 (before issue #3), setup 1, 200 episodes; re-recorded
# when ε became a sequential division (b^(-n), docs/model.md §5.3): only the records' ε column
# moved (last bits), Q, d1, the P-table and the trace are those of a6f38c1's trainer
BEFORE = {
    ("1", 3): "bd963fcda728c22d9bca1131e2f3d16d2332a63100b1cc48ca4d3681fe0542f1",
    ("1", 40): "65e3c8e30fc6801aea74601d1e70809d641140f2e689f91e6d67a1c56161e091",
    ("2", 3): "8731737f2254aa558f06d5974e574da1492a1f6d4983a68c30b86060af43023a",
    ("2", 40): "dcfe08dac099ffbaf5ab780ae85ca3e2522da305a46c58a284e85cdd90a98202",
    ("4", 3): "b0f72589e44ae9b1a78aa51a52bf73cc645ad2484b2abc5986bd0796ed86c343",
    ("4", 40): "360e154fb04fe168c0b0c7711ad1063f288743fcec19405ecf89387b6bf1d685",
}


@pytest.mark.parametrize("level,batch", sorted(BEFORE))
def test_same_numbers_as_before_the_speed_work(level, batch):
    specs = [default_spec(seed=s, level=level, episodes=200, q=20.0, kappa=10.0)
             for s in range(batch)]
    assert _digest(train_agents(world_of("1"), specs, default_shared(eval_every=50))) == BEFORE[level, batch]


def test_fast_path_is_used_for_small_batches(monkeypatch):
    calls = []
    monkeypatch.setattr(fastpath, "train_each", lambda run, *a: calls.append(run.B) or
                        lockstep.train_lockstep(run, *a))
    train_agents(world_of("1"), [default_spec(seed=0, episodes=3)], default_shared())
    assert calls == [1]


# --------------------------------------------------------------------------- evaluations

def test_snapshots_give_back_each_agents_rows_as_saved_and_reuse_the_slots():
    snaps = snapshots.Snapshots(B=3, S=5, A=9)
    dirty = np.zeros(15, bool)
    q = np.arange(3 * 9, dtype=float).reshape(3, 9)
    snaps.changing(dirty, np.array([4, 11]), np.array([0, 2]), q[:2])  # rows b*S + s
    snaps.changing(dirty, np.array([13, 4]), np.array([2, 0]), q[1:] + 50)  # 4: seen already
    assert np.flatnonzero(dirty).tolist() == [4, 11, 13]
    none = np.zeros((0, 9))
    np.testing.assert_array_equal(snaps.pop(2, np.array([1, 3]), none), [q[1], q[1] + 50])
    assert snaps.count.tolist() == [1, 0, 0]  # agent 2's slots are free again
    dirty[[11, 13]] = False
    snaps.changing(dirty, np.array([10]), np.array([2]), q[:1] + 100)  # reuses agent 2's slot 0
    np.testing.assert_array_equal(snaps.pop(2, np.array([0]), none), q[:1] + 100)
    np.testing.assert_array_equal(snaps.pop(0, np.array([4]), none), q[:1])


@pytest.mark.parametrize("copy_max", [0, 2**40])
def test_d1_is_the_same_from_snapshots_and_from_a_copy(monkeypatch, copy_max):
    """The lock-step path keeps d1's previous rows as a copy of Q or in slots, by size;
    both give the bits of the per-agent path (which keeps its own copy)."""
    monkeypatch.setattr(snapshots, "COPY_MAX_BYTES", copy_max)
    specs = [default_spec(seed=s, level=["1", "3b", "4"][s % 3], episodes=90, q=20.0, kappa=10.0)
             for s in range(6)]
    same(*both_paths(monkeypatch, world_of("2"), specs, default_shared(eval_every=15)))


def test_row_distance_of_a_row_does_not_depend_on_the_rows_beside_it():
    rng = np.random.default_rng(3)
    q, ref = rng.normal(size=(500, 9)) * 1e3, rng.normal(size=(500, 9))
    whole = optimal.row_distance(q, ref)
    alone = np.concatenate([optimal.row_distance(q[i:i + 1], ref[i:i + 1]) for i in range(500)])
    assert whole.tobytes() == alone.tobytes()
    mask = rng.random(500) < 0.7
    assert optimal.distance(q, ref, mask) == pytest.approx(np.abs(q[mask] - ref[mask]).mean(),
                                                           rel=1e-12)


@pytest.mark.parametrize("fast_max", [0, 10**6])
def test_d_qstar_kept_per_changed_row_equals_a_full_recount(monkeypatch, fast_max):
    """Both paths keep d(Q, Q*) per changed row; after the last (ε = 0) episode it must be
    the distance of the final Q counted over every free state."""
    monkeypatch.setattr(fastpath, "FAST_MAX", fast_max)
    w = world_of("1")
    specs = [default_spec(seed=s, level=lvl, episodes=100, q=20.0, kappa=10.0)
             for s, lvl in enumerate(["1", "2", "3b", "4"])]
    for r in train_agents(w, specs, default_shared(eval_every=25)):
        assert len(r.d_qstar) == 4
        full = optimal.distance(r.q, optimal.q_star_of(w, r.spec.gamma), optimal.free_states_of(w))
        assert r.d_qstar[-1] == full
        assert len(set(r.d_qstar.tolist())) == 4  # it moves as Q learns
