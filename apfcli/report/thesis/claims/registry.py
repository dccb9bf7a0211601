"""The registry of claim rules: claim id -> `(ctx, claim) -> Verdict`; and of the same rules
in point form on the thesis' own numbers: claim id -> `(thesis data, claim) -> (holds?, text)`."""
from __future__ import annotations

from typing import Any, Callable

from ....registry import Registry, first_line
from ..context import ThesisContext, Verdict

Rule = Callable[[ThesisContext, dict], Verdict]
ThesisCheck = Callable[[dict[str, Any], dict], tuple[bool, str]]
# each module of apfcli.report.thesis.claims registers the rules of the claims it reads
CLAIMS: Registry[Rule] = Registry(
    "claim", columns=(("rule", lambda f: f"{f.__module__.rpartition('.')[2]}.{f.__name__}"),
                      ("summary", first_line)),
    package="apfcli.report.thesis.claims", skip=("registry",))
THESIS_CHECKS: Registry[ThesisCheck] = Registry("thesis check")


def claim(claim_id: str):
    """Register the decorated rule as the test of the data file's claim `claim_id`."""
    def register(fn: Rule) -> Rule:
        return CLAIMS.add(claim_id, fn)
    return register


def on_thesis(claim_id: str):
    """Register the decorated function as claim `claim_id`'s rule applied to the thesis' own
    numbers (Tables 7.1 and 7.2 of data.yaml: one value per cell, so the rule's comparisons
    without their tests): `(thesis, claim) -> (holds, the numbers it read)`."""
    def register(fn: ThesisCheck) -> ThesisCheck:
        return THESIS_CHECKS.add(claim_id, fn)
    return register
