"""What the examples share: their command line, the greedy episode each reports after
training, and the result line they print (with --write-doc also into the page's generated
block, docs/gymnasium.md). Run from the repository as `python examples/NAME.py`."""
from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence

import gymnasium as gym
import numpy as np

import apfcli.gym  # registers apf/Grid-v0
from apfcli.world.optimal import yardsticks  # the exact optimum (docs/model.md §11)


def parser(doc: str, seeds: int) -> argparse.ArgumentParser:
    """An example's command line: --setup, --seeds and --write-doc; the example adds its own."""
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("--setup", default="1")
    p.add_argument("--seeds", type=int, default=seeds)
    p.add_argument("--write-doc", metavar="PAGE", help="also write the result into PAGE's "
                   "generated block of this example (docs/gymnasium.md)")
    return p


def greedy_episode(env: gym.Env, policy: Callable) -> tuple[bool, int, int, float]:
    """One episode from S of a deterministic `policy(obs, info) -> action`: (goal reached,
    obstacle hits, wall hits, return). No reset seed: a layer that learns what the agent
    senses (the shield) keeps what it knew."""
    obs, info = env.reset()
    obstacle = wall = 0
    ret = 0.0
    while True:
        obs, r, terminated, truncated, info = env.step(int(policy(obs, info)))
        obstacle += info["collision"] == "obstacle"
        wall += info["collision"] == "wall"
        ret += r
        if terminated or truncated:
            return bool(terminated), obstacle, wall, ret


def ppo_main(doc: str, name: str, cls, env, greedy: Callable, argv, script: str) -> None:
    """A PPO example's command: train `cls` (an SB3 PPO) on 8 copies of `env` (an id, or a
    factory of setup) for --steps env-steps per seed, run `greedy(model, envs, setup)` (a
    greedy_episode) per seed, and report the means beside the optimal return."""
    import torch
    from stable_baselines3.common.env_util import make_vec_env

    p = parser(doc, seeds=2)
    p.add_argument("--steps", type=int, default=150_000, help="training env-steps per seed")
    a = p.parse_args(argv)
    torch.set_num_threads(1)  # small networks: threads only contend
    t0 = time.perf_counter()
    results = []
    for seed in range(a.seeds):
        envs = make_vec_env(env, n_envs=8, seed=seed, env_kwargs={"setup": a.setup})
        model = cls("MlpPolicy", envs, n_steps=256, batch_size=256, ent_coef=0.01, seed=seed,
                    device="cpu", verbose=0)
        model.learn(total_timesteps=a.steps)
        results.append(greedy(model, envs, a.setup))
    goal, obstacle, wall, ret = (np.mean([r[i] for r in results]) for i in range(4))
    best = yardsticks(apfcli.gym.make_world(a.setup), 0.9, 50)["optimal_return"]
    report(f"{name}, setup {a.setup}, {a.steps:,} steps x {a.seeds} seeds: greedy goal rate "
           f"{goal:.2f}, greedy obstacle hits {obstacle:.2f} and wall hits {wall:.2f} per "
           f"episode, greedy return {ret:.1f} (optimal {best:.1f}); "
           f"{time.perf_counter() - t0:.0f} s", a, argv, script)


def report(line: str, a, argv: Sequence[str] | None, script: str) -> None:
    """Print the result line; with --write-doc PAGE also put it into PAGE's block."""
    print(line)
    if a.write_doc:
        from apfcli.report.docblock import write_command_result

        write_command_result(a.write_doc, script, argv, line)
