"""Where an episode starts: `reset(options=...)` checked key by key (docs/model.md §2.5).

    {}                                   S with v = (0, 0) (docs/model.md §2.5)
    {"x": 3, "y": 9}                     that cell, v = (0, 0); x = column 1..W, y = row 1..H
    {"x": 3, "y": 9, "vx": 1, "vy": -2}  that cell and velocity
    {"vx": 1, "vy": 0}                   S with that velocity
    {"state": 1234}                      World's state index (info["state"])

Coordinates are the model's (1-based, docs/model.md §1.1), not the observation's 0-based
indices. A start must be a free cell of the grid other than G, with |vx|, |vy| ≤ vmax; every
value must be an integer. Anything else is a ValueError naming the key and what it allows.
"""
from __future__ import annotations

from numbers import Integral

from ..world import World

KEYS = ("state", "x", "y", "vx", "vy")


def _int(options: dict, key: str, lo: int, hi: int, what: str) -> int:
    v = options[key]
    if isinstance(v, bool) or not isinstance(v, Integral):
        raise ValueError(f"options[{key!r}] must be an integer in {lo}..{hi} ({what}), "
                         f"got {v!r}")
    v = int(v)
    if not lo <= v <= hi:
        raise ValueError(f"options[{key!r}] must be in {lo}..{hi} ({what}), got {v}")
    return v


def start_state(world: World, options: dict | None) -> int:
    """The state an episode starts from, after checking every key of `options`."""
    w, g = world, world.grid
    if not options:
        return w.start_state
    if not isinstance(options, dict):
        raise ValueError(f"options must be a dict, got {type(options).__name__}")
    unknown = sorted(str(k) for k in options if k not in KEYS)
    if unknown:
        raise ValueError(f"options: unknown key {unknown[0]!r} (allowed: {', '.join(KEYS)})")
    vm = w.kin.vmax
    if "state" in options:
        others = [k for k in KEYS[1:] if k in options]
        if others:
            raise ValueError(f"options: give 'state' or x/y/vx/vy, not both (got 'state' "
                             f"and {others[0]!r})")
        s = _int(options, "state", 0, w.n_states - 1, "a state index of World")
        x, y, vx, vy = w.decode(s)
        where = f"options['state'] = {s} (cell ({x}, {y}))"
    else:
        if ("x" in options) != ("y" in options):
            missing = "y" if "x" in options else "x"
            raise ValueError(f"options: 'x' and 'y' go together ({missing!r} is missing)")
        if "x" in options:
            x = _int(options, "x", 1, g.width, "column, 1-based")
            y = _int(options, "y", 1, g.height, "row, 1-based, down is +y")
        else:
            x, y = g.start
        vx = _int(options, "vx", -vm, vm, "|vx| <= vmax") if "vx" in options else 0
        vy = _int(options, "vy", -vm, vm, "|vy| <= vmax") if "vy" in options else 0
        s = w.state(x, y, vx, vy)
        where = f"options x = {x}, y = {y}"
    if g.obstacle[y - 1, x - 1]:
        raise ValueError(f"{where} is on an obstacle; a start must be a free cell")
    if (x, y) == g.goal:
        raise ValueError(f"{where} is on G; a start must be a free cell other than G")
    return s


__all__ = ["start_state", "KEYS"]
