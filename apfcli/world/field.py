"""Potential fields (docs/model.md §4): the field of a set of known obstacle cells.

One function, `field`, computes a field from the obstacle cells that are known; the true
field Φ (§4.1) knows all of them, the agent's P-table (its belief, §4.2; apfcli/agent)
only those it has discovered. Also what sensing reveals (`sense_masks`) and the cells next
to an obstacle (a reward term, §3). Batched functions take a leading batch axis:
`known: (B, n_obs)`, results `(B, P)`.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Geometry:
    """Obstacle cells of a map, ordered by cluster, and their distances to every cell."""

    width: int
    height: int
    obs_pos: np.ndarray  # (n_obs,) position index p
    obs_cluster: np.ndarray  # (n_obs,) non-decreasing cluster id
    cluster_start: np.ndarray  # (C,) first obstacle of each cluster in obs_pos
    dist: np.ndarray  # (n_obs, P) Chebyshev distance from obstacle j to cell p
    goal_dist: np.ndarray  # (P,) Chebyshev distance to the goal

    @classmethod
    def of(cls, grid) -> Geometry:
        """The obstacle geometry of a Grid."""
        h, w = grid.obstacle.shape
        ys, xs = np.nonzero(grid.obstacle)
        lab = grid.labels[ys, xs]
        order = np.lexsort((ys * w + xs, lab))
        ys, xs, lab = ys[order], xs[order], lab[order]
        cy, cx = np.divmod(np.arange(h * w), w)
        dist = np.maximum(np.abs(xs[:, None] - cx[None]), np.abs(ys[:, None] - cy[None]))
        gx, gy = grid.goal
        goal_dist = np.maximum(np.abs(cx - (gx - 1)), np.abs(cy - (gy - 1)))
        starts = np.flatnonzero(np.r_[True, lab[1:] != lab[:-1]]) if len(lab) else np.zeros(0, int)
        return cls(w, h, ys * w + xs, lab, starts, dist, goal_dist)

    @property
    def n_obs(self) -> int:
        return len(self.obs_pos)

    @property
    def words(self) -> int:
        return max(1, -(-self.n_obs // 64))


def _lut(table: dict[int, float]) -> np.ndarray:
    """Potential by distance 0..L-1, then 0 at index L (beyond the table)."""
    return np.array([float(table[d]) for d in range(len(table))] + [0.0])


def field(geom: Geometry, known: np.ndarray, table: dict[int, float], merge: float,
          goal_attraction: dict[int, float] | None = None) -> tuple[np.ndarray, bool]:
    """Field of the known obstacle cells (docs/model.md §4.1; Eq. 4–5). known: (B, n_obs) bool.

    Per cluster, table[d] at Chebyshev distance d to its nearest known cell; where two or
    more clusters' fields overlap, merge * their sum; never below the obstacle value, and
    a known obstacle cell is exactly the obstacle value. Returns ((B, P), clipped?).
    """
    known = np.asarray(known, bool)
    B, P = known.shape[0], geom.width * geom.height
    lut = _lut(table)
    floor = lut[0]
    if geom.n_obs == 0:
        phi = np.zeros((B, P))
        clipped = False
    else:
        big = len(lut) - 1
        d = np.where(known[:, :, None], np.minimum(geom.dist[None], big), big)  # (B, n_obs, P)
        dmin = np.minimum.reduceat(d, geom.cluster_start, axis=1)  # (B, C, P)
        p = lut[dmin]
        count = (p != 0).sum(1)
        total = p.sum(1)
        phi = np.where(count >= 2, merge * total, total)
        # a known obstacle cell is exactly the obstacle value; only other cells can clip
        hit = np.zeros((B, P), bool)
        rows, cols = np.nonzero(known)
        hit[rows, geom.obs_pos[cols]] = True
        clipped = bool(((phi < floor) & ~hit).any())
        phi = np.where(hit, floor, np.maximum(phi, floor))
    if goal_attraction:
        glut = np.array([float(goal_attraction.get(d, 0.0)) for d in range(max(goal_attraction) + 1)] + [0.0])
        phi = phi + glut[np.minimum(geom.goal_dist, len(glut) - 1)][None]
    return phi, clipped


def true_field(geom: Geometry, table, merge, goal_attraction=None) -> tuple[np.ndarray, bool]:
    """Φ over every cell (P,), and whether the floor had to clip it (warned once)."""
    phi, clipped = field(geom, np.ones((1, geom.n_obs), bool), table, merge, goal_attraction)
    if clipped:
        warnings.warn(f"potential: merge factor {merge} and table {dict(table)} go below the "
                      f"obstacle value {table[0]} where fields merge; clipped there (docs/model.md §4.1)",
                      stacklevel=2)
    return phi[0], clipped


def near_obstacle(grid) -> np.ndarray:
    """(P,) cells at Chebyshev distance exactly 1 from an obstacle ("At obs-1", Table 5.2)."""
    o = np.pad(grid.obstacle, 1)
    h, w = grid.obstacle.shape
    near = np.zeros((h, w), bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            near |= o[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
    return (near & ~grid.obstacle).ravel()


def sense_masks(grid, geom: Geometry) -> np.ndarray:
    """(P, words) uint64: the obstacle cells in the 3x3 around each cell (docs/model.md §4.2)."""
    P = grid.width * grid.height
    out = np.zeros((P, geom.words), np.uint64)
    seen = geom.dist <= 1  # (n_obs, P)
    for j in range(geom.n_obs):
        out[seen[j], j // 64] |= np.uint64(1) << np.uint64(j % 64)
    return out


def unpack_known(bits: np.ndarray, n_obs: int) -> np.ndarray:
    """(B, words) uint64 bitmasks -> (B, n_obs) bool."""
    j = np.arange(n_obs)
    return ((bits[:, j // 64] >> (j % 64).astype(np.uint64)) & np.uint64(1)).astype(bool)
