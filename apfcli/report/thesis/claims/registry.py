"""The registry of claim rules: claim id -> `(ctx, claim) -> Verdict`."""
from __future__ import annotations

from typing import Callable

from ..context import ThesisContext, Verdict

Rule = Callable[[ThesisContext, dict], Verdict]
CLAIMS: dict[str, Rule] = {}


def claim(claim_id: str):
    """Register the decorated rule as the test of the data file's claim `claim_id`."""
    def register(fn: Rule) -> Rule:
        if claim_id in CLAIMS:
            raise ValueError(f"claim {claim_id!r} is registered twice")
        CLAIMS[claim_id] = fn
        return fn
    return register
