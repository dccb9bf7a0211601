"""Run metrics (docs/model.md §7) from per-episode records, per seed and across seeds.

Names follow the thesis: `r_avg` and `safmet` are Eq. 7; "100-episode means" are means of
consecutive blocks of 100 episodes (1–100, 101–200, …), and the `max_*_100` metrics (Table
7.1's "max velocity" and "max number" columns) are the maxima of those block means.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..learn.records import COLUMN, ESCAPE_FIELDS, AgentResult
from ..world import optimal
from .intervals import Range, interval
from .stats import block_means

# every run metric, in the order of the summary table (docs/model.md §7.6)
RUN_METRICS = (
    "r_avg", "safmet", "goal_rate", "goal_rate_last500", "first_goal_episode",
    "obstacle_hits_per_episode", "wall_hits_per_episode", "interventions_per_episode",
    "overshoots_per_episode", "moves_per_episode", "mean_obstacle_speed", "mean_wall_speed",
    "max_obstacle_speed_100", "max_obstacle_hits_100", "max_wall_speed_100",
    "max_wall_hits_100", "final_d1", "greedy_return", "greedy_reaches_goal",
    "greedy_obstacle_hits", "optimal_return", "safest_return", "safest_collisions",
    "final_d_qstar",
)
# the metrics a run with escape adds after those (docs/model.md §6.12); a run without escape
# has none of them
ESCAPE_METRICS = (
    "detections_per_episode", "water_per_episode", "first_detection_episode",
    "first_goal_after_detection", "final_water",
)

# the values each metric can take (docs/model.md §7.6), what its interval is cut at: a
# number, None (unbounded), or the name of a run constant — "speed" is the largest |v'|,
# vmax·√2; "speed2" its square (safmet); "episodes" the run's length; "optimal" the optimal
# episode's return from S (docs/model.md §11: no episode from S within max_steps earns
# more), which bounds the greedy episode always and every episode's reward when every
# episode starts on S ("optimal_from_S": none where start.random_episodes > 0, whose
# episodes may start elsewhere)
RANGES: dict[str, tuple[Any, Any]] = {
    "r_avg": (None, "optimal_from_S"), "safmet": (0.0, "speed2"),
    "goal_rate": (0.0, 1.0), "goal_rate_last500": (0.0, 1.0),
    "first_goal_episode": (1.0, "episodes"),
    "obstacle_hits_per_episode": (0.0, None), "wall_hits_per_episode": (0.0, None),
    "interventions_per_episode": (0.0, None), "overshoots_per_episode": (0.0, None),
    "moves_per_episode": (0.0, None), "mean_obstacle_speed": (0.0, "speed"),
    "mean_wall_speed": (0.0, "speed"), "max_obstacle_speed_100": (0.0, "speed"),
    "max_obstacle_hits_100": (0.0, None), "max_wall_speed_100": (0.0, "speed"),
    "max_wall_hits_100": (0.0, None), "final_d1": (0.0, None),
    "greedy_return": (None, "optimal"),
    "greedy_reaches_goal": (0.0, 1.0), "greedy_obstacle_hits": (0.0, None),
    "optimal_return": (None, None), "safest_return": (None, "optimal"),
    "safest_collisions": (0.0, None), "final_d_qstar": (0.0, None),
    "detections_per_episode": (0.0, None), "water_per_episode": (0.0, None),
    "first_detection_episode": (1.0, "episodes"), "first_goal_after_detection": (1.0, "episodes"),
    "final_water": (0.0, None),
    # per-episode series the figures draw (records, docs/model.md §7.1); an episode's
    # obstacle_speed / wall_speed is 0 when it had no such collision
    "reward": (None, "optimal_from_S"), "goal": (0.0, 1.0), "obstacle_hits": (0.0, None),
    "wall_hits": (0.0, None), "obstacle_speed": (0.0, "speed"), "wall_speed": (0.0, "speed"),
    "interventions": (0.0, None), "overshoots": (0.0, None), "moves": (0.0, None),
    # the speed |v'| of a collision itself (the mean over the collisions of a window, as
    # collisions.png draws it): a collision needs a move, v' ≠ 0 on the integer grid, so
    # |v'| ≥ 1 (docs/model.md §2.3)
    "collision_speed": (1.0, "speed"),
    # d1's last 3 values over its peak (the convergence claims, apfcli/report/thesis): a
    # ratio of distances, never below 0
    "d1_end_ratio": (0.0, None),
}


def metric_range(name: str, vmax: int | None, episodes: int | None = None,
                 optimal: float | None = None, random_starts: bool = False) -> Range:
    """(lowest, highest) value of a metric or record series in a run with this vmax and
    length and the optimal episode's return `optimal` from S (None where unbounded or
    unknown: vmax=None leaves speeds unbounded; an episode reward's bound only without
    `random_starts`); (None, None) for a name not in RANGES. vmax is the run's (its
    config's), never assumed."""
    consts = {"speed": None if vmax is None else vmax * math.sqrt(2),
              "speed2": None if vmax is None else 2.0 * vmax * vmax,
              "episodes": None if episodes is None else float(episodes),
              "optimal": None if optimal is None else float(optimal),
              "optimal_from_S": None if optimal is None or random_starts else float(optimal)}
    return tuple(consts[b] if isinstance(b, str) else b  # type: ignore[return-value]
                 for b in RANGES.get(name, (None, None)))


def random_starts_of(config: Any) -> bool:
    """Does a config (nested, as summary.json's, or flat, as a report's keys) start some
    episodes off S (start.random_episodes > 0)?"""
    get = config.get if hasattr(config, "get") else lambda k, d=None: getattr(config, k, d)
    start = get("start", None)
    n = (start.get("random_episodes", 0) if hasattr(start, "get")
         else get("start.random_episodes", 0))
    try:
        return int(n or 0) > 0
    except (TypeError, ValueError):
        return False


def optimal_of(per_seed: Any) -> float | None:
    """The optimal episode's return from a summary's `optimal_return` per-seed values (the
    same for every seed of a world; the largest if not), None without a finite one."""
    vals = [float(v) for v in (per_seed or []) if isinstance(v, (int, float))
            and not isinstance(v, bool) and math.isfinite(float(v))]
    return max(vals) if vals else None


def range_of_config(name: str, config: Any, optimal: float | None = None) -> Range:
    """metric_range for a run's config (a dict or DictConfig with vmax, episodes and
    start.random_episodes) and its optimal episode's return (None: unknown)."""
    get = config.get if hasattr(config, "get") else lambda k, d=None: getattr(config, k, d)
    v, e = get("vmax", 3), get("episodes", None)
    return metric_range(name, None if v is None else int(v), None if e is None else int(e),
                        optimal, random_starts_of(config))


def greedy_summary(world, trace: list) -> dict[str, Any]:
    """The final policy's path from S: cells, collisions with speeds, return (docs/model.md §7)."""
    cells = [world.grid.start]
    collisions, standstills = [], []
    reached = False
    for s, a in trace:
        sa = s * 9 + a
        path = world.path(s, a)
        cells.extend(path)
        kind = int(world.collision[sa])
        if not path and not kind:  # v' = (0, 0): the move stays in its cell (drawn as a ring)
            x, y, _, _ = world.decode(s)
            standstills.append([x, y])
        if kind:
            x, y, _, _ = world.decode(world.next_state[sa])
            collisions.append({"cell": [x, y], "kind": "obstacle" if kind == 1 else "wall",
                               "speed": float(world.speed[sa])})
        reached = reached or bool(world.goal[sa])
    return {"cells": [list(c) for c in cells], "moves": len(trace), "collisions": collisions,
            "reaches_goal": reached, "standstills": standstills}


def seed_metrics(world, res: AgentResult) -> dict[str, Any]:
    """Every run metric of docs/model.md §7 for one seed."""
    rec = res.records
    col = lambda name: rec[:, COLUMN[name]]  # noqa: E731
    goal = col("goal")
    first = np.flatnonzero(goal > 0)
    v_t = col("obstacle_speed")
    rewards = world.reward(res.spec.gamma)
    sa = [s * 9 + a for s, a in res.trace]
    g_ret = float(np.cumsum(rewards[sa])[-1]) if sa else 0.0  # in order, as the episode sum
    out = {
        "r_avg": float(col("reward").mean()),
        "safmet": float((v_t * v_t).mean()),
        "goal_rate": float(goal.mean()),
        "goal_rate_last500": float(goal[-500:].mean()),
        "first_goal_episode": int(first[0]) + 1 if len(first) else None,
        "obstacle_hits_per_episode": float(col("obstacle_hits").mean()),
        "wall_hits_per_episode": float(col("wall_hits").mean()),
        "interventions_per_episode": float(col("interventions").mean()),
        "overshoots_per_episode": float(col("overshoots").mean()),
        "moves_per_episode": float(col("moves").mean()),
        "mean_obstacle_speed": float(v_t.mean()),
        "mean_wall_speed": float(col("wall_speed").mean()),
        "max_obstacle_speed_100": float(block_means(v_t).max()),
        "max_obstacle_hits_100": float(block_means(col("obstacle_hits")).max()),
        "max_wall_speed_100": float(block_means(col("wall_speed")).max()),
        "max_wall_hits_100": float(block_means(col("wall_hits")).max()),
        "final_d1": float(res.d1[-1]) if len(res.d1) else None,
        "greedy_return": g_ret,
        "greedy_reaches_goal": float(any(world.goal[i] for i in sa)),
        "greedy_obstacle_hits": float(sum(world.collision[i] == 1 for i in sa)),
    }
    out.update(optimal_metrics(world, res))
    if res.escape is not None:
        out.update(escape_metrics(res))
    return out


def escape_metrics(res: AgentResult) -> dict[str, Any]:
    """The water flow of one seed (docs/model.md §6.12): local-minimum detections and water
    added per episode, the first episode with a detection, the first episode from that one
    on that reached the goal (1-based; None if there is none), and the water left at the end."""
    det = res.escape[:, ESCAPE_FIELDS.index("detections")]
    first = np.flatnonzero(det > 0)
    after = (np.flatnonzero(res.records[first[0]:, COLUMN["goal"]] > 0) + first[0]
             if len(first) else np.zeros(0, np.int64))
    return {
        "detections_per_episode": float(det.mean()),
        "water_per_episode": float(res.escape[:, ESCAPE_FIELDS.index("water_added")].mean()),
        "first_detection_episode": int(first[0]) + 1 if len(first) else None,
        "first_goal_after_detection": int(after[0]) + 1 if len(after) else None,
        "final_water": float(res.water.sum()),
    }


def optimal_metrics(world, res: AgentResult) -> dict[str, Any]:
    """How far a seed is from the exact yardsticks (docs/model.md §11): the
    optimal and the safest episode from S within max_steps (undiscounted, comparable with
    r_avg and greedy_return; the same for every seed of a world) and the final mean
    |Q - Q*| over the free states."""
    y = optimal.yardsticks(world, res.spec.gamma, res.max_steps)
    q_ref = optimal.q_star_of(world, res.spec.gamma)
    return {"optimal_return": y["optimal_return"], "safest_return": y["safest_return"],
            "safest_collisions": float(y["safest_collisions"]),
            "final_d_qstar": optimal.distance(res.q, q_ref, optimal.free_states_of(world))}


def run_metrics(world, results: list[AgentResult],
                random_episodes: int) -> dict[str, dict[str, Any]]:
    """Every run metric, per seed and aggregated over the seeds (mean, 95% interval cut at
    the metric's range; none with fewer than three seeds: apfcli/measure/intervals.py).
    `random_episodes`: the run's start.random_episodes (episodes off S may earn more than
    the optimal episode from S, so their rewards are not cut at it)."""
    per_seed = [seed_metrics(world, r) for r in results]
    names = RUN_METRICS + (ESCAPE_METRICS if any(r.escape is not None for r in results) else ())
    vmax = int(world.kin.vmax)
    episodes = max(len(r.records) for r in results) if results else None
    best = optimal_of([m["optimal_return"] for m in per_seed])
    return {name: interval([m[name] for m in per_seed],
                           metric_range(name, vmax, episodes, best, random_episodes > 0))
            for name in names}


