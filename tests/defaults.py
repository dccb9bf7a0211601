"""The shipped defaults for tests that build the library's objects directly.

The library below the config takes every setting as a required argument (a default is
written once: the schema, apfcli/run/config.py, or the option YAML it mirrors). A test that
wants "the thesis' world" or "an agent with the defaults" gets them from the shipped config
through the same functions a run uses (apfcli/run/training.py), with its own changes on top.
"""
from __future__ import annotations

import dataclasses
import functools

from apfcli.agent.escape import EscapeSpec
from apfcli.learn import AgentSpec, Shared
from apfcli.run.config import shipped_config
from apfcli.run.training import agent_specs, shared_of, world_settings
from apfcli.world import World, build_world


def default_spec(**changes) -> AgentSpec:
    """The AgentSpec of `apf` without overrides (seed 0), with `changes`."""
    return dataclasses.replace(agent_specs(shipped_config())[0], **changes)


def default_shared(**changes) -> Shared:
    """The Shared settings of `apf` without overrides, with `changes`."""
    return dataclasses.replace(shared_of(shipped_config()), **changes)


@functools.lru_cache(maxsize=1)
def _water() -> dict:
    from apfcli.run.config import from_dict, to_plain

    return {k: v for k, v in to_plain(from_dict({"escape": "water"}).escape).items() if k != "name"}


def water_spec(**changes) -> EscapeSpec:
    """The EscapeSpec of escape=water (Xie's formulation), with `changes`."""
    return EscapeSpec(**{**_water(), **changes})


def world_kwargs(**changes) -> dict:
    """build_world's settings of the shipped config, with `changes`; a `reward` given is
    merged into the shipped reward table (the keys it names, the others as shipped)."""
    settings = world_settings(shipped_config())
    if "reward" in changes:
        changes = {**changes, "reward": {**settings["reward"], **changes["reward"]}}
    return {**settings, **changes}


def thesis_world(grid, **changes) -> World:
    """build_world(grid) with the shipped settings and `changes` (world_kwargs)."""
    return build_world(grid, **world_kwargs(**changes))


def belief_kwargs(**changes) -> dict:
    """Belief's field settings of the shipped config (table, merge, goal_attraction, prior,
    outside), with `changes`."""
    s = default_shared()
    return {**dict(table=s.table, merge=s.merge, goal_attraction=s.goal_attraction,
                   prior=s.prior, outside=s.outside), **changes}
