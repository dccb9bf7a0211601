"""A map's dynamics and rewards as precomputed tables (docs/model.md §1–§3).

The environment is deterministic given (state, action) (docs/model.md §2), so every
transition, reward, collision and sensed obstacle of a map is tabulated once here; the
trainer only indexes these tables. Nothing on the agent's side reads the map: it gets what
it senses (`sense`, bitmasks over obstacle cells) and its own kinematics.

Indexing (used everywhere):
  position p = (y-1)*W + (x-1)                     x = column 1..W, y = row 1..H (down +y)
  velocity k = (vx+vmax)*V + (vy+vmax)             V = 2*vmax+1
  state    s = k*P + p                             P = W*H, S = V*V*P
  action   a = 3*(dvx+1) + (dvy+1)                 thesis Fig. 7.3
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import field as pot
from .kinematics import N_ACTIONS, Kinematics, kinematics
from .maps import Grid

NO_COLLISION, OBSTACLE, WALL = 0, 1, 2
BLOCK = 1 << 21  # sub-steps (p, k, a, i) that build_world tabulates per numpy call at most


@dataclass(frozen=True)
class World:
    """A map with its true field Φ and every transition tabulated over (state, action).

    Flat tables are indexed by sa = s*9 + a. Obstacle j of the bitmasks is `obs_pos[j]`;
    obstacles are ordered by cluster so each cluster is a contiguous run (`obs_cluster`).
    """

    grid: Grid
    kin: Kinematics
    phi: np.ndarray  # (P,) true field Φ (docs/model.md §4.1)
    next_state: np.ndarray  # (S*A,) int64
    n_steps: np.ndarray  # (S*A,) int64 planned sub-steps n
    collision: np.ndarray  # (S*A,) int8 NO_COLLISION / OBSTACLE / WALL
    speed: np.ndarray  # (S*A,) collision speed |v'|, 0 without one
    goal: np.ndarray  # (S*A,) bool
    overshoot: np.ndarray  # (S*A,) bool
    reward_fixed: np.ndarray  # (S*A,) collision + position reward; travel depends on gamma
    sense: np.ndarray  # (S*A, words) uint64: obstacles seen during the move
    sense_at: np.ndarray  # (P, words) uint64: obstacles seen from a cell (3x3)
    obs_pos: np.ndarray  # (n_obs,) positions of obstacle cells, by cluster
    obs_cluster: np.ndarray  # (n_obs,) their cluster ids (non-decreasing)
    reward_step: float
    phi_clipped: bool = False
    meta: dict = field(default_factory=dict)

    @property
    def n_pos(self) -> int:
        return self.grid.width * self.grid.height

    @property
    def n_states(self) -> int:
        return self.kin.n_vel * self.n_pos

    @property
    def start_state(self) -> int:
        k0 = int(self.kin.vel_index(0, 0))
        return k0 * self.n_pos + self.grid.pos(*self.grid.start)

    def state(self, x: int, y: int, vx: int, vy: int) -> int:
        """The state index of (x, y, vx, vy)."""
        return int(self.kin.vel_index(vx, vy)) * self.n_pos + self.grid.pos(x, y)

    def decode(self, s: int) -> tuple[int, int, int, int]:
        """state -> (x, y, vx, vy)"""
        k, p = divmod(int(s), self.n_pos)
        x, y = self.grid.xy(p)
        vx, vy = self.kin.vel[k]
        return x, y, int(vx), int(vy)

    def travel(self, gamma: float) -> np.ndarray:
        """Travel reward by n: step * sum_{i<max(n,1)} gamma^i (docs/model.md §3)."""
        return travel_rewards(self.reward_step, gamma, self.kin.vmax)

    def reward(self, gamma: float) -> np.ndarray:
        """(S*A,) the move's reward for discount gamma (docs/model.md §3)."""
        return self.reward_fixed + self.travel(gamma)[self.n_steps]

    def discount(self, gamma: float) -> np.ndarray:
        """(S*A,) gamma^max(n,1), the SMDP discount of the move (docs/model.md §5)."""
        return powers(gamma, self.kin.vmax)[np.maximum(self.n_steps, 1)]

    def path(self, s: int, a: int) -> list[tuple[int, int]]:
        """Cells (x, y) the move passes through, ending on the cell where it ends."""
        x, y, vx, vy = self.decode(s)
        k = int(self.kin.vel_index(vx, vy))
        n = int(self.kin.n[k, a])
        cells = []
        for i in range(n):
            dx, dy = self.kin.offset[k, a, i]
            cx, cy = x + int(dx), y + int(dy)
            if not (1 <= cx <= self.grid.width and 1 <= cy <= self.grid.height) \
                    or self.grid.obstacle[cy - 1, cx - 1]:
                break
            cells.append((cx, cy))
        return cells


def powers(base: float, n: int) -> np.ndarray:
    """base^i for i = 0..n as a sequential product, ((base·base)·base)…, each step one
    correctly rounded multiplication: the same bits on every CPU, where pow's are not
    (docs/model.md §10.1)."""
    return np.multiply.accumulate(np.r_[1.0, np.full(n, float(base))])


def travel_rewards(step: float, gamma: float, vmax: int) -> np.ndarray:
    """(vmax+1,) the travel reward of a move of n planned sub-steps (docs/model.md §3): the
    terms step·gamma^i summed one by one in order, so that 3 cells give exactly
    (-10 + -10·gamma) + -10·gamma² (gamma² = gamma·gamma)."""
    sums = np.cumsum(step * powers(gamma, max(vmax, 1) - 1))
    return sums[np.maximum(np.arange(vmax + 1), 1) - 1]


def build_world(grid: Grid, *, vmax: int, potential_table: dict, merge: float,
                goal_attraction: dict, reward: dict, goal_condition: str) -> World:
    """Tabulate every transition and reward of `grid` (docs/model.md §2, §3) and its field Φ (§4.1).

    Every setting is a config's (apfcli/run/training.py: world_settings): the reward table has every
    key of the `reward` group; none has a default here."""
    rw = dict(reward)
    table = potential_table
    kin = kinematics(vmax)
    P, K, A = grid.height * grid.width, kin.n_vel, N_ACTIONS

    geom = pot.Geometry.of(grid)
    phi, clipped = pot.true_field(geom, table, merge, goal_attraction or {})
    # position reward on the cell where a move ends, by the true field (docs/model.md §3)
    near = pot.near_obstacle(grid)  # (P,) Chebyshev distance 1 from an obstacle
    posr = np.zeros(P)
    for b in reversed(list(rw["bands"])):
        inb = (phi >= b["lower"]) & (phi < b["upper"])
        posr = np.where(inb, b["reward"], posr)
    posr = np.where(near, rw["near_obstacle"], posr)
    sense_at = pot.sense_masks(grid, geom)  # (P, words)

    # the tables in (K, P, A) order, s = k*P + p, filled a block of positions at a time:
    # every entry depends on its own (p, k, a) only, so the blocks give the same values as
    # one pass, while no numpy call grows with the map beyond a few million sub-steps (a
    # signal waits for one call: apfcli/run/signals.py) and the temporaries stay small
    out = {"next_state": np.empty((K, P, A), np.int64), "n_steps": np.empty((K, P, A), np.int64),
           "collision": np.empty((K, P, A), np.int8), "speed": np.empty((K, P, A)),
           "goal": np.empty((K, P, A), bool), "overshoot": np.empty((K, P, A), bool),
           "reward_fixed": np.empty((K, P, A)),
           "sense": np.empty((K, P, A, sense_at.shape[1]), np.uint64)}
    step = max(1, BLOCK // (K * A * kin.vmax))
    for p0 in range(0, P, step):
        p1 = min(P, p0 + step)
        for name, v in _moves(grid, kin, p0, p1, rw, posr, sense_at, goal_condition).items():
            out[name][:, p0:p1] = np.swapaxes(v, 0, 1)

    return World(
        grid=grid, kin=kin, phi=phi, sense_at=sense_at, obs_pos=geom.obs_pos,
        obs_cluster=geom.obs_cluster, reward_step=float(rw["step"]), phi_clipped=clipped,
        **{name: v.reshape((K * P * A,) + v.shape[3:]) for name, v in out.items()},
    )


def _moves(grid: Grid, kin: Kinematics, p0: int, p1: int, rw: dict, posr: np.ndarray,
           sense_at: np.ndarray, goal_condition: str) -> dict[str, np.ndarray]:
    """build_world's tables for the positions p0..p1-1, each (p1-p0, K, A, ...)."""
    h, w = grid.height, grid.width
    P = h * w
    pos = np.arange(p0, p1)
    # positions of every (p, k, a, i): sub-step i+1 of action a from velocity k at p
    px = (pos % w + 1)[:, None, None, None]
    py = (pos // w + 1)[:, None, None, None]
    cx = px + kin.offset[None, :, :, :, 0]  # (n, K, A, vmax)
    cy = py + kin.offset[None, :, :, :, 1]
    i = np.arange(kin.vmax)[None, None, None, :]
    planned = i < kin.n[None, :, :, None]
    outside = (cx < 1) | (cx > w) | (cy < 1) | (cy > h)
    cxc, cyc = np.clip(cx, 1, w), np.clip(cy, 1, h)
    hits_obs = grid.obstacle[cyc - 1, cxc - 1] & ~outside
    bad = planned & (outside | hits_obs)
    any_bad = bad.any(-1)
    first_bad = np.where(any_bad, bad.argmax(-1), kin.n[None, :, :])  # sub-steps reached
    reached = i < first_bad[..., None]
    nb = np.broadcast_to(kin.n[None], first_bad.shape)

    def cell_at(j):  # position index after j sub-steps (j = 0: where the move starts)
        jj = np.maximum(j - 1, 0)[..., None]
        ex = np.take_along_axis(cxc, jj, -1)[..., 0]
        ey = np.take_along_axis(cyc, jj, -1)[..., 0]
        pstart = np.broadcast_to(pos[:, None, None], j.shape)
        return np.where(j == 0, pstart, (ey - 1) * w + (ex - 1))

    end = cell_at(first_bad)
    bad_i = np.minimum(first_bad, kin.vmax - 1)[..., None]
    coll = np.where(any_bad,
                    np.where(np.take_along_axis(outside, bad_i, -1)[..., 0], WALL, OBSTACLE),
                    NO_COLLISION).astype(np.int8)
    vnew = np.broadcast_to(kin.new_vel[None], (len(pos), *kin.new_vel.shape))
    speed = np.where(any_bad, np.sqrt((vnew * vnew).sum(-1).astype(float)), 0.0)
    gpos = grid.pos(*grid.goal)
    on_goal = (end == gpos) & ~any_bad
    if goal_condition == "stop":
        goal = on_goal & (np.abs(vnew).sum(-1) == 0)
    else:
        goal = on_goal
    cell_pos = (cyc - 1) * w + (cxc - 1)
    # passing over G with sub-steps still planned after it (docs/model.md §2; a collision that ends
    # the move on G after passing over it counts too)
    overshoot = (reached & (cell_pos == gpos) & (i < nb[..., None] - 1)).any(-1) & ~goal

    # velocity after the move: v', or (0, 0) after a collision
    kk = kin.vel_index(vnew[..., 0], vnew[..., 1])
    k0 = int(kin.vel_index(0, 0))
    knew = np.where(any_bad, k0, kk)

    position_reward = np.where(goal, rw["goal"], posr[end])
    collision_reward = np.select([coll == OBSTACLE, coll == WALL],
                                 [rw["obstacle_hit"], rw["wall_hit"]], 0.0)

    # sensing: the 3x3 around every cell reached by a sub-step (the start cell was seen)
    zero = np.zeros((1, sense_at.shape[1]), np.uint64)
    masks = np.concatenate([sense_at, zero])  # index P: nothing
    idx = np.where(reached, cell_pos, P)
    return {"next_state": knew * P + end, "n_steps": nb, "collision": coll, "speed": speed,
            "goal": goal, "overshoot": overshoot,
            "reward_fixed": (collision_reward + position_reward).astype(float),
            "sense": np.bitwise_or.reduce(masks[idx], axis=3)}
