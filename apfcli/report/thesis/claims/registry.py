"""The registry of claim rules: claim id -> `(ctx, claim) -> Verdict`, with the kinds of test
each decides by (`DESIGNS`, for the power of a study: apfcli/report/thesis/effects.py); and of
the same rules in point form on the thesis' own numbers: claim id -> `(thesis data, claim)
-> (holds?, text)`."""
from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any

from ....registry import Registry, first_line
from ..context import NOT_RUN, NoData, NotRun, ThesisContext, Verdict, effect_from_tests
from ..effects import KINDS
from ..series import NO_DATA

Rule = Callable[[ThesisContext, dict], Verdict]
ThesisCheck = Callable[[dict[str, Any], dict], tuple[bool, str]]
# each module of apfcli.report.thesis.claims registers the rules of the claims it reads
CLAIMS: Registry[Rule] = Registry(
    "claim", columns=(("rule", lambda f: f"{f.__module__.rpartition('.')[2]}.{f.__name__}"),
                      ("summary", first_line)),
    package="apfcli.report.thesis.claims", skip=("registry",))
# claim id -> the kinds of test its rule decides by (claim(..., tests=...))
DESIGNS: Registry[tuple[str, ...]] = Registry("claim design")
THESIS_CHECKS: Registry[ThesisCheck] = Registry("thesis check")


def claim(claim_id: str, tests: Sequence[str] = ()):
    """Register the decorated rule as the test of the data file's claim `claim_id`; `tests`:
    the kinds of test it decides by (effects.KINDS). A verdict whose rule sets no effect of
    its own gets its weakest test's (context.effect_from_tests); a rule that finds a run
    missing (context.NotRun) is "not run", one without per-episode data (NoData) "unclear"."""
    bad = [t for t in tests if t not in KINDS]
    if bad:
        raise ValueError(f"claim {claim_id!r}: unknown test kind {bad[0]!r} (one of {KINDS})")

    def register(fn: Rule) -> Rule:
        @functools.wraps(fn)
        def rule(ctx: ThesisContext, c: dict) -> Verdict:
            try:
                return effect_from_tests(fn(ctx, c))
            except NotRun:
                return NOT_RUN
            except NoData:
                return Verdict("unclear", "", NO_DATA)
        CLAIMS.add(claim_id, rule)  # refuses an id registered twice
        DESIGNS.add(claim_id, tuple(tests))
        return rule
    return register


def on_thesis(claim_id: str):
    """Register the decorated function as claim `claim_id`'s rule applied to the thesis' own
    numbers (Tables 7.1 and 7.2 of data.yaml: one value per cell, so the rule's comparisons
    without their tests): `(thesis, claim) -> (holds, the numbers it read)`."""
    def register(fn: ThesisCheck) -> ThesisCheck:
        return THESIS_CHECKS.add(claim_id, fn)
    return register
