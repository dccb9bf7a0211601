"""The world of docs/model.md §1–§3: golden transitions, hand-computed dynamics, map validation."""
from __future__ import annotations

import csv
import functools
import gzip

import numpy as np
import pytest
from conftest import DATA, load_world
from defaults import thesis_world

from apfcli.run.config import ConfigError
from apfcli.world import NO_COLLISION, OBSTACLE, WALL, kinematics, parse_map
from apfcli.world.kinematics import round_half_away

GAMMA = 0.9  # the golden rewards use gamma = 0.9


def action(dvx: int, dvy: int) -> int:
    """a = 3(dvx+1) + (dvy+1), docs/model.md §2 / Fig. 7.3."""
    return 3 * (dvx + 1) + (dvy + 1)


def small(rows, **kw):
    return thesis_world(parse_map(rows), **kw)


def move(w, x, y, vx, vy, a):
    """Everything the world tabulates for one (state, action)."""
    sa = w.state(x, y, vx, vy) * 9 + a
    return dict(sa=sa, next=w.decode(w.next_state[sa]), n=int(w.n_steps[sa]),
                collision=int(w.collision[sa]), speed=float(w.speed[sa]),
                goal=bool(w.goal[sa]), overshoot=bool(w.overshoot[sa]),
                path=w.path(w.state(x, y, vx, vy), a))


# --------------------------------------------------------------------------- golden

@functools.cache
def golden(setup: int):
    """(golden columns, the world's values for the same (state, action) rows)."""
    with gzip.open(DATA / f"transitions_setup{setup}.csv.gz", "rt", newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        raw = np.array(list(reader), dtype=str)
    col = {h: raw[:, i] for i, h in enumerate(header)}
    ints = ("x", "y", "vx", "vy", "a", "dvx", "dvy", "x2", "y2", "vx2", "vy2", "n",
            "goal", "overshoot")
    g = {k: col[k].astype(np.int64) for k in ints}
    g["speed"] = col["speed"].astype(float)
    g["reward"] = col["reward"].astype(float)
    coll = col["collision"]
    assert set(np.unique(coll)) <= {"", "obs", "wall"}
    g["collision"] = np.select([coll == "obs", coll == "wall"], [OBSTACLE, WALL], NO_COLLISION)

    w = load_world(setup)
    W = w.grid.width
    s = w.kin.vel_index(g["vx"], g["vy"]) * w.n_pos + (g["y"] - 1) * W + (g["x"] - 1)
    sa = s * 9 + g["a"]
    k2, p2 = np.divmod(w.next_state[sa], w.n_pos)
    mine = {
        "sa": sa,
        "dv": w.kin.action_dv[g["a"]],
        "x2": p2 % W + 1, "y2": p2 // W + 1,
        "vx2": w.kin.vel[k2, 0], "vy2": w.kin.vel[k2, 1],
        "n": w.n_steps[sa], "collision": w.collision[sa].astype(np.int64),
        "speed": w.speed[sa], "goal": w.goal[sa].astype(np.int64),
        "overshoot": w.overshoot[sa].astype(np.int64), "reward": w.reward(GAMMA)[sa],
    }
    return g, mine


@pytest.mark.parametrize("setup", [1, 2, 3])
def test_golden_rows_cover_every_free_state_action_once(setup):
    g, mine = golden(setup)
    w = load_world(setup)
    n_free = int((~w.grid.obstacle).sum())
    assert len(g["x"]) == n_free * 49 * 9  # free cells x 7x7 velocities x 9 actions
    assert len(np.unique(mine["sa"])) == len(g["x"])
    free = ~w.grid.obstacle[g["y"] - 1, g["x"] - 1]
    assert free.all()
    # the golden action indexing is docs/model.md §2's
    np.testing.assert_array_equal(mine["dv"], np.stack([g["dvx"], g["dvy"]], 1))
    np.testing.assert_array_equal(g["a"], 3 * (g["dvx"] + 1) + (g["dvy"] + 1))


@pytest.mark.parametrize("column", ["x2", "y2", "vx2", "vy2", "n", "collision", "goal",
                                    "overshoot", "speed", "reward"])
@pytest.mark.parametrize("setup", [1, 2, 3])
def test_golden_transitions(setup, column):
    g, mine = golden(setup)
    if column in ("speed", "reward"):  # golden floats are printed to ~12 digits
        bad = ~np.isclose(mine[column], g[column], rtol=0, atol=1e-9)
    else:
        bad = mine[column] != g[column]
    rows = np.flatnonzero(bad)
    detail = [(int(g["x"][i]), int(g["y"][i]), int(g["vx"][i]), int(g["vy"][i]), int(g["a"][i]),
               g[column][i], mine[column][i]) for i in rows[:5]]
    assert not len(rows), f"{len(rows)} rows differ; (x, y, vx, vy, a, golden, world): {detail}"


def test_golden_row_counts():
    # sanity of the copy in tests/data: the known sizes of the three golden files
    assert [len(golden(s)[0]["x"]) for s in (1, 2, 3)] == [113 * 441, 105 * 441, 109 * 441]


# --------------------------------------------------------------------------- hand-computed

# 7x7: S (1,1), one obstacle (6,3), G (3,7)
MAP = ["S......",
       ".......",
       ".....#.",
       ".......",
       ".......",
       ".......",
       "..G...."]


@pytest.fixture(scope="module")
def hw():
    return small(MAP)


def test_state_indexing_roundtrip(hw):
    s = hw.state(4, 5, -2, 3)
    assert s == ((-2 + 3) * 7 + (3 + 3)) * 49 + (5 - 1) * 7 + (4 - 1)
    assert hw.decode(s) == (4, 5, -2, 3)
    assert hw.start_state == hw.state(1, 1, 0, 0)


def test_diagonal_three_cell_move(hw):
    m = move(hw, 1, 1, 2, 2, action(1, 1))  # v' = (3, 3)
    k = int(hw.kin.vel_index(2, 2))
    np.testing.assert_array_equal(hw.kin.offset[k, action(1, 1)], [[1, 1], [2, 2], [3, 3]])
    assert m["path"] == [(2, 2), (3, 3), (4, 4)]
    assert m["next"] == (4, 4, 3, 3)
    assert (m["n"], m["collision"], m["speed"], m["goal"], m["overshoot"]) == \
        (3, NO_COLLISION, 0.0, False, False)
    # (4,4) is at distance 2 from the obstacle: Φ = -3, outside the [-5, -3) band, not
    # "at obs-1": travel only
    assert hw.phi[hw.grid.pos(4, 4)] == -3.0
    assert hw.reward(GAMMA)[m["sa"]] == pytest.approx(-10 - 10 * 0.9 - 10 * 0.81, abs=1e-12)
    # same v' from v = (3, 3) with dv = 0
    assert move(hw, 1, 1, 3, 3, action(0, 0))["next"] == (4, 4, 3, 3)


def test_wall_collision(hw):
    m = move(hw, 2, 1, -2, 0, action(-1, 0))  # v' = (-3, 0): (1,1) then outside
    assert m["path"] == [(1, 1)]
    assert m["next"] == (1, 1, 0, 0)  # last free cell, velocity reset
    assert m["collision"] == WALL
    assert m["speed"] == 3.0
    assert m["n"] == 3  # the planned sub-steps, not the ones travelled
    assert not m["goal"] and not m["overshoot"]
    assert hw.reward(GAMMA)[m["sa"]] == pytest.approx(-50 - 27.1, abs=1e-12)
    assert hw.discount(GAMMA)[m["sa"]] == pytest.approx(0.9 ** 3)


def test_wall_collision_speed_is_norm_of_new_velocity(hw):
    # v' = (-3, -1) from (2,2): sub-step 1 (1,2) [round(-1/3) = 0], sub-step 2 (0,1) outside
    m = move(hw, 2, 2, -2, -1, action(-1, 0))
    assert m["path"] == [(1, 2)]
    assert m["next"] == (1, 2, 0, 0)
    assert m["collision"] == WALL
    assert m["speed"] == pytest.approx(np.sqrt(10.0), abs=1e-12)
    assert m["n"] == 3


def test_obstacle_collision(hw):
    m = move(hw, 3, 3, 2, 0, action(1, 0))  # v' = (3, 0): (4,3), (5,3), (6,3) = obstacle
    assert m["path"] == [(4, 3), (5, 3)]
    assert m["next"] == (5, 3, 0, 0)
    assert m["collision"] == OBSTACLE
    assert m["speed"] == 3.0
    assert m["n"] == 3
    # -50 hit, -50 for ending beside the obstacle, travel of 3 cells
    assert hw.reward(GAMMA)[m["sa"]] == pytest.approx(-50 - 50 - 27.1, abs=1e-12)
    # the obstacle was seen from (5,3) during the move
    assert int(hw.sense[m["sa"]][0]) == 1
    assert int(hw.sense[move(hw, 1, 1, 0, 0, action(1, 0))["sa"]][0]) == 0


def test_obstacle_collision_on_first_substep(hw):
    m = move(hw, 5, 4, 1, 0, action(0, -1))  # v' = (1, -1): (6,3) = obstacle at once
    assert m["path"] == []
    assert m["next"] == (5, 4, 0, 0)
    assert m["collision"] == OBSTACLE
    assert m["speed"] == pytest.approx(np.sqrt(2.0), abs=1e-12)
    assert m["n"] == 1


def test_overshoot(hw):
    m = move(hw, 1, 7, 2, 0, action(1, 0))  # v' = (3, 0): (2,7), G = (3,7), (4,7)
    assert m["path"] == [(2, 7), (3, 7), (4, 7)]
    assert m["next"] == (4, 7, 3, 0)
    assert m["overshoot"] and not m["goal"]
    assert m["collision"] == NO_COLLISION
    assert hw.reward(GAMMA)[m["sa"]] == pytest.approx(-27.1, abs=1e-12)  # not rewarded


def test_goal_no_overshoot_condition(hw):
    m = move(hw, 1, 7, 1, 0, action(1, 0))  # v' = (2, 0): ends on G
    assert m["next"] == (3, 7, 2, 0)
    assert m["goal"] and not m["overshoot"]
    assert hw.reward(GAMMA)[m["sa"]] == pytest.approx(500 - 10 - 9, abs=1e-12)
    still = move(hw, 3, 7, 0, 0, action(0, 0))
    assert still["goal"] and still["n"] == 0
    assert hw.reward(GAMMA)[still["sa"]] == pytest.approx(490.0, abs=1e-12)


def test_goal_stop_condition():
    w = small(MAP, goal_condition="stop")
    arrive = move(w, 1, 7, 1, 0, action(1, 0))  # on G with v' = (2, 0)
    assert arrive["next"] == (3, 7, 2, 0)
    assert not arrive["goal"] and not arrive["overshoot"]
    assert w.reward(GAMMA)[arrive["sa"]] == pytest.approx(-19.0, abs=1e-12)  # no +500
    still = move(w, 3, 7, 0, 0, action(0, 0))  # standing still on G
    assert still["goal"] and still["next"] == (3, 7, 0, 0)
    assert w.reward(GAMMA)[still["sa"]] == pytest.approx(490.0, abs=1e-12)
    brake = move(w, 3, 7, 1, 0, action(-1, 0))  # on G with v = (1,0), brakes to v' = (0,0)
    assert brake["goal"] and brake["n"] == 0
    slow = move(w, 3, 7, 1, 0, action(0, 0))  # v' = (1, 0): leaves G
    assert not slow["goal"] and slow["next"] == (4, 7, 1, 0)
    # passing over G still is an overshoot
    assert move(w, 1, 7, 2, 0, action(1, 0))["overshoot"]


def test_travel_reward():
    w = small(MAP)
    np.testing.assert_allclose(w.travel(0.9), [-10, -10, -10 - 9, -10 - 9 - 8.1], rtol=0,
                               atol=1e-12)
    np.testing.assert_allclose(w.travel(0.5), [-10, -10, -15, -17.5], rtol=0, atol=0)
    diag = move(w, 1, 1, 2, 2, action(1, 1))["sa"]
    for g in (0.9, 0.5, 0.3):
        assert w.reward(g)[diag] == pytest.approx(-10 - 10 * g - 10 * g * g, abs=1e-12)
    still = move(w, 1, 1, 0, 0, action(0, 0))
    assert still["n"] == 0 and still["next"] == (1, 1, 0, 0)
    assert w.reward(0.9)[still["sa"]] == -10.0
    assert w.reward(0.5)[still["sa"]] == -10.0
    one = move(w, 1, 1, 0, 0, action(1, 0))["sa"]
    assert w.reward(0.5)[one] == -10.0


def test_position_reward_bands():
    w = small(["S....",
               "#.#..",
               ".....",
               "....G"])
    still = lambda x, y: w.reward(GAMMA)[move(w, x, y, 0, 0, action(0, 0))["sa"]]  # noqa: E731
    assert w.phi[w.grid.pos(2, 4)] == pytest.approx(-4.5)  # merged, not beside an obstacle
    assert still(2, 4) == pytest.approx(-10 - 10)  # band [-5, -3): -10
    assert still(5, 2) == -10.0  # Φ = -3: no band
    assert still(4, 2) == -10.0 - 50  # beside (3,2): "at obs-1", whatever Φ
    assert still(2, 2) == -10.0 - 50  # Φ = -7.5 but beside obstacles: -50, not the -20 band
    assert still(5, 4) == -10.0 + 500  # the goal instead of any position reward
    w2 = small(["S....", "#.#..", ".....", "....G"],
               reward={"bands": [{"lower": -5.0, "upper": -4.0, "reward": -7.0}]})
    assert w2.reward(GAMMA)[move(w2, 2, 4, 0, 0, action(0, 0))["sa"]] == -17.0


def test_round_half_away_from_zero():
    num = np.array([1, -1, 3, -3, 2, -2, 4, 1])
    den = np.array([2, 2, 2, 2, 3, 3, 3, 3])
    np.testing.assert_array_equal(round_half_away(num, den), [1, -1, 2, -2, 1, -1, 1, 0])


def test_substep_rounding(hw):
    k = kinematics(3)
    off = lambda vx, vy, a: k.offset[int(k.vel_index(vx, vy)), a, :int(k.n[int(k.vel_index(vx, vy)), a])]  # noqa: E731
    # v' = (1, 2): sub-step 1 = (round(0.5), round(1)) = (1, 1), halves away from zero
    np.testing.assert_array_equal(off(0, 1, action(1, 1)), [[1, 1], [1, 2]])
    # v' = (-1, 2): round(-0.5) = -1
    np.testing.assert_array_equal(off(0, 1, action(-1, 1)), [[-1, 1], [-1, 2]])
    # v' = (2, 3): (round(2/3), 1), (round(4/3), 2), (2, 3)
    np.testing.assert_array_equal(off(1, 2, action(1, 1)), [[1, 1], [1, 2], [2, 3]])
    # v' = (1, 3): (round(1/3), 1), (round(2/3), 2), (1, 3)
    np.testing.assert_array_equal(off(0, 2, action(1, 1)), [[0, 1], [1, 2], [1, 3]])
    m = move(hw, 1, 1, 0, 1, action(1, 1))
    assert m["path"] == [(2, 2), (2, 3)] and m["next"] == (2, 3, 1, 2) and m["n"] == 2
    m = move(hw, 3, 1, 0, 1, action(-1, 1))
    assert m["path"] == [(2, 2), (2, 3)] and m["next"] == (2, 3, -1, 2)


def test_velocity_is_clipped_to_vmax(hw):
    m = move(hw, 1, 1, 3, 0, action(1, 1))  # v + dv = (4, 1) -> v' = (3, 1)
    assert m["next"] == (4, 2, 3, 1) and m["n"] == 3


def test_diagonal_substep_does_not_check_cut_cells():
    w = small(["S#.",
               "#..",
               "..G"])
    assert w.grid.n_clusters == 1  # diagonal neighbours are one 8-connected cluster
    m = move(w, 1, 1, 0, 0, action(1, 1))
    assert m["next"] == (2, 2, 1, 1) and m["collision"] == NO_COLLISION


def test_clusters_are_8_connected():
    g = parse_map(["S#...#",
                   "..#...",
                   "....#G"])
    # (2,1)-(3,2) diagonal: one cluster; (6,1) and (5,3) are apart from it and each other
    lab = g.labels
    assert g.n_clusters == 3
    assert lab[0, 1] == lab[1, 2] != lab[0, 5]
    assert len({lab[0, 1], lab[0, 5], lab[2, 4]}) == 3
    assert (lab[~g.obstacle] == -1).all()
    assert g.start == (1, 1) and g.goal == (6, 3)


# --------------------------------------------------------------------------- validation

@pytest.mark.parametrize("rows, message", [
    (["S...", "...", "...G"], "not rectangular"),
    (["....", "...G"], "exactly one S"),
    (["S..G", "...G"], r"exactly one G.*found 2"),
    (["S.x.", "...G"], "unknown character 'x'"),
    (["###..", "#S#..", "###.G"], "no path from S to G"),
    ([], "empty"),
    ([""], "empty"),
])
def test_map_validation(rows, message):
    with pytest.raises(ConfigError, match=message) as e:
        parse_map(rows)
    assert str(e.value).startswith("setup.map:")  # names the key


def test_map_validation_names_the_source():
    with pytest.raises(ConfigError, match=r"^setup\.path \(m\.txt\): .*exactly one S"):
        parse_map(["...G"], source="setup.path (m.txt)")
