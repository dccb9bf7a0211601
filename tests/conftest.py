"""Shared fixtures: the fixed maps of conf/setup/ and their worlds, built once per session.

Worlds are cached and shared between tests: treat their arrays as read-only.
"""
from __future__ import annotations

import functools
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from apfcli.world import World, build_world, parse_map

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"  # golden data: see tests/data/README.md


@functools.lru_cache(maxsize=None)
def setup_rows(setup: int) -> tuple[str, ...]:
    """The ASCII map of conf/setup/<setup>.yaml."""
    return tuple(OmegaConf.load(ROOT / "conf" / "setup" / f"{setup}.yaml").map)


@functools.lru_cache(maxsize=None)
def load_world(setup: int, goal_condition: str = "no_overshoot") -> World:
    """The world of a fixed setup with the thesis defaults (docs/model.md §1–§4)."""
    return build_world(parse_map(list(setup_rows(setup))), goal_condition=goal_condition)


@pytest.fixture
def world():
    """Factory: world(setup, goal_condition="no_overshoot") -> cached World."""
    return load_world


@pytest.fixture
def data_dir() -> Path:
    return DATA
