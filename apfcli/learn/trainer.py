"""Tabular Q-learning of B agents (docs/model.md §5, §10): the trainer's one entry point.

Every agent is one seed of one configuration; all share one world, whose tables are
indexed, never recomputed. A seed gives the same bits alone or inside any batch: every
per-agent computation is row-wise and draws from the agent's own Generators. Two paths
give those bits: up to fastpath.FAST_MAX agents train each alone in plain Python
(fastpath.py); larger batches step in lock-step, numpy over the batch (lockstep.py).
"""
from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ..world.tables import World
from . import fastpath
from .batch import Batch
from .lockstep import train_lockstep
from .records import AgentResult
from .spec import AgentSpec, Shared
from .traces import greedy_traces


def train_agents(world: World, agents: list[AgentSpec], shared: Shared,
                 progress: Callable[[int, int], None] | None = None,
                 should_stop: Callable[[], bool] | None = None) -> list[AgentResult]:
    """Train every agent of the batch on `world`; one AgentResult per agent, in order.

    progress(episodes_done, episodes_total) is called now and then; should_stop() -> True
    ends training early with KeyboardInterrupt (used by interrupt handling).
    """
    t_start = time.perf_counter()
    batch = Batch(world, agents, shared)
    if fastpath.eligible(batch):  # a few agents: each alone, in plain Python (same bits)
        fastpath.train_each(batch, progress, should_stop)
    else:
        train_lockstep(batch, progress, should_stop)
    if progress is not None:
        progress(batch.total_eps, batch.total_eps)
    train_time = time.perf_counter() - t_start

    B, Q, belief, water = batch.B, batch.Q, batch.belief, batch.water
    traces = greedy_traces(world, Q, batch.view, agents, batch.par, shared.max_steps)
    return [AgentResult(agents[b], batch.records[b, :agents[b].episodes], np.array(batch.d1[b]),
                        Q[b], belief.ptable[b].copy(), traces[b], train_time,
                        shared.max_steps, np.array(batch.d_qstar[b]),
                        *((batch.escape_rec[b, :agents[b].episodes], water.level[b].copy())
                          if water is not None else ()))
            for b in range(B)]
