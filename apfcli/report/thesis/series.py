"""Per-seed measures a claim reads from a run's per-episode records (episodes.npz).

Early against late episodes, the episode at which a learning curve settles, the shape of d1
(a spike, or a steady fall), collisions of both kinds together, and which runs are the same
run bit for bit (e.g. level 1 with κ above every |P_act| of the map is level 4,
docs/model.md §6.2). Only `Job.summary` and `Job.episodes()` are read, so the rules work on
jobs built in memory as well.
"""
from __future__ import annotations

import hashlib
from collections.abc import Sequence

import numpy as np

from ...measure.stats import BLOCK, block_means
from ..jobs import Job

SETTLE_TOL = 0.10  # a curve has settled once every later block mean is this close to its end
END_BLOCKS = 5  # its end level: the mean of the last 5 blocks (500 episodes)
SPIKE = 1.10  # d1 spikes if it rises this much above its first value
NO_DATA = "no per-episode data to test it on (episodes.npz missing, or the run too short)"


def episode_series(job: Job, name: str) -> np.ndarray | None:
    """(seeds, episodes) of a per-episode series, `collisions` (obstacle + wall hits) and
    `collision_speed` (their hit-weighted mean speed) included; None without episodes.npz."""
    ep = job.episodes()
    if not ep:
        return None
    if name == "collisions":
        return np.asarray(ep["obstacle_hits"], float) + np.asarray(ep["wall_hits"], float)
    if name == "collision_speed":
        oh, wh = np.asarray(ep["obstacle_hits"], float), np.asarray(ep["wall_hits"], float)
        n = oh + wh
        tot = oh * np.asarray(ep["obstacle_speed"], float) + wh * np.asarray(ep["wall_speed"], float)
        return np.divide(tot, n, out=np.zeros_like(tot), where=n > 0)
    return np.asarray(ep[name], float) if name in ep else None


def early_late(job: Job, name: str, n: int = 500) -> tuple[list[float], list[float], int] | None:
    """Per seed, the mean of a series over the first and over the last min(n, E//2) episodes."""
    x = episode_series(job, name)
    if x is None:
        return None
    n = min(n, x.shape[1] // 2)
    if n < 1:
        return None
    return x[:, :n].mean(axis=1).tolist(), x[:, -n:].mean(axis=1).tolist(), n


def first_last_block(job: Job, name: str) -> tuple[list[float], list[float]] | None:
    """Per seed, the first and the last 100-episode block mean of a series."""
    x = episode_series(job, name)
    if x is None or x.shape[1] < 2 * BLOCK:
        return None
    b = np.stack([block_means(r) for r in x])
    return b[:, 0].tolist(), b[:, -1].tolist()


def settle_episode(row: Sequence[float], tol: float = SETTLE_TOL) -> int:
    """The episode by which a learning curve has settled: the end of the first 100-episode
    block from which every later block mean stays within tol × (largest − smallest block
    mean) of the curve's end level (the mean of its last END_BLOCKS blocks)."""
    b = block_means(np.asarray(row, float))
    end = b[-END_BLOCKS:].mean()
    band = tol * (b.max() - b.min())
    out = np.abs(b - end) > band
    last_out = int(np.flatnonzero(out)[-1]) if out.any() else -1
    return min(len(row), (last_out + 2) * BLOCK)


def settle_episodes(job: Job, name: str = "reward") -> list[float] | None:
    """Per seed, `settle_episode` of a series (the reward by default)."""
    x = episode_series(job, name)
    return None if x is None else [float(settle_episode(r)) for r in x]


def d1_shape(d1: Sequence[float]) -> str:
    """"spike": d1 rises to at least SPIKE × its first value before falling to below that
    peak; "falls": it never rises that much above its first value; "flat" without data."""
    d = np.asarray(d1, float)
    d = d[np.isfinite(d)]
    if len(d) < 3 or d[0] <= 0 and d.max() <= 0:
        return "flat"
    peak = int(np.argmax(d))
    if peak > 0 and d[peak] >= SPIKE * d[0] and d[-1] < d[peak]:
        return "spike"
    return "falls"


def d1_shapes(job: Job) -> list[str] | None:
    """`d1_shape` of every seed."""
    ep = job.episodes()
    if not ep or "d1" not in ep or np.asarray(ep["d1"]).shape[-1] < 3:
        return None
    return [d1_shape(r) for r in np.asarray(ep["d1"], float)]


def d1_end_ratio(job: Job, last: int = 3) -> list[float] | None:
    """Per seed, the mean of d1's last `last` values over its largest value."""
    ep = job.episodes()
    if not ep or "d1" not in ep or np.asarray(ep["d1"]).shape[-1] < 2:
        return None
    out = []
    for r in np.asarray(ep["d1"], float):
        out.append(float(r[-last:].mean() / r.max()) if r.max() > 0 else 0.0)
    return out


def run_digest(job: Job) -> str | None:
    """A digest of the job's seeds and every per-episode array (episodes.npz), or None
    without them: equal digests are the same run bit for bit."""
    ep = job.episodes()
    if not ep:
        return None
    h = hashlib.sha256(repr(job.seeds).encode())
    for k in sorted(ep):
        a = np.ascontiguousarray(ep[k])
        h.update(f"{k}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def same_runs(jobs: Sequence[Job]) -> list[list[Job]]:
    """The jobs grouped into runs that are bit-identical (seeds and every per-episode array
    equal), in the order of each group's first job; a job without episodes.npz stands alone."""
    groups: dict[str, list[Job]] = {}
    for i, j in enumerate(jobs):
        groups.setdefault(run_digest(j) or f"alone {i}", []).append(j)
    return list(groups.values())
