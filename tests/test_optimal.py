"""Value iteration and the finite-horizon yardsticks against hand computations."""
from __future__ import annotations

import numpy as np
import pytest
from defaults import thesis_world

from apfcli.world import parse_map
from apfcli.world.optimal import best_episode, distance, free_states, q_star, rowmax

TINY = ["S.G",
        "...",
        "..."]


def test_optimal_return_on_a_3x3_map_by_hand():
    """From S=(1,1), v=0: the fastest safe way to G=(3,1) is two 1-cell moves right:
    dv=(+1,0) to (2,1) (-10), dv=(0,0) onto G (-10 + 500). Undiscounted 480; a 2-cell
    move would overshoot into the wall. Discounted: Q*(S, right) = -10 + 0.9 * 490 = 431."""
    w = thesis_world(parse_map(TINY))
    ep = best_episode(w, 0.9, 50)
    assert ep.reaches_goal and ep.moves == 2 and ep.collisions == 0
    assert ep.ret == pytest.approx(480.0)
    assert [a for _, a in ep.trace] == [7, 4]  # dv=(+1,0), then dv=(0,0)
    q = q_star(w, 0.9)
    s0 = w.start_state
    assert q[s0, 7] == pytest.approx(431.0)
    assert q[s0].max() == q[s0, 7]
    # standing on (2,1) with v=(1,0): one more move onto G, 490
    assert q[w.state(2, 1, 1, 0)].max() == pytest.approx(490.0)


def test_q_star_is_a_fixed_point_of_the_smdp_bellman_equation():
    w = thesis_world(parse_map(["S....", ".##..", "....G"]))
    g = 0.9
    q = q_star(w, g, tol=1e-12)
    S = w.n_states
    r, d = w.reward(g).reshape(S, 9), w.discount(g).reshape(S, 9)
    nxt, goal = w.next_state.reshape(S, 9), w.goal.reshape(S, 9)
    back = r + np.where(goal, 0.0, d * q.max(1)[nxt])
    assert np.abs(back - q).max() < 1e-10


def test_safest_episode_trades_reward_for_no_collisions():
    # the way to G either brushes the obstacle's neighbourhood or goes round; both are
    # collision-free here, so the safest episode has 0 collisions and at most the best reward
    w = thesis_world(parse_map(["S...", ".#..", "...G"]))
    best = best_episode(w, 0.9, 50)
    safe = best_episode(w, 0.9, 50, safest=True)
    assert safe.collisions == 0 and safe.reaches_goal
    assert safe.ret <= best.ret


def test_distance_ignores_obstacle_cells():
    w = thesis_world(parse_map(["S#G", "...", "..."]))
    mask = free_states(w)
    assert mask.sum() == 8 * w.kin.n_vel
    q, q2 = np.zeros((w.n_states, 9)), np.zeros((w.n_states, 9))
    q2[~mask] = 99.0  # differences on obstacle cells do not count
    assert distance(q, q2, mask) == 0.0
    q2[w.start_state, 3] = 9.0 * 8 * w.kin.n_vel
    assert distance(q, q2, mask) == pytest.approx(1.0)


def test_rowmax_is_numpys_row_max_bit_for_bit():
    rng = np.random.default_rng(5)
    q = rng.normal(size=(300, 9)) * 1e3
    q[3, 4], q[7, :] = np.nan, -np.inf  # NaN propagates; an all −inf row stays −inf
    q[9, [2, 6]] = np.inf
    assert rowmax(q).tobytes() == q.max(1).tobytes()
    out = np.empty(300)
    assert rowmax(q, out=out) is out
