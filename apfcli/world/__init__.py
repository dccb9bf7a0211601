"""The world (docs/model.md §1–§4.1, §11): maps, dynamics, rewards, the true field, yardsticks.

    maps.py        ASCII map -> Grid (checked), obstacle clusters
    kinematics.py  the agent's own dynamics: velocities, actions, sub-steps
    field.py       the field of a set of known obstacles (true field Φ and the agent's belief)
    tables.py      World: every transition and reward of a map, tabulated
    optimal.py     exact yardsticks by dynamic programming: Q*, the best and safest episode

Nothing here reads a config: the world is built from plain values (apfcli.run.training turns a
config into them).
"""
from .kinematics import N_ACTIONS, Kinematics, kinematics
from .maps import Grid, load_map_file, parse_map
from .tables import NO_COLLISION, OBSTACLE, WALL, World, build_world

__all__ = ["Grid", "parse_map", "load_map_file", "Kinematics", "kinematics", "World",
           "build_world", "N_ACTIONS", "NO_COLLISION", "OBSTACLE", "WALL"]
