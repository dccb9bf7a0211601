"""Shared fixtures: the fixed maps of conf/setup/ and their worlds, built once per session.

Worlds are cached and shared between tests: treat their arrays as read-only.
"""
from __future__ import annotations

import functools
import os
from pathlib import Path

import pytest
from defaults import thesis_world
from omegaconf import OmegaConf

from apfcli.world import World, parse_map

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"  # golden data: see tests/data/README.md


@pytest.fixture(autouse=True)
def _figures_configured():
    """Every test draws figures as a command does: written as the schema's figures.format
    and .dpi (apfcli/config.py, FiguresConf) unless it configures otherwise."""
    from apfcli.figures import style
    from apfcli.run.config import FiguresConf

    style.configure(FiguresConf())


@functools.cache
def setup_rows(setup: int) -> tuple[str, ...]:
    """The ASCII map of conf/setup/<setup>.yaml."""
    return tuple(OmegaConf.load(ROOT / "conf" / "setup" / f"{setup}.yaml").map)


@functools.cache
def load_world(setup: int, goal_condition: str = "no_overshoot") -> World:
    """The world of a fixed setup with the thesis defaults (docs/model.md §1–§4)."""
    return thesis_world(parse_map(list(setup_rows(setup))), goal_condition=goal_condition)


@pytest.fixture
def world():
    """Factory: world(setup, goal_condition="no_overshoot") -> cached World."""
    return load_world


@pytest.fixture
def data_dir() -> Path:
    return DATA


# --------------------------------------------------------------------------- slurm
# Tests marked `slurm` run against a live Slurm cluster (tests/test_slurm.py): `make
# slurm-up` starts a one-node one here, `.ci/run` does it in CI. Without one they skip with
# the reason (APF_SLURM_SKIP_REASON, set by .ci/run when bring-up failed, comes first).

@functools.cache
def live_slurm() -> str:
    """'' if a Slurm cluster takes jobs from here, else why not."""
    import shutil
    import subprocess

    if os.environ.get("APF_SLURM_SKIP_REASON"):
        return os.environ["APF_SLURM_SKIP_REASON"]
    missing = [c for c in ("sbatch", "sinfo", "sacct", "scancel") if shutil.which(c) is None]
    if missing:
        return f"no Slurm here ({', '.join(missing)} not found); make slurm-up starts a one-node cluster"
    try:
        out = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True, timeout=15)
    except subprocess.TimeoutExpired:
        return "sinfo did not answer in 15 s; make slurm-up starts a one-node cluster"
    states = out.stdout.split()
    if out.returncode != 0 or not any(s.rstrip("*~#") in ("idle", "mixed", "allocated") for s in states):
        why = (out.stderr.strip().splitlines() or [f"node states: {' '.join(states) or 'none'}"])[-1]
        return f"no live Slurm cluster ({why}); make slurm-up starts a one-node cluster"
    return ""


def pytest_collection_modifyitems(config, items):
    slurm = [it for it in items if it.get_closest_marker("slurm")]
    if slurm and live_slurm():
        for it in slurm:
            it.add_marker(pytest.mark.skip(reason=live_slurm()))
    _schedule(items)


# --------------------------------------------------------------------------- scheduling
# `make test` runs pytest-xdist with --dist loadgroup: every test file is one group (its
# module fixtures are built once, on one worker), except the docs test, one group per page
# (tests/test_docs.py: the pages are independent and together the longest file). The
# longest groups go first, so no worker is left with one at the end.
FIRST = ("test_docs.py", "test_pool_entry_points.py", "test_robustness_pool.py",
         "test_launcher.py", "test_robustness_power.py", "test_errors.py")


def _schedule(items) -> None:
    for item in items:
        page = item.callspec.params.get("page") if hasattr(item, "callspec") else None
        group = item.path.name + (f":{page}" if item.path.name == "test_docs.py" and page else "")
        item.add_marker(pytest.mark.xdist_group(group))
    rank = {name: i for i, name in enumerate(FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(FIRST)))
