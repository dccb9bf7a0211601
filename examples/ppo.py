"""stable-baselines3 PPO on apf/Grid-v0, the env as it comes (`pip install 'apf[sb3]'`).

    python examples/ppo.py --setup 1 --steps 150000 --seeds 2

The default observation, MultiDiscrete with start 0, is what SB3 accepts as it is (it
one-hot encodes each part). The trained policy is then run greedily (deterministic=True)
from S once per seed; the script prints the goal rate and the collisions of those episodes
beside the optimal return (docs/model.md §11). CPU only; a few minutes.
"""
from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env

import apfcli.gym  # registers apf/Grid-v0
from apfcli.world.optimal import yardsticks  # the exact optimum (docs/model.md §11)


def greedy_episode(model, env: gym.Env) -> tuple[bool, int, int, float]:
    """One deterministic episode from S: (goal reached, obstacle hits, wall hits,
    return)."""
    obs, _ = env.reset()
    obstacle = wall = 0
    ret = 0.0
    while True:
        a, _ = model.predict(obs, deterministic=True)
        obs, r, terminated, truncated, info = env.step(int(a))
        obstacle += info["collision"] == "obstacle"
        wall += info["collision"] == "wall"
        ret += r
        if terminated or truncated:
            return bool(terminated), obstacle, wall, ret


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--setup", default="1")
    p.add_argument("--steps", type=int, default=150_000, help="training env-steps per seed")
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--write-doc", metavar="PAGE", help="also write the result into PAGE's "
                   "generated block of this example (docs/gymnasium.md)")
    a = p.parse_args(argv)
    torch.set_num_threads(1)  # small networks: threads only contend
    t0 = time.perf_counter()
    results = []
    for seed in range(a.seeds):
        envs = make_vec_env("apf/Grid-v0", n_envs=8, seed=seed, env_kwargs={"setup": a.setup})
        model = PPO("MlpPolicy", envs, n_steps=256, batch_size=256, ent_coef=0.01, seed=seed,
                    device="cpu", verbose=0)
        model.learn(total_timesteps=a.steps)
        results.append(greedy_episode(model, gym.make("apf/Grid-v0", setup=a.setup)))
    goal, obstacle, wall, ret = (np.mean([r[i] for r in results]) for i in range(4))
    best = yardsticks(apfcli.gym.make_world(a.setup), 0.9, 50)["optimal_return"]
    line = (f"PPO, setup {a.setup}, {a.steps:,} steps x {a.seeds} seeds: greedy goal rate "
            f"{goal:.2f}, greedy obstacle hits {obstacle:.2f} and wall hits {wall:.2f} per "
            f"episode, greedy return {ret:.1f} (optimal {best:.1f}); "
            f"{time.perf_counter() - t0:.0f} s")
    print(line)
    if a.write_doc:
        from apfcli.report.docblock import write_command_result

        write_command_result(a.write_doc, __file__, argv, line)


if __name__ == "__main__":
    main()
