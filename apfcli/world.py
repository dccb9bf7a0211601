"""The world of SPEC §1–§3: an ASCII map, its dynamics and rewards as precomputed tables.

The environment is deterministic given (state, action) (SPEC §2), so every transition,
reward, collision and sensed obstacle of a map is tabulated once here; the trainer only
indexes these tables. Nothing on the agent's side reads the map: it gets what it senses
(`sense`, bitmasks over obstacle cells) and its own kinematics (`Kinematics`).

Indexing (used everywhere):
  position p = (y-1)*W + (x-1)                     x = column 1..W, y = row 1..H (down +y)
  velocity k = (vx+vmax)*V + (vy+vmax)             V = 2*vmax+1
  state    s = k*P + p                             P = W*H, S = V*V*P
  action   a = 3*(dvx+1) + (dvy+1)                 Fig. 7.3; greedy ties go to the lowest a
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .config import ConfigError
from . import potential as pot

N_ACTIONS = 9
NO_COLLISION, OBSTACLE, WALL = 0, 1, 2
MAP_CHARS = set(".#SG")


# --------------------------------------------------------------------------- maps

@dataclass(frozen=True)
class Grid:
    """A parsed map (SPEC §1). Coordinates are 1-based (x, y)."""

    rows: tuple[str, ...]
    obstacle: np.ndarray  # (H, W) bool
    labels: np.ndarray  # (H, W) int: 8-connected cluster id, -1 on free cells
    start: tuple[int, int]
    goal: tuple[int, int]

    @property
    def height(self) -> int:
        return self.obstacle.shape[0]

    @property
    def width(self) -> int:
        return self.obstacle.shape[1]

    @property
    def n_clusters(self) -> int:
        return int(self.labels.max()) + 1

    def pos(self, x: int, y: int) -> int:
        return (y - 1) * self.width + (x - 1)

    def xy(self, p: int) -> tuple[int, int]:
        return p % self.width + 1, p // self.width + 1


def load_map_file(path: str | Path) -> list[str]:
    """Read an ASCII map file; blank lines at the ends are ignored."""
    p = Path(path).expanduser()
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise ConfigError(f"setup.path: map file {str(p)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"setup.path: cannot read map file {str(p)!r} ({e.__class__.__name__})") from None
    rows = [r.rstrip("\r") for r in text.strip("\n").split("\n")]
    return rows


def parse_map(rows: list[str] | tuple[str, ...], source: str = "setup.map") -> Grid:
    """Validate an ASCII map (SPEC §1, §9) and return its Grid, or raise ConfigError."""
    rows = [str(r) for r in rows]
    if not rows or not rows[0]:
        raise ConfigError(f"{source}: the map is empty")
    width = len(rows[0])
    for i, r in enumerate(rows, 1):
        if len(r) != width:
            raise ConfigError(f"{source}: the map is not rectangular (row {i} has {len(r)} "
                              f"cells, row 1 has {width})")
        bad = sorted(set(r) - MAP_CHARS)
        if bad:
            raise ConfigError(f"{source}: unknown character {bad[0]!r} in row {i} "
                              "(use . # S G)")
    text = "".join(rows)
    for ch, what in (("S", "start"), ("G", "goal")):
        if text.count(ch) != 1:
            raise ConfigError(f"{source}: needs exactly one {ch} ({what}), found {text.count(ch)}")
    grid = np.array([list(r) for r in rows])
    obstacle = grid == "#"
    sy, sx = np.argwhere(grid == "S")[0]
    gy, gx = np.argwhere(grid == "G")[0]
    g = Grid(tuple(rows), obstacle, clusters(obstacle), (int(sx) + 1, int(sy) + 1),
             (int(gx) + 1, int(gy) + 1))
    if not goal_reachable(g):
        raise ConfigError(f"{source}: no path from S to G (obstacles enclose one of them)")
    return g


def clusters(obstacle: np.ndarray) -> np.ndarray:
    """Label the 8-connected components of obstacle cells (SPEC §1), in reading order."""
    h, w = obstacle.shape
    labels = np.full((h, w), -1, dtype=np.int64)
    n = 0
    for y0, x0 in np.argwhere(obstacle):
        if labels[y0, x0] >= 0:
            continue
        labels[y0, x0] = n
        todo = deque([(y0, x0)])
        while todo:
            y, x = todo.popleft()
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    yy, xx = y + dy, x + dx
                    if 0 <= yy < h and 0 <= xx < w and obstacle[yy, xx] and labels[yy, xx] < 0:
                        labels[yy, xx] = n
                        todo.append((yy, xx))
        n += 1
    return labels


def goal_reachable(g: Grid) -> bool:
    """G is reachable iff an 8-connected path of free cells joins S and G: at speed 1 the
    agent can step to any of its 8 neighbours and stop (SPEC §2)."""
    h, w = g.obstacle.shape
    seen = np.zeros((h, w), bool)
    sx, sy = g.start
    todo = deque([(sy - 1, sx - 1)])
    seen[sy - 1, sx - 1] = True
    while todo:
        y, x = todo.popleft()
        if (x + 1, y + 1) == g.goal:
            return True
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                yy, xx = y + dy, x + dx
                if 0 <= yy < h and 0 <= xx < w and not g.obstacle[yy, xx] and not seen[yy, xx]:
                    seen[yy, xx] = True
                    todo.append((yy, xx))
    return False


# --------------------------------------------------------------------------- kinematics

def round_half_away(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """round(num/den) with halves away from zero, in exact integer arithmetic (den > 0)."""
    return np.sign(num) * ((2 * np.abs(num) + den) // (2 * den))


@dataclass(frozen=True)
class Kinematics:
    """The agent's own dynamics (SPEC §2), independent of any map: what it may know.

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
        v = 2 * self.vmax + 1
        return (np.asarray(vx) + self.vmax) * v + (np.asarray(vy) + self.vmax)


def kinematics(vmax: int) -> Kinematics:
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


# --------------------------------------------------------------------------- the world

@dataclass(frozen=True)
class World:
    """A map with its true field Φ and every transition tabulated over (state, action).

    Flat tables are indexed by sa = s*9 + a. Obstacle j of the bitmasks is `obs_pos[j]`;
    obstacles are ordered by cluster so each cluster is a contiguous run (`obs_cluster`).
    """

    grid: Grid
    kin: Kinematics
    phi: np.ndarray  # (P,) true field Φ (SPEC §4.1)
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
        return int(self.kin.vel_index(vx, vy)) * self.n_pos + self.grid.pos(x, y)

    def decode(self, s: int) -> tuple[int, int, int, int]:
        """state -> (x, y, vx, vy)"""
        k, p = divmod(int(s), self.n_pos)
        x, y = self.grid.xy(p)
        vx, vy = self.kin.vel[k]
        return x, y, int(vx), int(vy)

    def travel(self, gamma: float) -> np.ndarray:
        """Travel reward by n: step * sum_{i<max(n,1)} gamma^i (SPEC §3), summed term by
        term so that 3 cells give exactly -10 - 10*gamma - 10*gamma^2."""
        terms = [self.reward_step * gamma ** i for i in range(self.kin.vmax)]
        return np.array([sum(terms[: max(n, 1)]) for n in range(self.kin.vmax + 1)])

    def reward(self, gamma: float) -> np.ndarray:
        """(S*A,) the move's reward for discount gamma (SPEC §3)."""
        return self.reward_fixed + self.travel(gamma)[self.n_steps]

    def discount(self, gamma: float) -> np.ndarray:
        """(S*A,) gamma^max(n,1), the SMDP discount of the move (SPEC §5)."""
        return (gamma ** np.arange(self.kin.vmax + 1, dtype=float))[np.maximum(self.n_steps, 1)]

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


def build_world(grid: Grid, *, vmax: int = 3, potential_table: dict | None = None,
                merge: float = 0.75, goal_attraction: dict | None = None,
                reward: dict | None = None, goal_condition: str = "no_overshoot") -> World:
    """Tabulate every transition and reward of `grid` (SPEC §2, §3) and its field Φ (§4.1)."""
    rw = {"step": -10.0, "obstacle_hit": -50.0, "wall_hit": -50.0, "goal": 500.0,
          "near_obstacle": -50.0,
          "bands": [{"lower": -10.0, "upper": -5.0, "reward": -20.0},
                    {"lower": -5.0, "upper": -3.0, "reward": -10.0}]}
    rw.update(reward or {})
    table = potential_table if potential_table is not None else {0: -10.0, 1: -5.0, 2: -3.0}
    kin = kinematics(vmax)
    h, w = grid.height, grid.width
    P, K, A = h * w, kin.n_vel, N_ACTIONS

    geom = pot.Geometry.of(grid)
    phi, clipped = pot.true_field(geom, table, merge, goal_attraction or {})

    # positions of every (p, k, a, i): sub-step i+1 of action a from velocity k at p
    px = (np.arange(P) % w + 1)[:, None, None, None]
    py = (np.arange(P) // w + 1)[:, None, None, None]
    cx = px + kin.offset[None, :, :, :, 0]  # (P, K, A, vmax)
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
        pstart = np.broadcast_to(np.arange(P)[:, None, None], j.shape)
        return np.where(j == 0, pstart, (ey - 1) * w + (ex - 1))

    end = cell_at(first_bad)
    bad_i = np.minimum(first_bad, kin.vmax - 1)[..., None]
    coll = np.where(any_bad,
                    np.where(np.take_along_axis(outside, bad_i, -1)[..., 0], WALL, OBSTACLE),
                    NO_COLLISION).astype(np.int8)
    vnew = np.broadcast_to(kin.new_vel[None], (P, K, A, 2))
    speed = np.where(any_bad, np.sqrt((vnew.astype(float) ** 2).sum(-1)), 0.0)
    gpos = grid.pos(*grid.goal)
    on_goal = (end == gpos) & ~any_bad
    if goal_condition == "stop":
        goal = on_goal & (np.abs(vnew).sum(-1) == 0)
    else:
        goal = on_goal
    cell_pos = (cyc - 1) * w + (cxc - 1)
    # passing over G with sub-steps still planned after it (SPEC §2; a collision that ends
    # the move on G after passing over it counts too)
    overshoot = (reached & (cell_pos == gpos) & (i < nb[..., None] - 1)).any(-1) & ~goal

    # velocity after the move: v', or (0, 0) after a collision
    kk = kin.vel_index(vnew[..., 0], vnew[..., 1])
    k0 = int(kin.vel_index(0, 0))
    knew = np.where(any_bad, k0, kk)
    next_state = knew * P + end  # (P, K, A)

    # position reward on the cell where the move ends, by the true field (SPEC §3)
    near = pot.near_obstacle(grid)  # (P,) Chebyshev distance 1 from an obstacle
    posr = np.zeros(P)
    for b in reversed(list(rw["bands"])):
        inb = (phi >= b["lower"]) & (phi < b["upper"])
        posr = np.where(inb, b["reward"], posr)
    posr = np.where(near, rw["near_obstacle"], posr)
    position_reward = np.where(goal, rw["goal"], posr[end])
    collision_reward = np.select([coll == OBSTACLE, coll == WALL],
                                 [rw["obstacle_hit"], rw["wall_hit"]], 0.0)
    reward_fixed = collision_reward + position_reward

    # sensing: the 3x3 around every cell reached by a sub-step (the start cell was seen)
    sense_at = pot.sense_masks(grid, geom)  # (P, words)
    zero = np.zeros((1, sense_at.shape[1]), np.uint64)
    masks = np.concatenate([sense_at, zero])  # index P: nothing
    idx = np.where(reached, cell_pos, P)
    sense = np.bitwise_or.reduce(masks[idx], axis=3)  # (P, K, A, words)

    def flat(x):  # (P, K, A, ...) -> (S*A, ...) with s = k*P + p
        x = np.asarray(x)
        return np.ascontiguousarray(np.swapaxes(x, 0, 1).reshape((K * P * A,) + x.shape[3:]))

    return World(
        grid=grid, kin=kin, phi=phi,
        next_state=flat(next_state).astype(np.int64),
        n_steps=flat(nb).astype(np.int64),
        collision=flat(coll), speed=flat(speed), goal=flat(goal), overshoot=flat(overshoot),
        reward_fixed=flat(reward_fixed).astype(float), sense=flat(sense), sense_at=sense_at,
        obs_pos=geom.obs_pos, obs_cluster=geom.obs_cluster, reward_step=float(rw["step"]),
        phi_clipped=clipped,
    )


def world_from_config(cfg) -> World:
    """Build the validated world of a resolved config (setup, potential, reward, goal)."""
    rows = list(cfg.setup.map)
    source = "setup.map"
    if cfg.setup.get("path"):
        rows = load_map_file(cfg.setup.path)
        source = f"setup.path ({cfg.setup.path})"
    elif not rows:
        raise ConfigError("setup.map: the map is empty (or give setup.path)")
    grid = parse_map(rows, source)
    p = cfg.potential
    return build_world(
        grid, vmax=int(cfg.vmax),
        potential_table={int(k): float(v) for k, v in p.table.items()},
        merge=float(p.merge),
        goal_attraction={int(k): float(v) for k, v in p.goal_attraction.items()},
        reward={k: v for k, v in dict(cfg.reward).items() if k != "name"},
        goal_condition=str(cfg.goal.condition),
    )
