"""A Gymnasium view of the apf world (docs/model.md §1–§3): the same tables the trainer uses.

    import gymnasium as gym
    import apfcli.gym                              # registers apf/Grid-v0
    env = gym.make("apf/Grid-v0", setup="3", render_mode="ansi")
    obs, info = env.reset(seed=0)                  # obs = (vx, vy, x, y)
    obs, reward, terminated, truncated, info = env.step(4)   # a = 4: keep the velocity

`gym.make("apfcli.gym:apf/Grid-v0")` works without the import (Gymnasium imports the
module named before the colon). Gymnasium is an optional extra (`pip install 'apf[gym]'`);
`import apfcli` never imports this module.

Spaces
  observation  MultiDiscrete([V, V, W, H], start=[-vmax, -vmax, 1, 1]), int64: the state
               (vx, vy, x, y) of docs/model.md §2 in its own units (x = column 1..W, y = row 1..H,
               down is +y). Discrete per axis because the world is: every value is a table
               index, and a Box would claim fractional states that do not exist.
  action       Discrete(9): a = 3*(dvx+1) + (dvy+1), the velocity change of Fig. 7.3.

Dynamics: one step is one move (docs/model.md §2), looked up in World's tables at sa = s*9 + a
(s = World.state(x, y, vx, vy)); the reward is World.reward(gamma)[sa] (docs/model.md §3, γ inside
the travel term). `terminated` when the move reaches the goal (the goal condition is a
kwarg), `truncated` after `max_steps` moves (docs/model.md §2: 50) without it; the env truncates
by itself, so the registration sets no TimeLimit.

info: collision ("none" | "obstacle" | "wall"), speed (|v'| of a collision, else 0),
potential (the true Φ, docs/model.md §4.1, at the cell where the move ends), overshoot, n (planned
sub-steps), goal, state (World's state index), moves (moves so far in the episode).

What the env does not model: the agent's belief (P-table, docs/model.md §4.2) and the levels
(docs/model.md §6) are the agent's side; build them from `env.unwrapped.world` (its `sense` and
`sense_at` masks are exactly what the trainer's agents see).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Optional, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..world import N_ACTIONS, NO_COLLISION, OBSTACLE, WALL, World

ENV_ID = "apf/Grid-v0"
COLLISION_NAMES = {NO_COLLISION: "none", OBSTACLE: "obstacle", WALL: "wall"}
CELL_PX = 20  # rgb_array: pixels per cell

# rgb_array colours
_FREE = np.array([255, 255, 255], np.uint8)
_OBSTACLE = np.array([60, 60, 60], np.uint8)
_START = np.array([170, 200, 255], np.uint8)
_GOAL = np.array([60, 180, 75], np.uint8)
_FIELD = np.array([255, 150, 60], np.float64)  # free cells tinted by |Φ|
_TRAIL = np.array([255, 205, 205], np.uint8)
_AGENT = np.array([220, 30, 30], np.uint8)
_GRIDLINE = np.array([210, 210, 210], np.uint8)


def _named_setups() -> set[str]:
    from importlib import resources

    d = resources.files("apfcli.conf") / "setup"
    return {p.name[:-5] for p in d.iterdir() if p.name.endswith(".yaml")} - {"file"}


def make_world(setup: str | Sequence[str] = "1", *, goal_condition: str = "no_overshoot",
               gamma: float = 0.9, max_steps: int = 50,
               overrides: Optional[dict[str, Any]] = None) -> World:
    """The World of a setup name ("1", "2", "3"), a map file path, or a list of map rows,
    built from the shipped config (potential, reward tables) like `apf` builds it.
    `overrides` are further config overrides (e.g. {"potential": "doubling"})."""
    from omegaconf import OmegaConf

    from ..config import from_dict, own_hydra, validate
    from ..run import world_from_config

    ov: dict[str, Any] = {"goal.condition": goal_condition, "gamma": gamma,
                          "max_steps": max_steps, **(overrides or {})}
    rows = None
    if isinstance(setup, (list, tuple)):
        rows = [str(r) for r in setup]
        ov["setup"] = "1"
    elif str(setup) in _named_setups():
        ov["setup"] = str(setup)
    else:  # a map file; load_map_file raises ConfigError naming it if it is missing
        ov["setup"] = "file"
        ov["setup.path"] = str(Path(setup).expanduser())
    with own_hydra():
        cfg = from_dict(ov)
    if rows is not None:
        OmegaConf.update(cfg, "setup.name", "custom")
        OmegaConf.update(cfg, "setup.map", rows)
        validate(cfg)  # again, now with the map
    return world_from_config(cfg)


class ApfGridEnv(gym.Env):
    """The gridworld with inertia of docs/model.md §1–§3 as a Gymnasium env (see the module doc)."""

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}

    def __init__(self, setup: str | Sequence[str] = "1", *, goal_condition: str = "no_overshoot",
                 gamma: float = 0.9, max_steps: int = 50, render_mode: Optional[str] = None,
                 overrides: Optional[dict[str, Any]] = None, world: Optional[World] = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} "
                             f"or None, got {render_mode!r}")
        if max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        self.world = world if world is not None else make_world(
            setup, goal_condition=goal_condition, gamma=gamma, max_steps=max_steps,
            overrides=overrides)
        self.gamma = float(gamma)
        self.max_steps = int(max_steps)
        self.render_mode = render_mode
        w = self.world
        vm = w.kin.vmax
        V = 2 * vm + 1
        W, H = w.grid.width, w.grid.height
        self.observation_space = spaces.MultiDiscrete(
            np.array([V, V, W, H]), start=np.array([-vm, -vm, 1, 1]), dtype=np.int64)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self._reward = w.reward(self.gamma)  # (S*A,)
        self._state = w.start_state
        self._moves = 0
        self._trail: list[tuple[int, int]] = []

    # ----------------------------------------------------------------- API

    def _obs(self) -> np.ndarray:
        x, y, vx, vy = self.world.decode(self._state)
        return np.array([vx, vy, x, y], dtype=np.int64)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Start on S with v = (0, 0) (docs/model.md §2). `options={"state": s}` starts from World
        state index s instead, `options={"x":, "y":, "vx":, "vy":}` from that state."""
        super().reset(seed=seed)
        options = options or {}
        w = self.world
        if "state" in options:
            s = int(options["state"])
            if not 0 <= s < w.n_states:
                raise ValueError(f"options['state'] must be in [0, {w.n_states}), got {s}")
        elif {"x", "y"} <= set(options):
            s = w.state(int(options["x"]), int(options["y"]), int(options.get("vx", 0)),
                        int(options.get("vy", 0)))
        else:
            s = w.start_state
        self._state = s
        self._moves = 0
        x, y, _, _ = w.decode(s)
        self._trail = [(x, y)]
        return self._obs(), {"state": int(s), "potential": float(w.phi[w.grid.pos(x, y)]),
                             "moves": 0}

    def step(self, action):
        """One move (docs/model.md §2) from the world's tables: obs, reward, terminated, truncated, info."""
        a = int(action)
        if not 0 <= a < N_ACTIONS:
            raise ValueError(f"action must be in 0..{N_ACTIONS - 1}, got {action!r}")
        w = self.world
        sa = self._state * N_ACTIONS + a
        path = w.path(self._state, a)
        self._state = int(w.next_state[sa])
        self._moves += 1
        x, y, _, _ = w.decode(self._state)
        self._trail = [self._trail[-1], *path] if self._trail else path
        terminated = bool(w.goal[sa])
        truncated = (not terminated) and self._moves >= self.max_steps
        info = {
            "collision": COLLISION_NAMES[int(w.collision[sa])],
            "speed": float(w.speed[sa]),
            "potential": float(w.phi[w.grid.pos(x, y)]),
            "overshoot": bool(w.overshoot[sa]),
            "n": int(w.n_steps[sa]),
            "goal": terminated,
            "state": self._state,
            "moves": self._moves,
        }
        return self._obs(), float(self._reward[sa]), terminated, truncated, info

    def render(self):
        """The map with the agent and its last move: text (ansi) or an RGB array."""
        if self.render_mode == "ansi":
            return self._render_ansi()
        if self.render_mode == "rgb_array":
            return self._render_rgb()
        return None

    # ----------------------------------------------------------------- rendering

    def _render_ansi(self) -> str:
        """The map with the agent as 'A' ('*' on the cells the last move passed)."""
        w = self.world
        x, y, vx, vy = w.decode(self._state)
        cells = [list(r) for r in w.grid.rows]
        for cx, cy in self._trail[:-1]:
            if cells[cy - 1][cx - 1] == ".":
                cells[cy - 1][cx - 1] = "*"
        cells[y - 1][x - 1] = "A"
        lines = ["".join(r) for r in cells]
        lines.append(f"move {self._moves}/{self.max_steps}  pos ({x}, {y})  v ({vx}, {vy})")
        return "\n".join(lines) + "\n"

    def _render_rgb(self) -> np.ndarray:
        """(H*20, W*20, 3) uint8: free cells tinted by |Φ|, obstacles dark, S blue, G green,
        the last move's cells pink, the agent a red disc."""
        w = self.world
        H, W, c = w.grid.height, w.grid.width, CELL_PX
        phi = w.phi.reshape(H, W)
        depth = np.clip(-phi / 10.0, 0.0, 1.0)[..., None]  # 0 .. 1 for Φ 0 .. -10
        cell = (_FREE * (1 - 0.6 * depth) + _FIELD * 0.6 * depth).astype(np.uint8)
        cell[w.grid.obstacle] = _OBSTACLE
        for cx, cy in self._trail[:-1]:
            cell[cy - 1, cx - 1] = _TRAIL
        sx, sy = w.grid.start
        gx, gy = w.grid.goal
        cell[sy - 1, sx - 1] = _START
        cell[gy - 1, gx - 1] = _GOAL
        img = np.repeat(np.repeat(cell, c, axis=0), c, axis=1)
        img[::c, :] = _GRIDLINE
        img[:, ::c] = _GRIDLINE
        x, y, _, _ = w.decode(self._state)
        yy, xx = np.mgrid[0:c, 0:c]
        disc = (yy - (c - 1) / 2) ** 2 + (xx - (c - 1) / 2) ** 2 <= (0.35 * c) ** 2
        block = img[(y - 1) * c:y * c, (x - 1) * c:x * c]
        block[disc] = _AGENT
        return np.ascontiguousarray(img)


def register() -> None:
    """Register `apf/Grid-v0` with Gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="apfcli.gym.env:ApfGridEnv")


__all__ = ["ApfGridEnv", "ENV_ID", "make_world", "register"]
