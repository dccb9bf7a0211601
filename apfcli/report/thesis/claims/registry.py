"""The registry of claim rules: claim id -> `(ctx, claim) -> Verdict`, with the kinds of test
each decides by (`DESIGNS`, for the power of a study: apfcli/report/thesis/effects.py); and of
the same rules in point form on the thesis' own numbers: claim id -> `(thesis data, claim)
-> (holds?, text)`."""
from __future__ import annotations

import functools
from typing import Any, Callable, Sequence

from ..context import ThesisContext, Verdict, effect_from_tests
from ..effects import KINDS

Rule = Callable[[ThesisContext, dict], Verdict]
ThesisCheck = Callable[[dict[str, Any], dict], tuple[bool, str]]
CLAIMS: dict[str, Rule] = {}
DESIGNS: dict[str, tuple[str, ...]] = {}
THESIS_CHECKS: dict[str, ThesisCheck] = {}


def claim(claim_id: str, tests: Sequence[str] = ()):
    """Register the decorated rule as the test of the data file's claim `claim_id`; `tests`:
    the kinds of test it decides by (effects.KINDS). A verdict whose rule sets no effect of
    its own gets its weakest test's (context.effect_from_tests)."""
    bad = [t for t in tests if t not in KINDS]
    if bad:
        raise ValueError(f"claim {claim_id!r}: unknown test kind {bad[0]!r} (one of {KINDS})")

    def register(fn: Rule) -> Rule:
        if claim_id in CLAIMS:
            raise ValueError(f"claim {claim_id!r} is registered twice")

        @functools.wraps(fn)
        def rule(ctx: ThesisContext, c: dict) -> Verdict:
            return effect_from_tests(fn(ctx, c))
        CLAIMS[claim_id] = rule
        DESIGNS[claim_id] = tuple(tests)
        return rule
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
