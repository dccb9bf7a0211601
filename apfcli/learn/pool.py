"""The training pool (docs/model.md §10): agents of any job, map or setup trained together.

This is a stand-in with the pool's API, correct but not fast: it groups the agents by world
and Shared settings, trains each group (longest first, at most `width` agents at a time)
with `apfcli.learn.train`, and hands each agent's result on as soon as its group is done.
Each result is the bits of `train(agent.world, [agent.spec], agent.shared)[0]` (the trainer
gives the same bits in any batch, docs/model.md §10).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Hashable, Optional, Sequence

from ..world.tables import World
from .records import AgentResult
from .spec import AgentSpec, Shared
from .trainer import train

# bytes one agent holds while it trains, besides its records: Q (S × 9 float64) and, for
# d1, up to as much again
_Q_COPIES = 2


@dataclass(frozen=True)
class PoolAgent:
    """One agent of a pool: its world, its spec and its batch settings, and the caller's key."""

    key: Hashable  # the caller's id for this agent, handed back with its result
    world: World
    spec: AgentSpec
    shared: Shared


def expected_moves(agent: PoolAgent) -> float:
    """An estimate of the agent-moves an agent will make (its cost): half its episodes'
    move limit."""
    return agent.spec.episodes * agent.shared.max_steps / 2


def train_pool(agents: Sequence[PoolAgent], *, on_result: Callable[[Hashable, AgentResult], None],
               width: Optional[int] = None,
               progress: Optional[Callable[[float, float], None]] = None,
               should_stop: Optional[Callable[[], bool]] = None) -> None:
    """Train every agent; on_result(key, result) as each finishes. progress(agent-moves
    done, expected total) now and then; should_stop() -> True raises KeyboardInterrupt."""
    groups: dict[tuple, list[PoolAgent]] = {}
    for a in agents:
        groups.setdefault((id(a.world), repr(a.shared)), []).append(a)
    ordered = sorted(groups.values(), key=lambda g: -sum(expected_moves(a) for a in g))
    width = max(1, int(width)) if width else None
    chunks = [g[i:i + (width or len(g))] for g in ordered for i in range(0, len(g), width or len(g))]
    total = sum(expected_moves(a) for a in agents)
    done = 0.0
    for chunk in chunks:
        expect = sum(expected_moves(a) for a in chunk)

        def step(eps: int, eps_total: int, base: float = done, expect: float = expect) -> None:
            if progress is not None:
                progress(base + expect * eps / max(eps_total, 1), total)

        results = train(chunk[0].world, [a.spec for a in chunk], chunk[0].shared,
                        progress=step if progress is not None else None, should_stop=should_stop)
        done += expect
        for a, r in zip(chunk, results):
            on_result(a.key, r)
        if progress is not None:
            progress(done, total)


def pool_width(agents: Sequence[PoolAgent], budget_bytes: Optional[float] = None) -> int:
    """How many agents may train at once within `budget_bytes` (None: no limit), at least 1."""
    if not agents:
        return 1
    if budget_bytes is None:
        return len(agents)
    one = max(a.world.n_states * 9 * 8 * _Q_COPIES + a.spec.episodes * 10 * 8 for a in agents)
    return max(1, min(len(agents), int(budget_bytes // one)))
