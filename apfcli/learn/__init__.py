"""Learning (docs/model.md §5, §7, §10): the trainer and what it records.

    spec.py       AgentSpec (one agent) and Shared (what a batch shares): the trainer's input
    records.py    FIELDS and AgentResult: what training leaves, read by the output side
    trainer.py    train_agents(world, agents, shared) -> [AgentResult]: picks the path below
    batch.py      the state of one batch: Q, RNGs, beliefs, ε, records, d(Q, Q*)
    fastpath.py   a few agents, each alone in plain Python
    lockstep.py   many agents in lock-step, numpy over the batch
    pool.py       train_pool: agents of any jobs and maps in one lock-step batch, refilled
    snapshots.py  d1's previous values (Eq. 6)
    traces.py     the final policy's greedy trace
"""
from .records import COLUMN, FIELDS, AgentResult
from .spec import AgentSpec, Shared
from .trainer import train_agents

__all__ = ["train_agents", "AgentSpec", "Shared", "AgentResult", "FIELDS", "COLUMN"]
