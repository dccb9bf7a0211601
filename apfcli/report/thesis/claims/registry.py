"""The registry of claim rules: claim id -> `(ctx, claim) -> Verdict`; and of the same rules
in point form on the thesis' own numbers: claim id -> `(thesis data, claim) -> (holds?, text)`."""
from __future__ import annotations

from typing import Any, Callable

from ..context import ThesisContext, Verdict

Rule = Callable[[ThesisContext, dict], Verdict]
ThesisCheck = Callable[[dict[str, Any], dict], tuple[bool, str]]
CLAIMS: dict[str, Rule] = {}
THESIS_CHECKS: dict[str, ThesisCheck] = {}


def claim(claim_id: str):
    """Register the decorated rule as the test of the data file's claim `claim_id`."""
    def register(fn: Rule) -> Rule:
        if claim_id in CLAIMS:
            raise ValueError(f"claim {claim_id!r} is registered twice")
        CLAIMS[claim_id] = fn
        return fn
    return register


def on_thesis(claim_id: str):
    """Register the decorated function as claim `claim_id`'s rule applied to the thesis' own
    numbers (Tables 7.1 and 7.2 of data.yaml: one value per cell, so the rule's comparisons
    without their tests): `(thesis, claim) -> (holds, the numbers it read)`."""
    def register(fn: ThesisCheck) -> ThesisCheck:
        if claim_id in THESIS_CHECKS:
            raise ValueError(f"thesis check {claim_id!r} is registered twice")
        THESIS_CHECKS[claim_id] = fn
        return fn
    return register
