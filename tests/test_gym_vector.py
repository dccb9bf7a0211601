"""The native vector env (apfcli/gym/vector.py): bit-identical to N single envs in
Gymnasium's SyncVectorEnv, next-step autoreset, partial resets, bad input."""
from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from conftest import load_world  # noqa: E402

import apfcli.gym  # noqa: E402,F401
from apfcli.gym.env import COLLISION_NAMES  # noqa: E402

N = 6


def pair(obs_mode="multidiscrete", **kw):
    """The native vector env and a SyncVectorEnv of N single envs, same arguments."""
    kw = {"world": load_world(1), "max_steps": 12, "obs_mode": obs_mode, **kw}
    native = gym.make_vec("apf/Grid-v0", num_envs=N, vectorization_mode="vector_entry_point", **kw)
    sync = gym.make_vec("apf/Grid-v0", num_envs=N, vectorization_mode="sync", **kw)
    return native, sync


def same_info(a: dict, b: dict) -> None:
    assert set(a) == set(b), set(a) ^ set(b)
    for k, va in a.items():
        vb = b[k]
        if k == "collision":  # codes here, names in the single env
            names = np.array([COLLISION_NAMES[int(c)] if m else None
                              for c, m in zip(va, a["_collision"])], dtype=object)
            vb = np.where(b["_collision"], vb, None)
            assert names.tolist() == vb.tolist()
        else:
            np.testing.assert_array_equal(np.asarray(va), np.asarray(vb), err_msg=k)
            assert np.asarray(va).dtype == np.asarray(vb).dtype, k


@pytest.mark.parametrize("obs_mode", ["multidiscrete", "index", "image"])
def test_native_is_bit_identical_to_sync_with_autoreset(obs_mode):
    native, sync = pair(obs_mode)
    assert native.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"]
    assert native.single_observation_space == sync.single_observation_space
    assert native.observation_space == sync.observation_space
    o1, i1 = native.reset(seed=0)
    o2, i2 = sync.reset(seed=0)
    np.testing.assert_array_equal(o1, o2)
    same_info(i1, i2)
    rng = np.random.default_rng(7)
    ends = resets = 0
    prev_done = np.zeros(N, bool)
    for _t in range(50):
        a = rng.integers(0, 9, N)
        out1, out2 = native.step(a), sync.step(a)
        for x, y in zip(out1[:4], out2[:4]):
            np.testing.assert_array_equal(x, y)
            assert np.asarray(x).dtype == np.asarray(y).dtype
        same_info(out1[4], out2[4])
        _, r, term, trunc, info = out1
        # next-step autoreset: an env that ended last step is back on S, reward 0, moves 0
        resets += prev_done.sum()
        assert (r[prev_done] == 0).all() and (info["moves"][prev_done] == 0).all()
        assert not (term | trunc)[prev_done].any()
        prev_done = term | trunc
        ends += prev_done.sum()
        assert info["_safmet"].tolist() == prev_done.tolist() if prev_done.any() \
            else "safmet" not in info
    assert ends > N and resets > N  # every env ended (max_steps 12) and restarted


def test_partial_reset_and_options():
    native, sync = pair()
    native.reset(seed=1)
    sync.reset(seed=1)
    for _ in range(3):
        a = np.full(N, 8)
        native.step(a)
        sync.step(a)
    mask = np.array([True, False, True, False, False, True])
    opts = {"x": 2, "y": 9, "vx": 1, "vy": 0}
    o1, i1 = native.reset(options={"reset_mask": mask, **opts})
    o2, i2 = sync.reset(options={"reset_mask": mask.copy(), **opts})
    np.testing.assert_array_equal(o1, o2)
    same_info(i1, i2)
    assert o1[mask].tolist() == [[4, 3, 1, 8]] * 3
    a = np.arange(N) % 9
    for x, y in zip(native.step(a)[:4], sync.step(a)[:4]):
        np.testing.assert_array_equal(x, y)


def test_bad_input_is_a_clear_error():
    native, _ = pair()
    native.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must be an integer array of shape \(6,\)"):
        native.step(np.zeros(5, int))
    with pytest.raises(ValueError, match=r"actions must be in 0..8"):
        native.step(np.array([0, 1, 2, 3, 4, -1]))
    with pytest.raises(ValueError, match=r"actions must be in 0..8"):
        native.step(np.array([0, 1, 2, 3, 4, 9]))
    with pytest.raises(ValueError, match=r"options\['x'\] must be in 1..11"):
        native.reset(options={"x": 0, "y": 3})
    with pytest.raises(ValueError, match="num_envs must be an integer >= 1"):
        gym.make_vec("apf/Grid-v0", num_envs=0, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="autoreset_mode must be"):
        apfcli.gym.ApfGridVectorEnv(2, world=load_world(1), autoreset_mode="SameStep")
