"""The power of a study's design: per claim, the smallest p-value its tests can reach with
the study's seeds, whether that is below α, and the fewest seeds that would be
(apfcli/report/thesis/effects.py; docs/robustness.md, "Power").

A rank test over a few seeds has a floor: a one-sided sign-flip test over 4 paired seeds
cannot go below 1/16, so a claim decided by it is unclear on every map, whatever the data.
A study whose seeds leave every claim below its floor is refused; one that leaves some is
warned about, each such claim named with its smallest p.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..report.thesis.claims import DESIGNS
from ..report.thesis.context import ALPHA
from ..report.thesis.effects import can_decide, design_p, seeds_needed
from ..run.config import ConfigError


def default_seeds() -> int:
    """The study's default seeds (conf/robustness.yaml; the presets' own count, at least what
    every claim's design needs: tests/test_robustness_power.py)."""
    from .plan import shipped_study

    return int(shipped_study().seeds)


def power_of(claims: Sequence[dict], seeds: int, alpha: float = ALPHA) -> dict[str, dict[str, Any]]:
    """Per claim id: its test kinds, the smallest p they reach with `seeds` seeds, whether
    the claim can decide at α, and the fewest seeds with which it could."""
    out = {}
    for c in claims:
        kinds = DESIGNS.get(c["id"], ())
        out[c["id"]] = {"tests": list(kinds), "smallest_p": design_p(kinds, seeds),
                        "decides": can_decide(kinds, seeds, alpha),
                        "seeds_needed": seeds_needed(kinds, alpha)}
    return out


def needed(power: dict[str, dict[str, Any]]) -> int:
    """The fewest seeds with which every claim of the study can decide."""
    return max([p["seeds_needed"] or 1 for p in power.values()] or [1])


def check_seeds(power: dict[str, dict[str, Any]], seeds: int, alpha: float = ALPHA) -> str:
    """'' if every claim can decide with `seeds` seeds; a warning naming those that cannot
    (their smallest p) if some can; ConfigError (one line) if none can."""
    weak = {k: p for k, p in power.items() if not p["decides"]}
    if not weak:
        return ""
    what = ", ".join(f"{k} (smallest p {_p(p['smallest_p'])})" for k, p in weak.items())
    if len(weak) == len(power):
        raise ConfigError(f"seeds: with {seeds} seed(s) no claim of the study can reach α = "
                          f"{alpha:g} (every map would be undecided); give seeds={needed(power)} "
                          f"or more (the default is {default_seeds()})")
    return (f"WARNING: with seeds={seeds}, {len(weak)} of {len(power)} claims can never reach "
            f"α = {alpha:g} and will be undecided on every map: {what}; seeds={needed(power)} "
            "lets every claim decide")


def _p(p) -> str:
    return "—" if p is None else f"{p:.3g}"
