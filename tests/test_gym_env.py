"""The Gymnasium env (apfcli/gym/env.py): API check in every obs mode, same moves as World's
tables and the golden transitions, validated resets, safe-RL info, registration, the world
cache, rendering."""
from __future__ import annotations

import csv
import functools
import gzip
import subprocess
import sys
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from conftest import DATA, load_world, setup_rows  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

import apfcli.gym  # noqa: E402,F401  (registers apf/Grid-v0)
import apfcli.gym.env as ge  # noqa: E402
from apfcli.run.config import ConfigError  # noqa: E402

GAMMA = 0.9  # the golden rewards use gamma = 0.9


@functools.cache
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


def test_import_apfcli_does_not_need_gymnasium_and_registers_once_it_comes():
    """One process: apfcli imports with Gymnasium blocked; unblocked, its hook (what
    `import apfcli` installs) registers the id at `import gymnasium` and leaves."""
    code = ("import sys; sys.modules['gymnasium'] = None; import apfcli; "
            "from apfcli import train; del sys.modules['gymnasium']; "
            "apfcli.gym_registration.install(); "
            "assert 'gymnasium' not in sys.modules, 'imported'; "
            "import gymnasium as gym; env = gym.make('apf/Grid-v0'); "
            "from apfcli import gym_registration as g; "
            "assert not any(isinstance(f, g._AwaitGymnasium) for f in sys.meta_path); "
            "print(type(env.unwrapped).__name__, gym.spec('apf/Grid-v0').vector_entry_point)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["ApfGridEnv", "apfcli.gym.vector:ApfGridVectorEnv"]
    # Gymnasium imported first (as in this process), then install(): registered at once
    from apfcli import gym_registration

    del gym.registry[ge.ENV_ID]
    gym_registration.install()
    assert gym.spec(ge.ENV_ID).entry_point == "apfcli.gym.env:ApfGridEnv"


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
    assert obs.tolist() == [3, 3, x - 1, y - 1]
    # the module:id form imports apfcli.gym by itself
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
    assert sp.start.tolist() == [0, 0, 0, 0]  # stock agents (SB3) need start 0
    assert sp.nvec.tolist() == [7, 7, 11, 11]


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
            vx, vy, x, y = (obs - [3, 3, -1, -1]).tolist()
            s = w.state(x, y, vx, vy)
            sa = s * 9 + a
            obs, r, term, trunc, info = env.step(a)
            steps += 1
            assert env.observation_space.contains(obs)
            # World's tables for the decoded state
            x2, y2, vx2, vy2 = w.decode(w.next_state[sa])
            assert obs.tolist() == [vx2 + 3, vy2 + 3, x2 - 1, y2 - 1]
            assert info["state"] == w.next_state[sa]
            assert r == reward[sa]
            assert term == bool(w.goal[sa])
            assert info["n"] == w.n_steps[sa] and info["speed"] == w.speed[sa]
            assert info["overshoot"] == bool(w.overshoot[sa])
            assert info["potential"] == w.phi[w.grid.pos(x2, y2)]
            # the independent golden transitions
            gx2, gy2, gvx2, gvy2, gr, gcoll = gold[(x, y, vx, vy, a)]
            assert (gvx2, gvy2, gx2, gy2) == (vx2, vy2, x2, y2)
            assert r == pytest.approx(gr, abs=1e-6)
            assert info["collision"] == {"none": "none", "obs": "obstacle", "wall": "wall"}[gcoll]
            assert info["cost"] == (1.0 if info["collision"] == "obstacle" else 0.0)
            assert info["discount"] == w.discount(GAMMA)[sa]
            assert np.array_equal(info["sense"], w.sense[sa])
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
    assert term and not trunc and info["goal"] and obs.tolist()[2:] == [gx - 1, gy - 1]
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
        # overrides compose apf's config (once: the world is cached with them)
        env = gym.make(ge.ENV_ID, setup="2", overrides={"potential": "doubling"})
        assert env.unwrapped.world.grid.rows == setup_rows(2)
        assert env.unwrapped.belief_kw["table"] == {0: -10.0, 1: -5.0, 2: -2.5, 3: -1.25}
        again = gym.make(ge.ENV_ID, setup="2", overrides={"potential": "doubling"})
        assert again.unwrapped.world is env.unwrapped.world
        assert compose(config_name="config").lr == 0.1


# --------------------------------------------------------------------------- obs modes

@pytest.mark.parametrize("obs_mode", ["index", "onehot", "image"])
def test_check_env_passes_in_every_obs_mode(obs_mode):
    env = gym.make(ge.ENV_ID, world=load_world(3), obs_mode=obs_mode).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)


def test_obs_modes_encode_the_same_state():
    w = load_world(1)
    envs = {m: env_of(1, obs_mode=m) for m in ("multidiscrete", "index", "onehot", "image")}
    rng = np.random.default_rng(0)
    obs = {m: e.reset(seed=0)[0] for m, e in envs.items()}
    flat = gym.wrappers.FlattenObservation(env_of(1, obs_mode="index"))
    flat.reset(seed=0)
    for _ in range(60):
        a = int(rng.integers(9))
        out = {m: e.step(a) for m, e in envs.items()}
        obs = {m: o[0] for m, o in out.items()}
        s = out["index"][4]["state"]
        x, y, vx, vy = w.decode(s)
        assert obs["index"] == s and isinstance(obs["index"], np.int64)
        assert obs["multidiscrete"].tolist() == [vx + 3, vy + 3, x - 1, y - 1]
        assert obs["onehot"].dtype == np.float32 and np.flatnonzero(obs["onehot"]).tolist() == [s]
        np.testing.assert_array_equal(obs["onehot"], flat.step(a)[0])  # = FlattenObservation
        img = obs["image"]
        assert img.shape == (6, 11, 11) and envs["image"].observation_space.contains(img)
        assert np.flatnonzero(img[2]).tolist() == [w.grid.pos(x, y)]  # the agent
        gx, gy = w.grid.goal
        assert np.flatnonzero(img[3]).tolist() == [w.grid.pos(gx, gy)]
        assert img[4, 0, 0] == np.float32(vx / 3) and img[5, 5, 5] == np.float32(vy / 3)
        if any(o[2] or o[3] for o in out.values()):
            obs = {m: e.reset()[0] for m, e in envs.items()}
            flat.reset()


def test_image_belief_is_the_agents_not_the_true_field():
    """The belief channels hold only what the agent sensed (docs/model.md §4.2), kept over
    resets without a seed and forgotten at a reset with one."""
    from apfcli.agent.belief import Belief

    env = env_of(1, obs_mode="image")
    w = env.world
    img, info = env.reset(seed=0)
    assert not img[0].any() and not img[1].any()  # S senses nothing on setup 1
    ref = Belief(w, 1, **env.belief_kw)
    ref.sense(np.zeros(1, np.int64), info["sense"][None])
    rng = np.random.default_rng(1)
    for _ in range(200):
        img, _, term, trunc, info = env.step(int(rng.integers(9)))
        ref.sense(np.zeros(1, np.int64), info["sense"][None])
        if term or trunc:
            img, info = env.reset()
    known = img[0].reshape(-1)
    assert 0 < known.sum() < w.grid.obstacle.sum() or known.sum() == w.grid.obstacle.sum()
    np.testing.assert_array_equal(img[1].reshape(-1), (ref.ptable[0] / 10).astype(np.float32))
    assert not np.array_equal(img[1].reshape(-1), (w.phi / 10).astype(np.float32)) \
        or known.sum() == w.grid.obstacle.sum()
    img, _ = env.reset(seed=0)
    assert not img[0].any() and not img[1].any()


def test_bad_constructor_arguments_are_one_clear_error():
    for kw, match in [({"obs_mode": "pixels"}, "obs_mode must be one of"),
                      ({"gamma": 1.5}, "gamma must be"), ({"max_steps": 0}, "max_steps must be"),
                      ({"goal_condition": "near"}, "goal_condition must be one of"),
                      ({"render_mode": "human"}, "render_mode must be")]:
        with pytest.raises(ValueError, match=match):
            ge.ApfGridEnv("1", **kw)
    with pytest.raises(ConfigError, match="'9' is neither a shipped setup"):
        ge.ApfGridEnv("9")
    with pytest.raises(ConfigError, match="^nope: unknown key"):  # the line apf prints
        ge.ApfGridEnv("1", overrides={"nope": 1})
    with pytest.raises(ValueError, match="action must be"):
        env_of(1).step(9)
    with pytest.raises(ValueError, match="action must be an integer"):
        env_of(1).step(1.5)


# --------------------------------------------------------------------------- resets

@pytest.mark.parametrize("options,match", [
    ({"x": 0, "y": 1}, r"options\['x'\] must be in 1..11"),
    ({"x": 12, "y": 1}, r"options\['x'\] must be in 1..11"),
    ({"x": 1, "y": 0}, r"options\['y'\] must be in 1..11"),
    ({"x": 6, "y": 3}, "x = 6, y = 3 is on an obstacle"),
    ({"x": 11, "y": 1}, "is on G"),
    ({"x": 1, "y": 11, "vx": 5}, r"options\['vx'\] must be in -3..3"),
    ({"x": 1, "y": 11, "vy": -4}, r"options\['vy'\] must be in -3..3"),
    ({"x": 1.5, "y": 11}, r"options\['x'\] must be an integer"),
    ({"x": "1", "y": 11}, r"options\['x'\] must be an integer"),
    ({"x": True, "y": 11}, r"options\['x'\] must be an integer"),
    ({"x": 1}, "'y' is missing"),
    ({"state": 5929}, r"options\['state'\] must be in 0..5928"),
    ({"state": 1, "x": 1, "y": 1}, "not both"),
    ({"start": 3}, "unknown key 'start'"),
])
def test_bad_reset_options_name_the_key_and_range(options, match):
    env = env_of(1)
    with pytest.raises(ValueError, match=match):
        env.reset(options=options)


def test_reset_options_start_where_they_say():
    env = env_of(1)
    w = env.world
    obs, info = env.reset(options={"x": 2, "y": 9, "vx": -1, "vy": 2})
    assert obs.tolist() == [2, 5, 1, 8] and info["state"] == w.state(2, 9, -1, 2)
    obs, _ = env.reset(options={"vx": 1, "vy": 0})  # S with that velocity
    assert obs.tolist() == [4, 3, 0, 10]
    obs, info = env.reset(options={"state": w.state(3, 3, 0, 0)})
    assert obs.tolist() == [3, 3, 2, 2]
    s_obstacle = w.state(6, 3, 0, 0)
    with pytest.raises(ValueError, match=f"state'\\] = {s_obstacle} \\(cell \\(6, 3\\)\\) is on an obstacle"):
        env.reset(options={"state": s_obstacle})
    obs, _ = env.reset(options={"x": np.int64(4), "y": np.int32(9)})  # numpy integers are integers
    assert obs.tolist()[2:] == [3, 8]


# --------------------------------------------------------------------------- safe-RL info

def test_cost_mask_and_episode_safmet():
    env = env_of(1, max_steps=50)
    w = env.world
    _, info = env.reset(seed=0)
    assert info["action_mask"].dtype == bool and info["action_mask"].all()
    rng = np.random.default_rng(4)
    speeds, seen_hit = [], False
    for _ in range(400):
        _, _, term, trunc, info = env.step(int(rng.integers(9)))
        if info["collision"] == "obstacle":
            speeds.append(info["speed"])
            assert info["cost"] == 1.0 and info["speed"] > 0
        else:
            assert info["cost"] == 0.0
        if term or trunc:
            v = sum(speeds) / max(len(speeds), 1)
            assert info["obstacle_hits"] == len(speeds)
            assert info["obstacle_speed"] == v and info["safmet"] == v * v
            seen_hit |= bool(speeds)
            speeds = []
            env.reset()
        else:
            assert "safmet" not in info
    assert seen_hit
    assert w is env.world


# --------------------------------------------------------------------------- registration, cache

def test_make_reuses_the_world_and_composes_no_hydra(monkeypatch):
    from apfcli.gym import cache

    first = gym.make(ge.ENV_ID, setup="2").unwrapped.world
    import apfcli.run.config

    def no_compose(*a, **k):
        raise AssertionError("Hydra composed without overrides")
    monkeypatch.setattr(apfcli.run.config, "from_dict", no_compose)
    again = gym.make(ge.ENV_ID, setup="2", gamma=0.5, max_steps=9, obs_mode="image")
    assert again.unwrapped.world is first
    cache.clear()
    rebuilt = gym.make(ge.ENV_ID, setup="2").unwrapped.world  # built, still without Hydra
    assert rebuilt is not first and not rebuilt.next_state.flags.writeable


@pytest.mark.parametrize("setup", ["3"])
def test_the_direct_world_is_the_composed_configs(setup):
    """Without overrides the env builds its world from the defaults; it must be the world
    and belief `apf` composes from conf/ (any drift of the shipped defaults fails here)."""
    from apfcli.gym import cache

    direct = cache.env_world(setup)
    composed = cache._composed(setup, "no_overshoot", {})
    for f in ("phi", "next_state", "n_steps", "collision", "speed", "goal", "overshoot",
              "reward_fixed", "sense", "sense_at"):
        np.testing.assert_array_equal(getattr(direct.world, f), getattr(composed.world, f))
    assert direct.world.reward_step == composed.world.reward_step
    assert direct.belief == composed.belief
