"""sb3-contrib's MaskablePPO with apf's shield as its action mask (`pip install 'apf[sb3]'`).

    python examples/maskable_ppo.py --setup 1 --steps 150000 --seeds 2

apfcli.gym.Shield keeps the agent's belief from what it senses and masks the actions
whose predicted path enters a known obstacle (docs/model.md §6.8); MaskablePPO reads the
mask through the wrapper's `action_masks()`. The shield only knows what the agent has
sensed, so it cannot prevent every collision: an obstacle not seen yet, and walls, can
still be hit. Prints the greedy goal rate and collisions as examples/ppo.py does.
"""
from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch
from sb3_contrib import MaskablePPO
from stable_baselines3.common.env_util import make_vec_env

import apfcli.gym  # registers apf/Grid-v0
from apfcli.world.optimal import yardsticks  # the exact optimum (docs/model.md §11)


def shielded(setup: str) -> gym.Env:
    """apf/Grid-v0 behind the shield; MaskablePPO keeps to the mask, so nothing is enforced."""
    return apfcli.gym.Shield(gym.make("apf/Grid-v0", setup=setup), enforce=False)


def greedy_episode(model, env: gym.Env) -> tuple[bool, int, int, float]:
    """One deterministic, masked episode from S: (goal reached, obstacle hits, wall hits,
    return)."""
    obs, _ = env.reset()  # no seed: the agent keeps what it has sensed in training
    masks = env.get_wrapper_attr("action_masks")
    obstacle = wall = 0
    ret = 0.0
    while True:
        a, _ = model.predict(obs, deterministic=True, action_masks=masks())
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
        envs = make_vec_env(shielded, n_envs=8, seed=seed, env_kwargs={"setup": a.setup})
        model = MaskablePPO("MlpPolicy", envs, n_steps=256, batch_size=256, ent_coef=0.01,
                            seed=seed, device="cpu", verbose=0)
        model.learn(total_timesteps=a.steps)
        # greedy on one of the training envs: the shield with the knowledge gathered there
        results.append(greedy_episode(model, envs.envs[0]))
    goal, obstacle, wall, ret = (np.mean([r[i] for r in results]) for i in range(4))
    best = yardsticks(apfcli.gym.make_world(a.setup), 0.9, 50)["optimal_return"]
    line = (f"MaskablePPO + shield, setup {a.setup}, {a.steps:,} steps x {a.seeds} seeds: "
            f"greedy goal rate {goal:.2f}, greedy obstacle hits {obstacle:.2f} and wall hits "
            f"{wall:.2f} per episode, greedy return {ret:.1f} (optimal {best:.1f}); "
            f"{time.perf_counter() - t0:.0f} s")
    print(line)
    if a.write_doc:
        from apfcli.report.docblock import write_command_result

        write_command_result(a.write_doc, __file__, argv, line)


if __name__ == "__main__":
    main()
