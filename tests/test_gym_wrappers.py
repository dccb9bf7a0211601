"""apf's safety layers as Gymnasium wrappers (apfcli/gym/wrappers.py): the API check in every
obs mode, and the trainer's decisions — examples/q_learning.py through the wrappers gives
`apf`'s episodes and final Q bit for bit, for levels 4, 1, shield and pbrs."""
from __future__ import annotations

import importlib.util
import sys
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from conftest import ROOT, load_world  # noqa: E402
from defaults import default_shared, default_spec  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

import apfcli.gym as ag  # noqa: E402
from apfcli.learn import train_agents  # noqa: E402
from apfcli.learn.records import COLUMN  # noqa: E402

LAYERS = {"PotentialAction": lambda e: ag.PotentialAction(e, kappa=10),
          "Shield": lambda e: ag.Shield(e), "PotentialShaping": lambda e: ag.PotentialShaping(e),
          "all three": lambda e: ag.PotentialShaping(ag.Shield(ag.PotentialAction(e)))}


def example():
    if str(ROOT / "examples") not in sys.path:  # as `python examples/q_learning.py` has it
        sys.path.insert(0, str(ROOT / "examples"))
    spec = importlib.util.spec_from_file_location("q_learning", ROOT / "examples" / "q_learning.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("obs_mode", ["multidiscrete", "index", "onehot", "image"])
def test_check_env_passes_with_every_wrapper(obs_mode):
    # each layer alone in the image mode, all three stacked in the others
    single = [(n, w) for n, w in LAYERS.items() if n != "all three"]
    for _name, wrap in single if obs_mode == "image" else [("all", LAYERS["all three"])]:
        env = wrap(gym.make("apf/Grid-v0", world=load_world(3), obs_mode=obs_mode))
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            # check_env always notes that a wrapped env is not the raw one
            warnings.filterwarnings("ignore", message=".*different from the unwrapped")
            check_env(env)


@pytest.mark.parametrize("level,setup", [("4", "1"), ("1", "1"), ("shield", "2"), ("pbrs", "3")])
def test_the_wrappers_give_the_trainers_decisions(level, setup):
    """The same ε-greedy Q-learning on the env with the level's wrapper reproduces the
    trainer's records (reward, goal, moves, obstacle hits, interventions) and final Q."""
    ql = example()
    episodes, seed = 40, 5
    env = ql.make_env(setup, level, kappa=10.0)
    Q, rec = ql.q_learning(env, episodes, seed, eval_every=20)
    res = train_agents(ag.make_world(setup), [default_spec(seed=seed, level=level, kappa=10.0,
                                                 episodes=episodes)], default_shared(eval_every=20))[0]
    cols = [COLUMN[k] for k in ("reward", "goal", "moves", "obstacle_hits", "interventions")]
    np.testing.assert_array_equal(rec, res.records[:, cols])
    np.testing.assert_array_equal(Q, res.q)
    if level in ("1", "shield"):
        assert rec[:, 4].sum() > 0  # the layer did act
    if level != "4":  # the wrapper's belief is the trainer's agent's, sensed the same way
        np.testing.assert_array_equal(env.get_wrapper_attr("knowledge").belief.ptable[0],
                                      res.ptable)


def test_shield_masks_from_the_belief_and_enforces():
    env = ag.Shield(gym.make("apf/Grid-v0", world=load_world(2), obs_mode="index"))
    w = env.unwrapped.world
    _, info = env.reset(seed=0)
    k = env.knowledge
    np.testing.assert_array_equal(info["action_mask"], env.action_masks())
    # S of setup 2 is next to no wall cell it has seen as an obstacle yet: nothing masked
    x, y = w.grid.start
    assert env.action_masks().all() or k.belief.known.any()
    # drive towards the upper wall (y = 4) until the shield masks a move into it
    for _ in range(4):
        _, _, _, _, info = env.step(3)  # dvy = -1
        if not info["action_mask"].all():
            break
    mask = info["action_mask"]
    assert not mask.all() and k.belief.known.any()
    unsafe = int(np.flatnonzero(~mask)[0])
    _, _, _, _, info = env.step(unsafe)
    assert info["shield_replaced"] and info["intervened"] and mask[info["action"]]
    assert info["collision"] != "obstacle"
    # with enforce=False the unsafe action runs
    raw = ag.Shield(gym.make("apf/Grid-v0", world=load_world(2), obs_mode="index"), enforce=False)
    raw.reset(seed=0)
    assert not raw.step(4)[4]["shield_replaced"]


def test_stacked_layers_share_one_knowledge_and_it_forgets_on_a_seeded_reset():
    env = ag.PotentialShaping(ag.Shield(ag.PotentialAction(
        gym.make("apf/Grid-v0", world=load_world(1)))))
    ks = {id(layer.knowledge) for layer in (env, env.env, env.env.env)}
    assert len(ks) == 1 and isinstance(env.env.env.env, ag.Knowledge)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(150):
        *_, term, trunc, info = env.step(int(rng.integers(9)))
        assert "shaping" in info and "action_mask" in info
        if term or trunc:
            env.reset()
    k = env.knowledge
    assert k.belief.known.any()
    env.reset()
    assert k.belief.known.any()  # kept across episodes, as the trainer keeps it
    env.reset(seed=1)
    assert not k.belief.known.any()  # a new run
