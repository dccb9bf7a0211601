"""A Gymnasium view of the apf world (docs/model.md §1–§3): the same tables the trainer uses.

    import apfcli, gymnasium as gym                # importing apfcli registers apf/Grid-v0
    env = gym.make("apf/Grid-v0", setup="3")       # obs_mode="multidiscrete" | "index" | ...
    obs, info = env.reset(seed=0)                  # obs = (vx+3, vy+3, x-1, y-1)
    obs, reward, terminated, truncated, info = env.step(4)   # a = 4: keep the velocity

Spaces: the observation is one of apfcli/gym/obs.py's modes (default MultiDiscrete with
start 0); the action is Discrete(9), a = 3*(dvx+1) + (dvy+1) (docs/model.md §2.1).

Dynamics: one step is one move (docs/model.md §2), looked up in World's tables at
sa = s*9 + a; the reward is World.reward(gamma)[sa] (docs/model.md §3). `terminated` when
the move reaches the goal (docs/model.md §2.4), `truncated` after `max_steps` moves
without it; the env truncates by itself, so the registration sets no TimeLimit.

info of every step:
  cost          1.0 if the move hit an obstacle, else 0.0 (a Safety-Gymnasium cost)
  collision     "none" | "obstacle" | "wall";  speed: |v'| of a collision, else 0
  action_mask   (9,) bool, the actions allowed: all here; apfcli.gym.Shield narrows it
  n, discount   planned sub-steps and γ^max(n,1), the SMDP discount (docs/model.md §5.2)
  sense         (words,) uint64: the obstacle cells the agent sensed during the move, bit j
                = World.obs_pos[j] (docs/model.md §4.2); what the agent's belief learns from
  potential     the true Φ at the new cell (docs/model.md §4.1: the environment's, not the
                agent's); overshoot, goal, state (World's index), moves
and of an episode's last step: safmet (the episode's V_t², docs/model.md §7.2),
obstacle_hits, obstacle_speed (V_t, the mean obstacle-collision speed). reset's info has
state, moves, potential, sense and action_mask.

A run of the agent (its knowledge, for obs_mode="image") starts at the first reset and at
every reset with a seed; a reset without a seed keeps what the agent has sensed, as the
trainer keeps it across episodes (docs/model.md §4.2).
"""
from __future__ import annotations

import operator
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..agent.belief import Belief
from ..gym_registration import ENV_ID, register_with
from ..run.config import ApfConfig  # the defaults of gamma and max_steps: the schema's
from ..world import N_ACTIONS, NO_COLLISION, OBSTACLE, WALL, World
from .cache import env_world, of_world
from .obs import Encoder
from .starts import start_state

COLLISION_NAMES = {NO_COLLISION: "none", OBSTACLE: "obstacle", WALL: "wall"}
_NAMES = [COLLISION_NAMES[i] for i in range(3)]
CELL_PX = 20  # rgb_array: pixels per cell
ALL_ALLOWED = np.ones(N_ACTIONS, bool)
ALL_ALLOWED.flags.writeable = False

# rgb_array colours
_FREE = np.array([255, 255, 255], np.uint8)
_OBSTACLE = np.array([60, 60, 60], np.uint8)
_START = np.array([170, 200, 255], np.uint8)
_GOAL = np.array([60, 180, 75], np.uint8)
_FIELD = np.array([255, 150, 60], np.float64)  # free cells tinted by |Φ|
_TRAIL = np.array([255, 205, 205], np.uint8)
_AGENT = np.array([220, 30, 30], np.uint8)
_GRIDLINE = np.array([210, 210, 210], np.uint8)


def make_world(setup: str | Sequence[str] = "1", *, goal_condition: str = "no_overshoot",
               overrides: dict[str, Any] | None = None) -> World:
    """The World of a setup name ("1", "2", "3"), a map file path, or a list of map rows,
    built like `apf` builds it (cached per map and config: treat it as read-only).
    `overrides` are further config overrides (e.g. {"potential": "doubling"})."""
    return env_world(setup, goal_condition=goal_condition, overrides=overrides).world


def check_common(gamma, max_steps) -> tuple[float, int]:
    """gamma in [0, 1] and max_steps >= 1, or a ValueError naming the argument."""
    if isinstance(gamma, bool) or not isinstance(gamma, (int, float)) or not 0 <= gamma <= 1:
        raise ValueError(f"gamma must be a number in [0, 1], got {gamma!r}")
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) \
            or max_steps < 1:
        raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
    return float(gamma), int(max_steps)


class ApfGridEnv(gym.Env):
    """The gridworld with inertia of docs/model.md §1–§3 as a Gymnasium env (see the module doc)."""

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}

    def __init__(self, setup: str | Sequence[str] = "1", *, goal_condition: str = "no_overshoot",
                 gamma: float = ApfConfig.gamma, max_steps: int = ApfConfig.max_steps,
                 obs_mode: str = "multidiscrete",
                 render_mode: str | None = None, overrides: dict[str, Any] | None = None,
                 world: World | None = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} "
                             f"or None, got {render_mode!r}")
        self.gamma, self.max_steps = check_common(gamma, max_steps)
        ew = (of_world(world) if world is not None
              else env_world(setup, goal_condition=goal_condition, overrides=overrides))
        self.world, self.belief_kw = ew.world, ew.belief
        self.render_mode, self.obs_mode = render_mode, obs_mode
        w = self.world
        self.encoder = Encoder(obs_mode, w, self.belief_kw)
        self.observation_space = self.encoder.space
        self.action_space = spaces.Discrete(N_ACTIONS)
        t = ew.tables(self.gamma)
        (self._next, self._rew, self._disc, self._goal, self._coll, self._speed,
         self._over, self._n) = t.lists
        self._phi = w.phi.tolist()
        self._P = w.n_pos
        self.belief: Belief | None = None  # the agent's knowledge, for obs_mode="image"
        self._state = w.start_state
        self._moves = 0
        self._hits, self._hit_speed = 0, 0.0
        self._trail: list[tuple[int, int]] = []
        self._started = False  # a first reset starts a run even without a seed

    # ----------------------------------------------------------------- API

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start on S with v = (0, 0) (docs/model.md §2.5), or where `options` say
        (apfcli/gym/starts.py: checked key by key)."""
        s = start_state(self.world, options)
        fresh = seed is not None or not self._started
        super().reset(seed=seed)
        w = self.world
        self._state, self._moves = s, 0
        self._hits, self._hit_speed = 0, 0.0
        self._started = True
        p = s % self._P
        bits = w.sense_at[p].copy()
        if self.encoder.needs_belief:
            if fresh:
                self.belief = Belief(w, 1, **self.belief_kw)
                self.encoder.forget(1)
                self._sense(bits, force=True)
            else:
                self._sense(bits)
        if self.render_mode is not None:
            self._trail = [w.grid.xy(p)]
        info = {"state": s, "moves": 0, "potential": self._phi[p], "sense": bits,
                "action_mask": ALL_ALLOWED.copy()}
        return self.encoder.encode_one(s), info

    def step(self, action):
        """One move (docs/model.md §2) from the world's tables: obs, reward, terminated, truncated, info."""
        try:
            a = operator.index(action)
        except TypeError:
            raise ValueError(f"action must be an integer in 0..{N_ACTIONS - 1}, "
                             f"got {action!r}") from None
        if not 0 <= a < N_ACTIONS:
            raise ValueError(f"action must be in 0..{N_ACTIONS - 1}, got {action!r}")
        s = self._state
        sa = s * N_ACTIONS + a
        s2 = self._next[sa]
        self._state = s2
        self._moves = m = self._moves + 1
        c, speed = self._coll[sa], self._speed[sa]
        terminated = self._goal[sa]
        truncated = (not terminated) and m >= self.max_steps
        bits = self.world.sense[sa].copy()
        if self.encoder.needs_belief:
            self._sense(bits)
        if self.render_mode is not None:
            path = self.world.path(s, a)
            self._trail = [self._trail[-1], *path] if self._trail else path
        info = {
            "cost": 1.0 if c == OBSTACLE else 0.0,
            "collision": _NAMES[c],
            "speed": speed,
            "action_mask": ALL_ALLOWED.copy(),
            "n": self._n[sa],
            "discount": self._disc[sa],
            "sense": bits,
            "potential": self._phi[s2 % self._P],
            "overshoot": self._over[sa],
            "goal": terminated,
            "state": s2,
            "moves": m,
        }
        if c == OBSTACLE:
            self._hits += 1
            self._hit_speed += speed
        if terminated or truncated:
            v = self._hit_speed / max(self._hits, 1)  # docs/model.md §7.2: V_t, 0 without a hit
            info["obstacle_hits"], info["obstacle_speed"], info["safmet"] = self._hits, v, v * v
        return self.encoder.encode_one(s2), self._rew[sa], terminated, truncated, info

    def _sense(self, bits: np.ndarray, force: bool = False) -> None:
        """The agent senses `bits` (docs/model.md §4.2); redraw the image's belief if it learnt."""
        b = self.belief
        if force or (bits & ~b.known[0]).any():
            b.sense(np.zeros(1, np.int64), bits[None])
            self.encoder.learnt(b, np.zeros(1, np.int64))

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
    """Register `apf/Grid-v0` with Gymnasium (idempotent; `import apfcli` does it already)."""
    register_with(gym)


__all__ = ["ApfGridEnv", "ENV_ID", "make_world", "register", "COLLISION_NAMES", "check_common"]
