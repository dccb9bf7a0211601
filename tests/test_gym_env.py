"""The Gymnasium env (apfcli/gym_env.py): API check, same moves as World's tables and the
golden transitions, rendering."""
from __future__ import annotations

import csv
import functools
import gzip
import sys
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from conftest import DATA, load_world, setup_rows  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

import apfcli.gym  # noqa: E402,F401  (registers apf/Grid-v0)
import apfcli.gym.env as ge  # noqa: E402
from apfcli.config import ConfigError  # noqa: E402

GAMMA = 0.9  # the golden rewards use gamma = 0.9


@functools.lru_cache(maxsize=None)
def golden_table(setup: int) -> dict[tuple[int, ...], tuple]:
    """(x, y, vx, vy, a) -> (x2, y2, vx2, vy2, reward, collision) from the golden CSV."""
    out = {}
    with gzip.open(DATA / f"transitions_setup{setup}.csv.gz", "rt", newline="") as f:
        for r in csv.DictReader(f):
            key = tuple(int(r[k]) for k in ("x", "y", "vx", "vy", "a"))
            out[key] = (int(r["x2"]), int(r["y2"]), int(r["vx2"]), int(r["vy2"]),
                        float(r["reward"]), r["collision"] or "none")
    return out


def env_of(setup: int, **kw) -> ge.ApfGridEnv:
    """An env on the cached test world of a fixed setup (no Hydra compose: fast)."""
    return ge.ApfGridEnv(world=load_world(setup), **kw)


def test_import_apfcli_does_not_need_gymnasium():
    import subprocess

    code = ("import sys; sys.modules['gymnasium'] = None; import apfcli; "
            "from apfcli import train; print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


@pytest.mark.parametrize("render_mode", [None, "ansi", "rgb_array"])
def test_check_env_passes_without_warnings(render_mode):
    # through gym.make, so the env has a spec and check_env also tries the other render modes
    env = gym.make(ge.ENV_ID, world=load_world(3), render_mode=render_mode).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # check_env reports problems as warnings too
        check_env(env)


def test_make_by_id_and_by_module_path():
    env = gym.make(ge.ENV_ID, setup="2", max_steps=7)
    assert isinstance(env.unwrapped, ge.ApfGridEnv)
    obs, info = env.reset(seed=1)
    w = env.unwrapped.world
    assert tuple(w.grid.rows) == setup_rows(2)
    x, y = w.grid.start
    assert obs.tolist() == [0, 0, x, y]
    # the module:id form imports apfcli.gym_env by itself
    env2 = gym.make("apfcli.gym:apf/Grid-v0", setup="1")
    assert env2.unwrapped.world.grid.rows == setup_rows(1)
    # registered from the same World as apf builds (potential, reward tables from conf/)
    ref = load_world(2)
    np.testing.assert_array_equal(w.next_state, ref.next_state)
    np.testing.assert_array_equal(w.reward(GAMMA), ref.reward(GAMMA))


def test_spaces():
    env = env_of(1)
    assert env.action_space == gym.spaces.Discrete(9)
    sp = env.observation_space
    assert isinstance(sp, gym.spaces.MultiDiscrete)
    assert sp.start.tolist() == [-3, -3, 1, 1]
    assert (sp.start + sp.nvec - 1).tolist() == [3, 3, 11, 11]


@pytest.mark.parametrize("setup", [1, 2, 3])
def test_random_agent_matches_world_tables_and_golden(setup):
    env = env_of(setup, max_steps=50)
    w = env.world
    reward = w.reward(GAMMA)
    gold = golden_table(setup)
    rng = np.random.default_rng(setup)
    steps = goals = collisions = 0
    for ep in range(6):
        obs, _ = env.reset(seed=ep)
        for t in range(50):
            a = int(rng.integers(9))
            vx, vy, x, y = obs.tolist()
            s = w.state(x, y, vx, vy)
            sa = s * 9 + a
            obs, r, term, trunc, info = env.step(a)
            steps += 1
            assert env.observation_space.contains(obs)
            # World's tables for the decoded state
            x2, y2, vx2, vy2 = w.decode(w.next_state[sa])
            assert obs.tolist() == [vx2, vy2, x2, y2]
            assert r == reward[sa]
            assert term == bool(w.goal[sa])
            assert info["n"] == w.n_steps[sa] and info["speed"] == w.speed[sa]
            assert info["overshoot"] == bool(w.overshoot[sa])
            assert info["potential"] == w.phi[w.grid.pos(x2, y2)]
            # the independent golden transitions
            gx2, gy2, gvx2, gvy2, gr, gcoll = gold[(x, y, vx, vy, a)]
            assert obs.tolist() == [gvx2, gvy2, gx2, gy2]
            assert r == pytest.approx(gr, abs=1e-6)
            assert info["collision"] == {"none": "none", "obs": "obstacle", "wall": "wall"}[gcoll]
            collisions += info["collision"] != "none"
            if term or trunc:
                assert trunc == (not term and t == 49)
                goals += term
                break
    assert steps > 100 and collisions > 0


def test_truncated_at_max_steps_and_terminated_on_goal():
    env = env_of(1, max_steps=3)
    env.reset(seed=0)
    out = [env.step(4) for _ in range(3)]  # stand still on S
    assert [o[3] for o in out] == [False, False, True] and not any(o[2] for o in out)
    # start next to G, move onto it and stop there
    w = env.world
    gx, gy = w.grid.goal
    env.reset(options={"x": gx - 1, "y": gy, "vx": 0, "vy": 0})
    obs, r, term, trunc, info = env.step(3 * 2 + 1)  # dvx=+1, dvy=0
    assert term and not trunc and info["goal"] and obs.tolist()[2:] == [gx, gy]
    assert r == pytest.approx(500.0 - 10.0)


def test_render_outputs():
    env = env_of(1, render_mode="ansi")
    env.reset(seed=0)
    env.step(6)  # up-right
    text = env.render()
    assert isinstance(text, str)
    lines = text.splitlines()
    assert len(lines) == 12 and all(len(r) == 11 for r in lines[:11])
    assert sum(r.count("A") for r in lines[:11]) == 1 and lines[9][1] == "A"
    env = env_of(2, render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert isinstance(img, np.ndarray) and img.dtype == np.uint8
    assert img.shape == (11 * ge.CELL_PX, 11 * ge.CELL_PX, 3)
    x, y = env.world.grid.start  # the agent's red disc sits in the start cell
    c = ge.CELL_PX
    centre = img[(y - 1) * c + c // 2, (x - 1) * c + c // 2]
    assert centre.tolist() == ge._AGENT.tolist()
    assert env_of(1).render() is None


def test_map_rows_and_file(tmp_path):
    rows = ["S....", ".##..", "....G"]
    env = ge.ApfGridEnv(rows)
    assert env.world.grid.rows == tuple(rows)
    assert env.observation_space.nvec.tolist() == [7, 7, 5, 3]
    p = tmp_path / "m.txt"
    p.write_text("\n".join(rows) + "\n")
    env = gym.make(ge.ENV_ID, setup=str(p), goal_condition="stop")
    assert env.unwrapped.world.grid.rows == tuple(rows)
    with pytest.raises(ConfigError, match="nope.txt"):
        ge.ApfGridEnv(str(tmp_path / "nope.txt"))


def test_env_inside_another_hydra_app(tmp_path):
    """A user's @hydra.main training script that makes apf envs: apf composes its own
    config, and the user's Hydra state is left as it was."""
    from hydra import compose, initialize_config_dir

    (tmp_path / "config.yaml").write_text("lr: 0.1\n")
    with initialize_config_dir(config_dir=str(tmp_path), version_base="1.3"):
        env = gym.make(ge.ENV_ID, setup="2")
        assert env.unwrapped.world.grid.rows == setup_rows(2)
        assert compose(config_name="config").lr == 0.1
