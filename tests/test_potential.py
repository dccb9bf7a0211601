"""Potential fields (docs/model.md §4): Φ, merging, Pnet/P_act, the potential action, the P-table."""
from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from conftest import DATA, ROOT, load_world
from defaults import belief_kwargs, thesis_world
from omegaconf import OmegaConf

from apfcli.agent import belief as pab
from apfcli.agent.belief import Belief
from apfcli.world import field as pot
from apfcli.world import kinematics, parse_map

THESIS = {0: -10.0, 1: -5.0, 2: -3.0}


def golden_field(setup):
    return json.loads((DATA / f"field_setup{setup}.json").read_text())


def field_of(rows, table=THESIS, merge=0.75):
    """Φ of a hand-made map as an (H, W) array."""
    g = parse_map(rows)
    phi, _ = pot.true_field(pot.Geometry.of(g), table, merge)
    return phi.reshape(g.height, g.width)


def p_act_at(ptable_hw, x, y, outside="edge"):
    h, w = ptable_hw.shape
    pa = pab.p_act(np.asarray(ptable_hw, float).reshape(1, -1), w, h, outside)
    return tuple(pa[0, (y - 1) * w + (x - 1)])


# --------------------------------------------------------------------------- golden

@pytest.mark.parametrize("setup", [1, 2, 3])
def test_golden_phi(setup):
    w, gold = load_world(setup), golden_field(setup)
    assert (gold["W"], gold["H"]) == (w.grid.width, w.grid.height)
    assert tuple(gold["start"]) == w.grid.start and tuple(gold["goal"]) == w.grid.goal
    np.testing.assert_array_equal(w.phi.reshape(w.grid.height, w.grid.width), gold["phi"])
    assert not w.phi_clipped


@pytest.mark.parametrize("setup", [1, 2, 3])
def test_golden_p_act_full_map(setup):
    w, gold = load_world(setup), golden_field(setup)
    pa = pab.p_act(w.phi[None], w.grid.width, w.grid.height, "edge")[0]
    np.testing.assert_array_equal(pa.reshape(w.grid.height, w.grid.width, 2),
                                  gold["p_act_full_map"])


@pytest.mark.parametrize("setup", [1, 2, 3])
def test_golden_max_abs_p_act(setup):
    w, gold = load_world(setup), golden_field(setup)
    value, where = gold["max_abs_p_act"]
    b = Belief(w, 1, **belief_kwargs(prior="full"))
    norm = np.where(w.grid.obstacle.ravel(), -1.0, b.pnorm[0])  # free cells only
    assert norm.max() == pytest.approx(value, rel=1e-12)
    at = {w.grid.xy(int(p)) for p in np.flatnonzero(np.isclose(norm, value, rtol=1e-12))}
    assert at == {tuple(c) for c in where}


# --------------------------------------------------------------------------- P_act

EXAMPLE = np.array([[-5, -5, -3],
                    [-10, -5, -5],
                    [-10, -10, -5]], float)  # docs/model.md §4.2 worked example, rows top to bottom


@pytest.mark.parametrize("outside", ["edge", "zero"])
def test_worked_example_p_act(outside):
    # the centre of a 3x3 P-table: its Pnet is the table itself
    assert p_act_at(EXAMPLE, 2, 2, outside) == (12.0, -12.0)  # up and right
    # the same block inside a larger, otherwise empty P-table
    big = np.zeros((5, 5))
    big[1:4, 1:4] = EXAMPLE
    assert p_act_at(big, 3, 3, outside) == (12.0, -12.0)
    assert np.hypot(12.0, -12.0) == pytest.approx(16.97056274847714)


def test_p_act_points_away_from_a_single_obstacle():
    phi = field_of(["S....",
                    ".....",
                    "..#..",
                    ".....",
                    "....G"])
    # left of it: columns x=1 (-3 -3 -3) and x=3 (-5 -10 -5): x = -20 - (-9)
    assert p_act_at(phi, 2, 3) == (-11.0, 0.0)  # pushed left (-x)
    assert p_act_at(phi, 3, 4) == (0.0, 11.0)  # below it: pushed down (+y)
    # up-right of it: columns x=3 (-3 -5 -10), x=5 (-3 -3 -3); rows y=1 (-3 -3 -3),
    # y=3 (-10 -5 -3)
    assert p_act_at(phi, 4, 2) == (9.0, -9.0)  # pushed up-right


def test_edge_vs_zero_padding():
    # potential along the top edge: edge padding gives no component into the wall
    ptable = np.array([[-5, -5, -5],
                       [-5, -5, -5],
                       [0, 0, 0]], float)
    assert p_act_at(ptable, 2, 1, "edge") == (0.0, 0.0)
    assert p_act_at(ptable, 2, 1, "zero") == (0.0, -15.0)  # zero: pushed up, into the wall
    # a uniform P-table: edge padding is flat everywhere, zero pushes out at every border
    flat = np.full((3, 3), -5.0)
    pa_e = pab.p_act(flat.reshape(1, -1), 3, 3, "edge")[0]
    pa_z = pab.p_act(flat.reshape(1, -1), 3, 3, "zero")[0]
    np.testing.assert_array_equal(pa_e, 0.0)
    assert tuple(pa_z[0]) == (-10.0, -10.0)  # corner (1,1): into both walls
    assert tuple(pa_z[4]) == (0.0, 0.0)  # the centre has no outside neighbour


# --------------------------------------------------------------------------- Φ, merging

def test_field_of_one_cluster():
    phi = field_of(["#.....S",
                    "......G"])
    np.testing.assert_array_equal(phi, [[-10, -5, -3, 0, 0, 0, 0],
                                        [-5, -5, -3, 0, 0, 0, 0]])


def test_merge_two_clusters():
    phi = field_of(["S....",
                    "#.#..",
                    ".....",
                    "....G"])
    assert phi[1, 1] == -7.5  # (2,2): -5 and -5 -> 0.75 * -10
    assert phi[0, 1] == -7.5 and phi[2, 1] == -7.5
    assert phi[3, 1] == pytest.approx(-4.5)  # (2,4): -3 and -3 -> 0.75 * -6
    assert phi[1, 4] == -3.0  # (5,2): only the right cluster's field (d=2): kept as is
    assert phi[1, 0] == -10.0 and phi[1, 2] == -10.0  # obstacles: exactly -10, not 0.75*-13
    assert phi[3, 4] == -3.0  # (5,4): d=2 from the right cluster, beyond the left one


def test_merge_never_below_the_obstacle_value():
    rows = ["#.#..",
            "....S",
            ".#..G"]
    with pytest.warns(UserWarning, match="clipped"):
        w = thesis_world(parse_map(rows))
    phi = w.phi.reshape(3, 5)
    assert w.phi_clipped
    assert phi[1, 1] == -10.0  # (2,2): three -5 fields, 0.75 * -15 = -11.25 -> clipped
    assert phi.min() == -10.0
    assert phi[1, 2] == pytest.approx(0.75 * (-5 - 5 - 3))  # (3,2): -9.75, not clipped


POSTS = ["#.#.#",
         "S...G"]  # three one-cell clusters, one free cell apart


def test_field_of_posts():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        phi = field_of(POSTS)
    # (2,1): -5, -5 (and d=3 beyond) -> -7.5; (1,2): -5, -3 -> -6; (3,2): -3, -5, -3 -> -8.25
    np.testing.assert_array_equal(phi, [[-10, -7.5, -10, -7.5, -10],
                                        [-6, -7.5, -8.25, -7.5, -6]])


def test_no_clip_warning_when_only_obstacle_cells_would_cross():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a UserWarning fails the test
        w = thesis_world(parse_map(POSTS))
    assert not w.phi_clipped


def test_merge_factor_one_and_custom_table_clip():
    rows = ["S....",
            "#.#..",
            "....G"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # -10 - 3 on an obstacle cell is no clip: it is -10
        phi = field_of(rows, merge=1.0)
    assert phi[1, 1] == -10.0  # -5 + -5: exactly the floor
    assert phi[2, 1] == -10.0 and phi[0, 3] == -5.0  # (2,3): -5 + -5; (4,1): one field
    with pytest.warns(UserWarning):
        assert field_of(rows, {0: -10.0, 1: -6.0}, merge=1.0)[1, 1] == -10.0  # -12 clipped


def test_no_warning_when_nothing_is_clipped():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        field_of(["S....", "#.#..", "....G"])


def test_doubling_table():
    table = {int(k): float(v)
             for k, v in OmegaConf.load(ROOT / "conf/potential/doubling.yaml").table.items()}
    assert table == {0: -10.0, 1: -5.0, 2: -2.5, 3: -1.25}
    rows = ["#.....#",
            "S.....G"]
    np.testing.assert_array_equal(field_of(rows, table),
                                  [[-10, -5, -2.5, -1.875, -2.5, -5, -10],
                                   [-5, -5, -2.5, -1.875, -2.5, -5, -5]])
    np.testing.assert_array_equal(field_of(rows, THESIS),
                                  [[-10, -5, -3, 0, -3, -5, -10],
                                   [-5, -5, -3, 0, -3, -5, -5]])
    single = field_of(["#........S", "........G."], table)
    np.testing.assert_array_equal(single[0], [-10, -5, -2.5, -1.25, 0, 0, 0, 0, 0, 0])


# --------------------------------------------------------------------------- potential action

@pytest.mark.parametrize("pa, vstar", [
    ((15.0, 0.0), (2, 0)),  # 1.5 rounds away from zero
    ((-15.0, 0.0), (-2, 0)),
    ((-12.0, 12.0), (-1, 1)),
    ((12.0, -12.0), (1, -1)),
    ((5.0, -5.0), (1, -1)),  # 0.5
    ((4.9, -4.9), (0, 0)),
    ((25.0, 0.0), (3, 0)),  # 2.5
    ((4.0, 17.0), (0, 2)),
    ((60.0, -45.0), (3, -3)),  # clipped to vmax
    ((0.0, 0.0), (0, 0)),
])
def test_desired_velocity(pa, vstar):
    assert tuple(pab.desired_velocity(np.array([pa]), 3)[0]) == vstar


def test_desired_velocity_scales_with_vmax():
    assert tuple(pab.desired_velocity(np.array([[15.0, -30.0]]), 5)[0]) == (3, -5)  # 2.5, -5


def test_potential_action_table():
    kin = kinematics(3)
    t = pab.potential_action_table(kin)
    vi = lambda vx, vy: int(kin.vel_index(vx, vy))  # noqa: E731
    assert t[vi(2, 0), vi(0, 0)] == 7  # dv = (1, 0)
    assert t[vi(-1, 1), vi(1, 1)] == 1  # dv = clip((-2, 0)) = (-1, 0)
    assert t[vi(3, -3), vi(3, -3)] == 4  # already there: dv = 0
    assert t[vi(-3, 3), vi(3, -3)] == 2  # dv = (-1, 1)
    dv = kin.action_dv[t]  # (K*, K, 2)
    np.testing.assert_array_equal(dv, np.clip(kin.vel[:, None] - kin.vel[None], -1, 1))


# --------------------------------------------------------------------------- the P-table

def known_cells(b, w, agent=0):
    known = pot.unpack_known(b.known[[agent]], len(w.obs_pos))[0]
    return {w.grid.xy(int(p)) for p in w.obs_pos[known]}


def hand_field(cells, width, height, table=THESIS):
    """The field of one cluster's known cells by its definition (single field, no merge)."""
    lut = [table[d] for d in range(len(table))]
    out = np.zeros((height, width))
    for y in range(1, height + 1):
        for x in range(1, width + 1):
            d = min(max(abs(x - cx), abs(y - cy)) for cx, cy in cells)
            out[y - 1, x - 1] = lut[d] if d < len(lut) else 0.0
    return out


def walk(w, b, moves, agent=0):
    """Sense at the start, then after each move; returns the states visited."""
    ids = np.array([agent])
    s = w.start_state
    b.sense(ids, w.sense_at[[s % w.n_pos]])
    states = [w.decode(s)]
    for a in moves:
        sa = s * 9 + a
        b.sense(ids, w.sense[[sa]])
        s = int(w.next_state[sa])
        states.append(w.decode(s))
    return states


def test_belief_starts_empty(world):
    w = world(1)
    b = Belief(w, 3, **belief_kwargs())
    assert not b.known.any()
    np.testing.assert_array_equal(b.ptable, 0.0)
    np.testing.assert_array_equal(b.pnorm, 0.0)


def test_belief_after_a_walk_on_setup_1(world):
    w = world(1)
    b = Belief(w, 2, **belief_kwargs())
    # S (1,11) -> (2,10) -> (3,9),(3,8) -> (3,7) then hits (3,6)
    states = walk(w, b, [6, 3])  # dv (1,-1) -> v' (1,-1); dv (0,-1) -> v' (1,-2)
    assert states == [(1, 11, 0, 0), (2, 10, 1, -1), (3, 8, 1, -2)]
    assert known_cells(b, w) == set()  # nothing within one cell of the way so far
    np.testing.assert_array_equal(b.ptable, 0.0)

    # a new episode from S, the same two moves, then dv (-1,0): v' (0,-2) goes to (3,7),
    # then into the obstacle (3,6): stops on (3,7)
    assert walk(w, b, [6, 3, 1])[-1] == (3, 7, 0, 0)
    assert known_cells(b, w) == {(3, 6), (4, 6)}  # the 3x3 around (3,7)
    expected = hand_field({(3, 6), (4, 6)}, 11, 11)
    np.testing.assert_array_equal(b.ptable[0].reshape(11, 11), expected)
    assert b.ptable[0, w.grid.pos(3, 5)] == -5.0  # an undiscovered obstacle is not -10
    assert b.ptable[0, w.grid.pos(6, 4)] == -3.0
    # the other agent sensed nothing
    np.testing.assert_array_equal(b.ptable[1], 0.0)
    # P_act at (3,7): Pnet rows [-5 -10 -10], [-5 -5 -5], [-3 -3 -3] -> (-5, 16)
    p = w.grid.pos(3, 7)
    assert b.pnorm[0, p] == pytest.approx(np.sqrt(25 + 256))
    assert tuple(w.kin.vel[b.pstar[0, p]]) == (-1, 2)  # round(-0.5) = -1, round(1.6) = 2


def test_belief_cluster_labels_are_the_maps(world):
    # setup 2: the top wall (1..8, 4) is one cluster; discover its two ends only
    w = world(2)
    b = Belief(w, 1, **belief_kwargs())
    ids = np.array([0])
    b.sense(ids, w.sense_at[[w.grid.pos(2, 3)]])  # sees (1..3, 4)
    b.sense(ids, w.sense_at[[w.grid.pos(7, 3)]])  # sees (6..8, 4)
    assert known_cells(b, w) == {(1, 4), (2, 4), (3, 4), (6, 4), (7, 4), (8, 4)}
    # (4,3) is at distance 1 from (3,4) and 2 from (6,4): one cluster -> min distance, -5;
    # two clusters would merge to 0.75 * (-5 - 3) = -6
    assert b.ptable[0, w.grid.pos(4, 3)] == -5.0
    assert b.ptable[0, w.grid.pos(4, 4)] == -5.0  # the undiscovered wall cell in between
    np.testing.assert_array_equal(
        b.ptable[0].reshape(11, 11),
        hand_field({(1, 4), (2, 4), (3, 4), (6, 4), (7, 4), (8, 4)}, 11, 11))


def test_belief_sensing_is_idempotent(world):
    w = world(1)
    b = Belief(w, 1, **belief_kwargs())
    bits = w.sense_at[[w.grid.pos(5, 5)]]
    b.sense(np.array([0]), bits)
    before = b.ptable.copy()
    b.sense(np.array([0]), bits)
    np.testing.assert_array_equal(b.ptable, before)
    assert known_cells(b, w) == {(4, 6), (4, 5), (6, 4)}


def test_belief_converges_to_phi(world):
    w = world(1)
    b = Belief(w, 1, **belief_kwargs())
    for p in range(w.n_pos):  # sense from every cell
        b.sense(np.array([0]), w.sense_at[[p]])
    np.testing.assert_array_equal(b.ptable[0], w.phi)


@pytest.mark.parametrize("setup", [1, 2, 3])
def test_belief_full_prior_is_phi(world, setup):
    w = world(setup)
    b = Belief(w, 2, **belief_kwargs(prior="full"))
    np.testing.assert_array_equal(b.ptable, np.stack([w.phi, w.phi]))
    gold = np.array(golden_field(setup)["p_act_full_map"]).reshape(-1, 2)
    np.testing.assert_allclose(b.pnorm[0], np.hypot(gold[:, 0], gold[:, 1]), rtol=1e-14)
    vstar = w.kin.vel[b.pstar[0]]
    np.testing.assert_array_equal(vstar, pab.desired_velocity(gold, 3))
