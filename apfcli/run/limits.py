"""Bounds from resources, checked before anything runs (docs/model.md §9).

A config that `validate` accepts must not fail later for want of memory, time or float
range. From the config and its map alone this module estimates a job's peak memory (the
world's tables, one Q-table per seed, the per-episode records, the yardsticks' dynamic
programme over max_steps, ...) and its moves (episodes × max_steps × seeds at most), and
refuses with one line — the estimate and the limit — what does not fit the `limits`
group:

    limits.memory_gb   estimated peak memory of one job (null: half of this machine's RAM)
    limits.moves       episodes × max_steps × seeds at most
    limits.map_side    the longer side of a map at most (41, as documented)

It also refuses returns that have no finite value or cannot be computed: gamma = 1 with
moves away from G that can earn a positive reward (Q* is infinite), gamma so close to 1
that value iteration cannot converge in its sweeps, and rewards or gains so large that
Q-values or their sums leave float64.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any, Optional

from omegaconf import MISSING

from ..errors import ConfigError
from ..machine import physical_memory  # noqa: F401 (limits.physical_memory, as before)

INT64_MAX = 2**63 - 1
# sums of float64 values above this can overflow (float64 ends near 1.8e308)
FLOAT_SAFE = 1e300
BASE_BYTES = 160 * 2**20  # Python, numpy, Hydra, rich; matplotlib adds PLOT_BYTES
PLOT_BYTES = 60 * 2**20


@dataclass
class LimitsConf:
    """The `limits` group: what one job may take (docs/model.md §9)."""

    # (help: the meaning apf --help and the README show, as config.doc gives the others);
    # the values: conf/limits/default.yaml
    memory_gb: Optional[float] = dataclasses.field(default=MISSING, metadata={
        "help": "a job's estimated peak memory at most (null: half the RAM)"})
    moves: float = dataclasses.field(default=MISSING, metadata={
        "help": "episodes × max_steps × seeds at most"})
    map_side: int = dataclasses.field(default=MISSING, metadata={
        "help": "the longer side of a map at most"})


def shipped_limits() -> dict[str, Any]:
    """The limits of conf/limits/default.yaml, the option every config starts with."""
    return dict(_shipped())


@functools.lru_cache(maxsize=1)
def _shipped() -> tuple[tuple[str, Any], ...]:
    # read once a process: every job's check and plan asks (a YAML parse is 1 ms)
    from importlib import resources

    from omegaconf import OmegaConf  # (PyYAML reads 1.0e10 as a string; OmegaConf as YAML 1.2)

    text = resources.files("apfcli.conf").joinpath("limits", "default.yaml").read_text("utf-8")
    return tuple(OmegaConf.to_container(OmegaConf.create(text)).items())


def limits_of(c) -> dict[str, Any]:
    """The config's limits, the shipped ones for a config without a `limits` group (an old
    summary's)."""
    got = c.get("limits") if hasattr(c, "get") else getattr(c, "limits", None)
    out = shipped_limits()
    if got is not None:
        for k in out:
            v = got.get(k) if hasattr(got, "get") else getattr(got, k, None)
            if v is not None or k == "memory_gb":
                out[k] = v
    return out


def map_bytes(side: int) -> int:
    """The largest map file a map of at most side × side cells can be (UTF-8, CRLF line
    ends, a few blank lines), so that reading one never takes more memory than that."""
    return 4 * (side + 2) * (side + 2) + 4096


# --------------------------------------------------------------------------- memory

def memory_limit(lim: dict[str, Any]) -> tuple[Optional[float], str]:
    """(bytes, how the limit was set) — None when nothing is known."""
    if lim["memory_gb"] is not None:
        return float(lim["memory_gb"]) * 2**30, f"limits.memory_gb={lim['memory_gb']:g}"
    ram = physical_memory()
    if ram is None:
        return None, "unknown"
    return ram / 2, (f"limits.memory_gb={ram / 2 / 2**30:.3g}, half of this machine's "
                     f"{ram / 2**30:.3g} GiB")


@dataclass(frozen=True)
class JobSize:
    """A job's size: what its memory depends on: its map, batch and run lengths."""

    width: int
    height: int
    obstacles: int
    clusters: int
    vmax: int
    seeds: int
    episodes: int
    max_steps: int
    eval_every: int
    plots: bool = True
    prior_full: bool = False
    pays: bool = False  # a move away from G can earn a reward: the yardsticks' DP runs long

    @property
    def positions(self) -> int:
        return self.width * self.height

    @property
    def states(self) -> int:
        return (2 * self.vmax + 1) ** 2 * self.positions

    @property
    def words(self) -> int:
        return max(1, -(-self.obstacles // 64))


def job_size(c, grid) -> JobSize:
    """The JobSize of a config whose map is `grid`."""
    return JobSize(grid.width, grid.height, int(grid.obstacle.sum()), grid.n_clusters,
               int(c.vmax), int(c.seeds), int(c.episodes), int(c.max_steps),
               int(c.eval_every), bool(c.get("plots", True)),
               str(c.potential.prior) == "full", move_reward_bound(c, float(c.gamma))[0] > 0)


# what makes each part of a job's memory large: the key a message names
PART_KEYS = {"base": "plots", "world": "setup", "world build": "setup", "Q*": "setup",
             "value iteration": "setup", "trainer tables": "setup", "Q-tables": "seeds",
             "beliefs": "seeds", "records": "episodes", "greedy traces": "max_steps",
             "yardstick DP": "max_steps"}


def memory_parts(j: JobSize) -> dict[str, dict[str, float]]:
    """Peak memory of a job by phase and part: phase -> {part: bytes}. Parts that live
    together in a phase are summed; the world's construction and value iteration come
    before training, the yardsticks' dynamic programme and the writing after it
    (docs/model.md §10, §11)."""
    from ..learn.fastpath import FAST_MAX  # up to it, the fast path keeps Python lists
    from ..learn.records import FIELDS  # the per-episode record columns

    S, P, B, w = j.states, j.positions, j.seeds, j.words
    SA = 9 * S
    base = BASE_BYTES + (PLOT_BYTES if j.plots else 0)
    world = SA * (35 + 8 * w) + 2 * 8 * j.obstacles * P  # tables + obstacle distances
    q_star = SA * 8 * 2
    fused = SA * 8 * (13 + w)  # the lock-step path's fused tables (TF, NS)
    fast = (SA * (170 + 8 * w) + S * 420) if B <= FAST_MAX else 0  # fast path's lists
    q_tables = B * (SA * 8 * 2 + S * 26)  # Q, d1's previous values; V, dirty, d(Q, Q*)
    beliefs = B * (P * 40 + w * 8 + 2 * 128 * 2 * 8) + (
        B if j.prior_full else min(B, 64)) * (8 * j.obstacles * P + 24 * j.clusters * P)
    records = B * (j.episodes * (len(FIELDS) + 1) * 8 + (j.episodes // max(j.eval_every, 1)) * 64)
    traces = B * j.max_steps * 400  # the greedy trace, its summary and JSON
    # the DP's policy rows: it stops at a fixed point, within S + 1 steps unless moves pay
    dp_steps = j.max_steps if j.pays else min(j.max_steps, S + 1)
    kept = {"base": base, "world": world, "Q*": q_star}
    return {
        "building the world's tables": {
            "base": base, "world": world,
            "world build": SA * j.vmax * (56 + 8 * w) + SA * 8 * w},  # sub-steps, masks
        "value iteration for Q*": {"base": base, "world": world, "value iteration": SA * 48},
        "training": {**kept, "trainer tables": max(fused, fast), "Q-tables": q_tables,
                     "beliefs": beliefs, "records": records, "greedy traces": traces},
        "the yardsticks": {**kept, "Q-tables": q_tables, "records": records,
                           "greedy traces": traces,
                           "yardstick DP": dp_steps * S * 8 + SA * 41},
        "writing episodes.npz": {**kept, "Q-tables": q_tables, "records": 3 * records,
                                 "greedy traces": 2 * traces},
    }


def memory_estimate(j: JobSize) -> tuple[float, str, str]:
    """(peak bytes, the phase that needs them, the key of its largest part)."""
    phase, parts = max(memory_parts(j).items(), key=lambda kv: sum(kv[1].values()))
    part = max(parts, key=parts.get)
    return sum(parts.values()), phase, PART_KEYS[part]


def fmt_bytes(b: float) -> str:
    """Bytes in binary units: 1.5 GiB."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if b < 1024 or unit == "EiB":
            return f"{b:.3g} {unit}"
        b /= 1024
    return f"{b:.3g} EiB"


# --------------------------------------------------------------------------- the checks

def check_keys(c) -> None:
    """The `limits` keys themselves are in range."""
    lim = limits_of(c)
    if lim["memory_gb"] is not None and not lim["memory_gb"] > 0:
        raise ConfigError(f"limits.memory_gb: must be > 0 (or null: half of the RAM), "
                          f"got {lim['memory_gb']}")
    if not lim["moves"] > 0:
        raise ConfigError(f"limits.moves: must be > 0, got {lim['moves']}")
    if not lim["map_side"] >= 1:
        raise ConfigError(f"limits.map_side: must be >= 1, got {lim['map_side']}")


def check_resources(c, grid) -> None:
    """Refuse a config whose job cannot fit the limits or whose returns have no finite
    value (docs/model.md §9); raises ConfigError. `grid`: its parsed map."""
    lim = limits_of(c)
    check_returns(c, grid)
    j = job_size(c, grid)
    moves = j.episodes * j.max_steps * j.seeds
    if moves > lim["moves"]:
        ratios = {"episodes": j.episodes / 2500, "max_steps": j.max_steps / 50,
                  "seeds": float(j.seeds)}
        key = max(ratios, key=ratios.get)
        raise ConfigError(f"{key}: episodes × max_steps × seeds = {j.episodes} × {j.max_steps} "
                          f"× {j.seeds} = {moves:.3g} moves at most, more than limits.moves="
                          f"{lim['moves']:.3g}; lower {key} or raise limits.moves")
    limit, how = memory_limit(lim)
    need, phase, key = memory_estimate(j)
    if limit is not None and need > limit:
        raise ConfigError(f"{key}: this job needs about {fmt_bytes(need)} of memory ({phase}: "
                          f"a {j.width}x{j.height} map, vmax={j.vmax}, {j.seeds} seed(s), "
                          f"{j.episodes} episodes of up to {j.max_steps} moves), more than "
                          f"{fmt_bytes(limit)} ({how}); make the job smaller or raise "
                          "limits.memory_gb")


def move_reward_bound(c, gamma: float) -> tuple[float, float]:
    """(the most a move that does not reach G can earn, the largest |reward| of a move)
    under the config's reward table (docs/model.md §3): travel, the position reward of
    the cell it ends on, a collision."""
    r = c.reward
    step, vmax = float(r.step), int(c.vmax)
    travel = [step * sum(gamma ** i for i in range(max(n, 1))) for n in range(vmax + 1)]
    position = [0.0, float(r.near_obstacle)] + [float(b.reward) for b in r.bands]
    hits = [0.0, float(r.obstacle_hit), float(r.wall_hit)]
    best = max(travel) + max(position) + max(hits)
    largest = (max(abs(t) for t in travel) + max(abs(p) for p in position)
               + max(abs(h) for h in hits) + abs(float(r.goal)))
    return best, largest


def check_returns(c, grid) -> None:
    """Returns with no finite value, or none that float64 or value iteration can reach."""
    gamma = float(c.gamma)
    best, largest = move_reward_bound(c, gamma)
    if gamma == 1 and best > 0:
        raise ConfigError(f"gamma: 1 with moves away from G that can earn up to {best:+g} "
                          f"each (reward.step={float(c.reward.step):g}, bands, hits): the "
                          "return has no finite value (no Q*); use gamma < 1 or make every "
                          "move away from G cost")
    if 0 < gamma < 1 and best > 0 and best / (1 - gamma) >= float(c.reward.goal):
        # circling earns more than G: value iteration converges only geometrically
        from ..world.optimal import MAX_SWEEPS, TOL  # (numpy: not for the schema alone)

        sweeps = math.log(TOL * (1 - gamma) / best) / math.log(gamma)
        if sweeps > MAX_SWEEPS:
            raise ConfigError(f"gamma: {gamma:g} with moves away from G that earn up to "
                              f"{best:+g} each, more than G in the long run: value iteration "
                              f"for Q* needs about {sweeps:.2g} sweeps, more than its "
                              f"{MAX_SWEEPS}; use a smaller gamma or make every move away "
                              "from G cost")
    gains = 0.0
    level = str(c.level.name)
    table_max = max((abs(float(v)) for v in c.potential.table.values()), default=0.0)
    attraction = sum(abs(float(v)) for v in c.potential.goal_attraction.values())
    from ..agent.levels import shaped_levels

    if level in shaped_levels() or str(c.get("q_init", "uniform")) == "potential":
        gains = 2 * abs(float(c.q)) * (table_max + attraction)  # shaping, Q's start values
    per_move = largest + gains
    S = (2 * int(c.vmax) + 1) ** 2 * grid.width * grid.height
    horizon = 1 / (1 - gamma) if gamma < 1 else float(S)
    worst = max(per_move * horizon * 18 * S,  # |Q - Q*| summed over Q
                per_move * int(c.max_steps) * int(c.episodes))  # an episode's sum, their mean
    if worst > FLOAT_SAFE:
        keys = {"reward.goal": abs(float(c.reward.goal)), "reward.step": abs(float(c.reward.step)),
                "reward.obstacle_hit": abs(float(c.reward.obstacle_hit)),
                "reward.wall_hit": abs(float(c.reward.wall_hit)), "q": gains}
        key = max(keys, key=keys.get)
        reach = f"about {worst:.2g}" if math.isfinite(worst) else "beyond float64's range"
        raise ConfigError(f"{key}: too large: Q-values and their sums could reach {reach}, and "
                          f"float64 is only safe below {FLOAT_SAFE:.0e}; use smaller rewards "
                          "and gains")
    check_logits(c, grid, per_move * horizon)


def check_logits(c, grid, q_max: float) -> None:
    """A softmax level's logits (Q/tau, q·P: docs/model.md §6.4, §6.7) stay inside float64:
    beyond it the softmax sees inf - inf. `q_max`: a bound on |Q| (check_returns)."""
    from ..agent.levels import LEVELS

    level = LEVELS.get(str(c.level.name))
    if level is None or "tau" not in level.params:
        return
    table_max = max((abs(float(v)) for v in c.potential.table.values()), default=0.0)
    attraction = sum(abs(float(v)) for v in c.potential.goal_attraction.values())
    # where clusters' fields overlap, merge × their sum (docs/model.md §4.1)
    p_max = table_max * max(1.0, abs(float(c.potential.merge))) * max(1, grid.n_clusters) \
        + attraction
    qp, tau = abs(float(c.q)) * p_max, float(c.tau)
    with_tau = (q_max + qp) * max(1.0, qp)  # bounds (Q + qP)/τ, Q/τ + qP and qP·Q/τ ...
    worst = with_tau * max(1.0, 1 / tau) if tau > 0 else math.inf  # ... for any τ
    if not worst <= FLOAT_SAFE:
        key = "tau" if tau < 1 and with_tau <= FLOAT_SAFE else "q"
        what = "too small" if key == "tau" else "too large"
        reach = f"about {worst:.2g}" if math.isfinite(worst) else "beyond float64's range"
        raise ConfigError(f"{key}: {what} for level {level.name}'s softmax: its logits (Q/tau, "
                          f"q·P) could reach {reach}, and float64 is only safe below "
                          f"{FLOAT_SAFE:.0e}; use a larger tau or a smaller q")


def max_agents(c, grid, episodes: int, processes: int = 1) -> Optional[int]:
    """The most agents of config c (map `grid`, up to `episodes` each) that one trainer
    batch may hold so that `processes` such batches at once stay within the memory limit;
    None if no limit is known. At least 1 (a job alone was checked when validated)."""
    limit, _ = memory_limit(limits_of(c))
    if limit is None:
        return None
    one = job_size(c, grid)

    def need(b: int) -> float:
        return memory_estimate(dataclasses.replace(one, seeds=b, episodes=int(episodes)))[0]

    budget = limit / max(processes, 1)
    if need(1) > budget:
        return 1
    lo, hi = 1, 2
    while need(hi) <= budget:  # the estimate grows with the agents: double, then bisect
        lo, hi = hi, hi * 2
        if hi > 2**40:
            return None
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if need(mid) <= budget else (lo, mid)
    return lo
