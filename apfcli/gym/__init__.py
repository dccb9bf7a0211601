"""apf's world and safety layers for any Gymnasium agent (docs/gymnasium.md); the `gym` extra.

    import apfcli, gymnasium as gym                # importing apfcli registers apf/Grid-v0
    env = gym.make("apf/Grid-v0", setup="3", obs_mode="image")
    env = apfcli.gym.Shield(env)                   # the shield's action mask, from the belief
    envs = gym.make_vec("apf/Grid-v0", num_envs=1024, vectorization_mode="vector_entry_point")

    env.py       ApfGridEnv: one env, the world's tables, validated resets, safe-RL info
    obs.py       the observation modes (multidiscrete, index, onehot, image)
    starts.py    reset options, checked key by key
    vector.py    ApfGridVectorEnv: N envs in a few numpy gathers, bit-identical to N envs
    wrappers.py  the agent's knowledge and apf's safety layers as wrappers (level 1's
                 potential action, the shield, potential-based shaping)
    cache.py     worlds built once per map and config
"""
from ..gym_registration import ENV_ID
from .cache import env_world
from .env import ApfGridEnv, make_world, register
from .obs import OBS_MODES
from .vector import ApfGridVectorEnv
from .wrappers import AgentLayer, Knowledge, PotentialAction, PotentialShaping, Shield

register()

__all__ = ["ApfGridEnv", "ApfGridVectorEnv", "ENV_ID", "OBS_MODES", "make_world", "env_world",
           "register", "Knowledge", "AgentLayer", "PotentialAction", "Shield",
           "PotentialShaping"]
