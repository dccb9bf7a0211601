"""The agent's own dynamics (docs/model.md §2): velocities, actions, sub-step offsets.

Independent of any map, so both the world (to tabulate transitions) and the agent (to
predict where an action takes it) build on it.

  velocity k = (vx+vmax)*V + (vy+vmax)      V = 2*vmax+1
  action   a = 3*(dvx+1) + (dvy+1)          thesis Fig. 7.3; greedy ties go to the lowest a
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

N_ACTIONS = 9


def round_half_away(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """round(num/den) with halves away from zero, in exact integer arithmetic (den > 0)."""
    return np.sign(num) * ((2 * np.abs(num) + den) // (2 * den))


@dataclass(frozen=True)
class Kinematics:
    """The agent's own dynamics (docs/model.md §2), independent of any map: what it may know.

    vel: (K, 2) velocities by index k; new_vel: (K, A, 2) v' = clip(v + dv);
    n: (K, A) planned sub-steps; offset: (K, A, vmax, 2) displacement after sub-step i+1
    (valid for i < n); action_dv: (A, 2).
    """

    vmax: int
    vel: np.ndarray
    action_dv: np.ndarray
    new_vel: np.ndarray
    n: np.ndarray
    offset: np.ndarray

    @property
    def n_vel(self) -> int:
        return self.vel.shape[0]

    def vel_index(self, vx, vy):
        """The velocity index k of (vx, vy)."""
        v = 2 * self.vmax + 1
        return (np.asarray(vx) + self.vmax) * v + (np.asarray(vy) + self.vmax)


def kinematics(vmax: int) -> Kinematics:
    """The agent's dynamics for velocities up to vmax per axis (docs/model.md §2)."""
    r = np.arange(-vmax, vmax + 1)
    vel = np.stack(np.meshgrid(r, r, indexing="ij"), -1).reshape(-1, 2)  # k = (vx+vm)*V + (vy+vm)
    d = np.arange(-1, 2)
    action_dv = np.stack(np.meshgrid(d, d, indexing="ij"), -1).reshape(-1, 2)  # a = 3(dvx+1)+(dvy+1)
    new_vel = np.clip(vel[:, None, :] + action_dv[None, :, :], -vmax, vmax)
    n = np.abs(new_vel).max(-1)
    i = np.arange(1, vmax + 1)
    den = np.maximum(n, 1)[:, :, None, None]
    offset = round_half_away(new_vel[:, :, None, :] * i[None, None, :, None], den)
    return Kinematics(vmax, vel, action_dv, new_vel, n, offset.astype(np.int64))
