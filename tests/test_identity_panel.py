"""The learning results of a panel of configs are exactly those recorded before (model §10).

tests/identity_panel.py lists the panel (every level, both trainer paths, random starts, the
ε restart, the unusual settings) and records it; a refactoring must leave every per-seed
metric and every array digest as recorded.
"""
from __future__ import annotations

import json

import identity_panel as panel
import pytest

RECORDED = json.loads(panel.DATA.read_text())


def test_the_panel_is_the_recorded_panel():
    assert sorted(RECORDED) == sorted(panel.PANEL)


@pytest.mark.parametrize("name", sorted(panel.PANEL))
def test_same_results_as_recorded(name):
    got = panel.compute(name)
    want = RECORDED[name]
    # every recorded metric exactly as recorded (a metric added since may join them)
    assert {k: got["per_seed"].get(k) for k in want["per_seed"]} == want["per_seed"], name
    assert got["digest"] == want["digest"], name
