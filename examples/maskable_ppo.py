"""sb3-contrib's MaskablePPO with apf's shield as its action mask (`pip install 'apf[sb3]'`).

    python examples/maskable_ppo.py --setup 1 --steps 150000 --seeds 2

apfcli.gym.Shield keeps the agent's belief from what it senses and masks the actions
whose predicted path enters a known obstacle (docs/model.md §6.8); MaskablePPO reads the
mask through the wrapper's `action_masks()`. The shield only knows what the agent has
sensed, so it cannot prevent every collision: an obstacle not seen yet, and walls, can
still be hit. Prints the greedy goal rate and collisions as examples/ppo.py does.
"""
from __future__ import annotations

import gymnasium as gym
from _common import greedy_episode, ppo_main
from sb3_contrib import MaskablePPO

import apfcli.gym


def shielded(setup: str) -> gym.Env:
    """apf/Grid-v0 behind the shield; MaskablePPO keeps to the mask, so nothing is enforced."""
    return apfcli.gym.Shield(gym.make("apf/Grid-v0", setup=setup), enforce=False)


def greedy(model, envs, setup: str):
    """The trained policy, deterministic and masked, on one of the training envs: the shield
    with the knowledge gathered there."""
    env = envs.envs[0]
    masks = env.get_wrapper_attr("action_masks")
    return greedy_episode(env, lambda obs, info: model.predict(obs, deterministic=True,
                                                                action_masks=masks())[0])


def main(argv=None) -> None:
    ppo_main(__doc__, "MaskablePPO + shield", MaskablePPO, shielded, greedy, argv, __file__)


if __name__ == "__main__":
    main()
