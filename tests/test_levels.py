"""The levels of docs/model.md §6 and the ε-greedy / softmax shell `act`, on hand-made Q rows."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import load_world
from defaults import belief_kwargs
from probabilities import softmax_probs

from apfcli.agent import levels as lv
from apfcli.agent import shell
from apfcli.agent.belief import Belief

THESIS = {0: -10.0, 1: -5.0, 2: -3.0}


def action(dvx, dvy):
    return 3 * (dvx + 1) + (dvy + 1)


def full_belief(n, setup=1):
    """Agents that know the whole map of `setup`: P-table = Φ (golden, tests/data)."""
    return Belief(load_world(setup), n, **belief_kwargs(prior="full"))


def ctx_for(belief, states, *, kappa=15.0, q=40.0, tau=5.0, boost=0.0, cutoff=-10.0):
    """StepContext of agents 0..n-1 at states [(x, y, vx, vy), ...] of setup 1's world."""
    w = load_world(1)
    s = np.array([w.state(*st) for st in states], np.int64)
    n = len(s)
    full = lambda v: np.broadcast_to(np.asarray(v, float), (n,)).copy()  # noqa: E731
    par = dict(kappa=full(kappa), q=full(q), tau=full(tau), pnet_boost=full(boost),
               cutoff=full(cutoff))
    return lv.StepContext(belief, np.arange(n), s, par)


def u_of(u0, u1):
    return np.stack([np.asarray(u0, float), np.asarray(u1, float)], 1)


# --------------------------------------------------------------------------- level 1

# (9,4): P_act (15, 0), |P_act| = 15, v* = (2, 0)          -> potential action dv (1, 0) = 7
# (1,11) = S: P_act (0, 0)
# (4,7): P_act (4, 17), |P_act| = sqrt(305) = 17.46, v* = (0, 2) -> dv (0, 1) = 5
# (10,4) with v = (1,1): P_act (9, 0), |P_act| = 9, v* = (1, 0) -> dv (0, -1) = 3
L1_STATES = [(9, 4, 0, 0), (1, 11, 0, 0), (4, 7, 0, 0), (10, 4, 1, 1)]
L1_Q = np.zeros((4, 9))
L1_Q[0, 0] = L1_Q[1, 8] = L1_Q[2, 0] = L1_Q[3, 2] = 1.0  # greedy: 0, 8, 0, 2


def level1(kappa, eps=0.0, u1=0.5):
    b = full_belief(4)
    ctx = ctx_for(b, L1_STATES, kappa=kappa)
    np.testing.assert_allclose(ctx.p_act_norm, [15.0, 0.0, np.sqrt(305.0), 9.0], rtol=1e-14)
    np.testing.assert_array_equal(ctx.pot_action, [7, 4, 5, 3])
    return shell.act(lv.level_1(L1_Q, ctx), u_of([0.3] * 4, [u1] * 4), np.full(4, eps), ctx)


def test_level_1_overrides_where_norm_reaches_kappa():
    a, fired = level1(15.0)
    np.testing.assert_array_equal(fired, [True, False, True, False])  # |P_act| >= 15
    np.testing.assert_array_equal(a, [7, 8, 5, 2])


def test_level_1_override_beats_exploration():
    a, fired = level1(15.0, eps=1.0, u1=0.5)  # everyone explores: floor(0.5 * 9) = 4
    np.testing.assert_array_equal(fired, [True, False, True, False])
    np.testing.assert_array_equal(a, [7, 4, 5, 4])


def test_level_1_kappa_zero_fires_wherever_p_act_is_felt():
    a, fired = level1(0.0)
    np.testing.assert_array_equal(fired, [True, False, True, True])  # not on S: P_act = 0
    np.testing.assert_array_equal(a, [7, 8, 5, 3])


def test_level_1_kappa_just_above_the_norm():
    a, fired = level1(15.0 + 1e-9)
    np.testing.assert_array_equal(fired, [False, False, True, False])
    np.testing.assert_array_equal(a, [0, 8, 5, 2])


def test_level_1_kappa_above_max_is_level_4():
    # 17.5 > max |P_act| of setup 1 (17.46): level 1 acts like level 4
    a, fired = level1(17.5)
    assert not fired.any()
    np.testing.assert_array_equal(a, [0, 8, 0, 2])
    b = full_belief(4)
    ctx = ctx_for(b, L1_STATES)
    a4, f4 = shell.act(lv.level_4(L1_Q, ctx), u_of([0.3] * 4, [0.5] * 4), np.zeros(4), ctx)
    np.testing.assert_array_equal(a4, a)
    assert not f4.any()


def test_level_1_per_agent_kappa():
    b = full_belief(4)
    ctx = ctx_for(b, L1_STATES, kappa=[20.0, 0.0, 17.0, 9.0])
    a, fired = shell.act(lv.level_1(L1_Q, ctx), u_of([0.3] * 4, [0.5] * 4), np.zeros(4), ctx)
    np.testing.assert_array_equal(fired, [False, False, True, True])
    np.testing.assert_array_equal(a, [0, 8, 5, 3])


def test_greedy_ties_go_to_the_lowest_index():
    b = full_belief(3)
    ctx = ctx_for(b, [(1, 11, 0, 0)] * 3)
    q = np.array([[1.0] * 9,
                  [0, 3, 3, 0, 0, 3, 0, 0, 0],
                  [0, 0, 0, 0, 0, 0, 0, 2, 2]], float)
    a, _ = shell.act(lv.level_4(q, ctx), u_of([0.9] * 3, [0.9] * 3), np.zeros(3), ctx)
    np.testing.assert_array_equal(a, [0, 1, 7])
    a1, fired = shell.act(lv.level_1(q, ctx), u_of([0.9] * 3, [0.9] * 3), np.zeros(3), ctx)
    np.testing.assert_array_equal(a1, [0, 1, 7])
    assert not fired.any()


# --------------------------------------------------------------------------- level 2

def test_level_2_predicted_cells():
    b = full_belief(1)
    w = load_world(1)
    # from (8,6) with v = (0,-1): v' = (dvx, -1 + dvy), cell = pos + v'
    cells = [(7, 4), (7, 5), (7, 6), (8, 4), (8, 5), (8, 6), (9, 4), (9, 5), (9, 6)]
    np.testing.assert_array_equal(b.pred_pos[w.state(8, 6, 0, -1)],
                                  [w.grid.pos(*c) for c in cells])
    # clipped to the grid: from S with v = (-3, 3) every action predicts S itself
    np.testing.assert_array_equal(b.pred_pos[w.state(1, 11, -3, 3)], [w.grid.pos(1, 11)] * 9)
    # v' = (3, 0) from (10, 2) predicts (11, 2), not beyond
    assert b.pred_pos[w.state(10, 2, 2, 0), action(1, 0)] == w.grid.pos(11, 2)


def test_level_2_adds_q_times_p_of_predicted_cell():
    b = full_belief(2)
    ctx = ctx_for(b, [(8, 6, 0, -1)] * 2, q=[40.0, 0.0])
    # Φ at the predicted cells (7,4) .. (9,6), from the golden field of setup 1
    p_pred = np.array([-10, -5, -3, -5, -5, -3, -3, -3, -3], float)
    np.testing.assert_array_equal(ctx.p_pred[0], p_pred)
    q = np.tile([300.0, 150, 0, 0, 0, 0, 0, 0, 10], (2, 1))
    ch = lv.level_2(q, ctx)
    assert ch.kind == "greedy" and ch.override is None
    np.testing.assert_array_equal(ch.values[0], q[0] + 40 * p_pred)
    np.testing.assert_array_equal(ch.values[0], [-100, -50, -120, -200, -200, -120, -120, -120, -110])
    np.testing.assert_array_equal(ch.values[1], q[1])  # q = 0: plain Q
    a, fired = shell.act(ch, u_of([0.9, 0.9], [0.1, 0.1]), np.zeros(2), ctx)
    np.testing.assert_array_equal(a, [1, 0])
    assert not fired.any()
    np.testing.assert_array_equal(q[0], [300.0, 150, 0, 0, 0, 0, 0, 0, 10])  # Q untouched


# --------------------------------------------------------------------------- level 3

Q3 = np.array([[1.0, 2.0, 3.0, -1.0, 0.5, 4.0, 2.0, 2.0, 0.0]])


def plain_softmax(z):
    e = np.exp(z - z.max())
    return e / e.sum()


def probs(level, q_shaping, tau=5.0, qrow=Q3, state=(5, 5, 0, 0)):
    b = full_belief(1)
    ctx = ctx_for(b, [state], q=q_shaping, tau=tau)
    ch = lv.LEVELS[level].choose(qrow, ctx)
    assert ch.kind == "softmax"
    return softmax_probs(ch.values)[0], ctx


@pytest.mark.parametrize("level", ["3a", "3b"])
def test_levels_3a_3b_ignore_q(level):
    p0, ctx = probs(level, 0.0)
    p40, ctx = probs(level, 40.0)
    assert ctx.p_here[0] == -7.5  # the potential is felt here: q*P(s) = -300 is not 0
    expected = plain_softmax(Q3[0] / 5.0)
    np.testing.assert_allclose(p0, expected, rtol=1e-12, atol=0)
    np.testing.assert_allclose(p40, expected, rtol=1e-12, atol=0)
    np.testing.assert_allclose(p40, p0, rtol=1e-12, atol=0)
    assert p0.argmax() == 5 and p0.max() > 0.17 > 0.07 > p0.min()  # and it is not uniform


def test_levels_3a_and_3b_are_identical():
    for q in (0.0, 40.0, -13.0):
        np.testing.assert_allclose(probs("3a", q)[0], probs("3b", q)[0], rtol=1e-12, atol=0)


def test_level_3c_uses_q_times_p():
    p, ctx = probs("3c", 40.0)
    # exp(q * P(s) * Q / tau) = exp(40 * -7.5 * Q / 5) = exp(-60 Q): prefers the lowest Q
    # (probabilities come from differences of the CDF: absolute precision ~1e-16)
    np.testing.assert_allclose(p, plain_softmax(-60.0 * Q3[0]), rtol=1e-12, atol=1e-15)
    assert p.argmax() == 3


def test_level_3c_with_q_zero_is_uniform():
    p, _ = probs("3c", 0.0)
    np.testing.assert_array_equal(p, np.full(9, 1 / 9))
    p, ctx = probs("3c", 40.0, state=(1, 11, 0, 0))  # P(S) = 0: also uniform
    assert ctx.p_here[0] == 0.0
    np.testing.assert_array_equal(p, np.full(9, 1 / 9))


@pytest.mark.parametrize("level", ["3a", "3b", "3c"])
def test_softmax_numerically_stable(level):
    qrow = np.array([[1e4, -1e4, 5e3, 0.0, 9999.0, -5e3, 1.0, 2.0, 3.0],
                     [1e4, 1e4, -1e4, 0.0, 0.0, 0.0, 0.0, 0.0, -1e4]])
    b = full_belief(2)
    ctx = ctx_for(b, [(5, 5, 0, 0)] * 2, q=1e3, tau=1e-6)
    assert (ctx.p_here == -7.5).all()
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        ch = lv.LEVELS[level].choose(qrow, ctx)
        p = softmax_probs(ch.values)
        a, _ = shell.act(ch, u_of([0.9, 0.9], [0.75, 0.75]), np.zeros(2), ctx)
    assert np.isfinite(p).all()
    np.testing.assert_allclose(p.sum(1), 1.0, rtol=1e-12)
    if level == "3c":  # q * P(s) < 0 reverses Q: all mass on the lowest Q
        np.testing.assert_array_equal(p[0], np.eye(9)[1])
        np.testing.assert_array_equal(p[1], [0, 0, 0.5, 0, 0, 0, 0, 0, 0.5])
        np.testing.assert_array_equal(a, [1, 8])
    else:  # all mass on the highest Q; ties split evenly
        np.testing.assert_array_equal(p[0], np.eye(9)[0])
        np.testing.assert_array_equal(p[1], [0.5, 0.5, 0, 0, 0, 0, 0, 0, 0])
        np.testing.assert_array_equal(a, [0, 1])


# --------------------------------------------------------------------------- the shell

def test_shell_explores_with_floor_u1_times_9():
    b = full_belief(4)
    ctx = ctx_for(b, [(1, 11, 0, 0)] * 4)
    q = np.tile(np.eye(9)[6], (4, 1))  # greedy action 6
    u = u_of([0.49, 0.49, 0.49, 0.5], [0.0, 0.999, 0.5, 0.3])
    a, fired = shell.act(lv.level_4(q, ctx), u, np.full(4, 0.5), ctx)
    np.testing.assert_array_equal(a, [0, 8, 4, 6])  # u0 = 0.5 is not < eps = 0.5: greedy
    assert not fired.any()


def test_shell_random_action_covers_all_nine():
    b = full_belief(9)
    ctx = ctx_for(b, [(1, 11, 0, 0)] * 9)
    q = np.zeros((9, 9))
    u1 = (np.arange(9) + 0.5) / 9
    a, _ = shell.act(lv.level_4(q, ctx), u_of(np.zeros(9), u1), np.full(9, 0.1), ctx)
    np.testing.assert_array_equal(a, np.arange(9))
    # eps = 0 never explores, even with u0 = 0
    a, _ = shell.act(lv.level_4(np.tile(np.eye(9)[2], (9, 1)), ctx), u_of(np.zeros(9), u1),
                  np.zeros(9), ctx)
    np.testing.assert_array_equal(a, np.full(9, 2))


def test_shell_explores_in_softmax_levels_too():
    b = full_belief(2)
    ctx = ctx_for(b, [(1, 11, 0, 0)] * 2, tau=1e-6)
    q = np.tile(np.eye(9)[6], (2, 1))  # softmax puts all mass on 6
    a, _ = shell.act(lv.level_3a(q, ctx), u_of([0.1, 0.9], [0.2, 0.2]), np.full(2, 0.5), ctx)
    np.testing.assert_array_equal(a, [1, 6])


def test_softmax_sampling_by_inverse_cdf():
    w = np.arange(1.0, 10.0)  # p = w / 45
    cdf = np.cumsum(w) / 45
    n = 9
    b = full_belief(n)
    ctx = ctx_for(b, [(1, 11, 0, 0)] * n)
    logits = np.tile(np.log(w), (n, 1))
    ch = lv.Choice("softmax", logits)
    np.testing.assert_allclose(softmax_probs(logits)[0], w / 45, rtol=1e-12)
    mid = (np.r_[0.0, cdf[:-1]] + cdf) / 2  # the middle of each action's CDF interval
    a, _ = shell.act(ch, u_of(np.ones(n), mid), np.zeros(n), ctx)
    np.testing.assert_array_equal(a, np.arange(9))
    # just below / above the boundaries 1/45 (actions 0|1) and 36/45 (actions 7|8)
    u1 = [1 / 45 - 1e-9, 1 / 45 + 1e-9, 36 / 45 - 1e-9, 36 / 45 + 1e-9]
    a, _ = shell.act(lv.Choice("softmax", logits[:4]), u_of(np.ones(4), u1), np.zeros(4),
                  ctx_for(full_belief(4), [(1, 11, 0, 0)] * 4))
    np.testing.assert_array_equal(a, [0, 1, 7, 8])


def test_softmax_sampling_frequencies():
    # a fine grid of u: each action is chosen in proportion to its probability
    n = 4500
    w = np.arange(1.0, 10.0)
    b = full_belief(1)  # all n rows are agent 0 on S
    s = np.full(n, load_world(1).start_state)
    par = {k: np.zeros(n) for k in ("kappa", "q", "pnet_boost", "cutoff")}
    par["tau"] = np.ones(n)
    ctx = lv.StepContext(b, np.zeros(n, np.int64), s, par)
    ch = lv.Choice("softmax", np.tile(np.log(w), (n, 1)))
    u1 = (np.arange(n) + 0.5) / n
    a, _ = shell.act(ch, u_of(np.ones(n), u1), np.zeros(n), ctx)
    np.testing.assert_array_equal(np.bincount(a, minlength=9), w * 100)
    assert (np.diff(a) >= 0).all()  # monotone in u: an inverse CDF
