"""Observation spaces of apf/Grid-v0 (docs/model.md §2.1, §4.2): what an agent sees.

    multidiscrete  MultiDiscrete([V, V, W, H]) (start 0), int64: (vx + vmax, vy + vmax,
                   x − 1, y − 1), the state of docs/model.md §2 shifted to start at 0, which is
                   what stock agents accept (stable-baselines3 one-hot encodes each part).
                   The default.
    index          Discrete(S): World's state index s = k·P + p (docs/model.md §2.1), for
                   tabular agents.
    onehot         Box({0, 1}^S) float32: the one-hot of the index (a linear function of it is
                   a table); the same as FlattenObservation over `index`.
    image          Box((6, H, W)) float32, channels first, for deep agents: 0 the obstacles
                   the agent has discovered, 1 its P-table belief / |table[0]| (docs/model.md
                   §4.2: −1 on a known obstacle), 2 the agent's cell, 3 G, 4 and 5 the
                   velocity vx/vmax and vy/vmax on every cell.

Every encoder works on a batch of states (n,) and returns (n, ...); the single env takes
row 0. The image's belief channels come from the agent's own sensing (apfcli/agent/belief.py),
never from the true field.
"""
from __future__ import annotations

import numpy as np
from gymnasium import spaces

from ..agent.belief import Belief
from ..world import World
from ..world.field import unpack_known

OBS_MODES = ("multidiscrete", "index", "onehot", "image")
N_CHANNELS = 6
C_KNOWN, C_BELIEF, C_AGENT, C_GOAL, C_VX, C_VY = range(N_CHANNELS)


class Encoder:
    """Observations of one obs_mode for a world: `space`, and `encode(s, belief)`."""

    def __init__(self, mode: str, world: World, belief_kw: dict):
        if mode not in OBS_MODES:
            raise ValueError(f"obs_mode must be one of {list(OBS_MODES)}, got {mode!r}")
        self.mode, self.world = mode, world
        w, vm = world, world.kin.vmax
        V, W, H, S = 2 * vm + 1, w.grid.width, w.grid.height, w.n_states
        self.needs_belief = mode == "image"
        if mode == "multidiscrete":
            self.space = spaces.MultiDiscrete(np.array([V, V, W, H]), dtype=np.int64)
            k, p = np.divmod(np.arange(S), w.n_pos)
            table = np.stack([w.kin.vel[k, 0] + vm, w.kin.vel[k, 1] + vm, p % W, p // W], 1)
            self._table = table.astype(np.int64)
            self._table.flags.writeable = False
        elif mode == "index":
            self.space = spaces.Discrete(S)
        elif mode == "onehot":
            self.space = spaces.Box(0.0, 1.0, (S,), np.float32)
        else:
            scale = -float(belief_kw["table"][0])  # the obstacle value's magnitude
            ga = list(belief_kw.get("goal_attraction", {}).values())
            low = np.zeros((N_CHANNELS, H, W), np.float32)
            high = np.ones((N_CHANNELS, H, W), np.float32)
            low[C_BELIEF] = -1.0 + min(ga + [0.0]) / scale
            high[C_BELIEF] = max(ga + [0.0]) / scale
            low[C_VX:] = -1.0
            self.space = spaces.Box(low, high, dtype=np.float32)
            self._scale = np.float32(scale)
            self._goal = np.zeros((H, W), np.float32)
            gx, gy = w.grid.goal
            self._goal[gy - 1, gx - 1] = 1.0
            self._vel = (w.kin.vel / vm).astype(np.float32)  # (K, 2)
            self._planes = np.zeros((0, 2, H, W), np.float32)  # per env: known, belief

    # ----------------------------------------------------------------- the belief channels

    def forget(self, n: int) -> None:
        """A new run for n envs: nothing known (or all, under prior full)."""
        if self.needs_belief:
            g = self.world.grid
            self._planes = np.zeros((n, 2, g.height, g.width), np.float32)

    def learnt(self, belief: Belief, ids: np.ndarray) -> None:
        """Envs `ids` know more: redraw their known-obstacle and belief channels."""
        if not self.needs_belief or not len(ids):
            return
        w, g = self.world, self.world.grid
        known = unpack_known(belief.known[ids], len(w.obs_pos))  # (n, n_obs)
        planes = np.zeros((len(ids), g.height * g.width), np.float32)
        rows, j = np.nonzero(known)
        planes[rows, w.obs_pos[j]] = 1.0
        self._planes[ids, 0] = planes.reshape(-1, g.height, g.width)
        self._planes[ids, 1] = (belief.ptable[ids] / self._scale).reshape(-1, g.height, g.width)

    # ----------------------------------------------------------------- encoding

    def encode(self, s: np.ndarray) -> np.ndarray:
        """(n,) state indices -> (n, ...) observations."""
        if self.mode == "multidiscrete":
            return self._table.take(s, 0)
        if self.mode == "index":
            return np.asarray(s, np.int64).copy()
        if self.mode == "onehot":
            out = np.zeros((len(s), self.world.n_states), np.float32)
            out[np.arange(len(s)), s] = 1.0
            return out
        return self._image(s)

    def _image(self, s: np.ndarray) -> np.ndarray:
        w = self.world
        n, (H, W) = len(s), self._goal.shape
        k, p = np.divmod(s, w.n_pos)
        out = np.empty((n, N_CHANNELS, H, W), np.float32)
        out[:, C_KNOWN:C_BELIEF + 1] = self._planes
        agent = np.zeros((n, H * W), np.float32)
        agent[np.arange(n), p] = 1.0
        out[:, C_AGENT] = agent.reshape(n, H, W)
        out[:, C_GOAL] = self._goal
        v = self._vel[k]  # (n, 2)
        out[:, C_VX] = v[:, 0, None, None]
        out[:, C_VY] = v[:, 1, None, None]
        return out

    def encode_one(self, s: int):
        """One state's observation (a Discrete observation is an int64 scalar)."""
        if self.mode == "multidiscrete":
            return self._table[s].copy()
        if self.mode == "index":
            return np.int64(s)
        return self.encode(np.array([s]))[0]


__all__ = ["Encoder", "OBS_MODES", "N_CHANNELS"]
