"""stable-baselines3 PPO on apf/Grid-v0, the env as it comes (`pip install 'apf[sb3]'`).

    python examples/ppo.py --setup 1 --steps 150000 --seeds 2

The default observation, MultiDiscrete with start 0, is what SB3 accepts as it is (it
one-hot encodes each part). The trained policy is then run greedily (deterministic=True)
from S once per seed; the script prints the goal rate and the collisions of those episodes
beside the optimal return (docs/model.md §11). CPU only; a few minutes.
"""
from __future__ import annotations

import gymnasium as gym
from _common import greedy_episode, ppo_main
from stable_baselines3 import PPO


def greedy(model, envs, setup: str):
    """The trained policy, deterministic, on a fresh env."""
    return greedy_episode(gym.make("apf/Grid-v0", setup=setup),
                          lambda obs, info: model.predict(obs, deterministic=True)[0])


def main(argv=None) -> None:
    ppo_main(__doc__, "PPO", PPO, "apf/Grid-v0", greedy, argv, __file__)


if __name__ == "__main__":
    main()
