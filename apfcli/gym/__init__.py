"""apf's world as a Gymnasium environment (`apf/Grid-v0`); Gymnasium is the `gym` extra.

    import gymnasium as gym
    import apfcli.gym                     # registers apf/Grid-v0
    env = gym.make("apf/Grid-v0", setup="3")

`gym.make("apfcli.gym:apf/Grid-v0")` imports this package itself.
"""
from .env import ENV_ID, ApfGridEnv, make_world, register

register()

__all__ = ["ApfGridEnv", "ENV_ID", "make_world", "register"]
