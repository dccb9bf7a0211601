"""The thesis' claims and the rule that tests each: one registry (`CLAIMS`, `@claim`).

A claim is one entry of the thesis data file (apfcli/report/thesis/data.yaml, `claims:` —
id, quote, section, experiment, params, and what apf knows of why it may fail) and one
function registered under the same id, `(ctx, claim) -> Verdict`, in the module of this
package for the preset it reads. `evaluate_claims` runs every claim of the data file; a test
checks that the data file and the registry name the same claims.
"""
from __future__ import annotations

import importlib
import pkgutil

from ..context import NOT_RUN, ThesisContext, Verdict
from .registry import CLAIMS, claim

for _m in pkgutil.iter_modules(__path__):  # each rule module registers its claims
    if _m.name != "registry":
        importlib.import_module(f"{__name__}.{_m.name}")


def evaluate_claims(ctx: ThesisContext) -> list[tuple[dict, Verdict]]:
    """Every claim of the data file with its verdict, in the data file's order."""
    out = []
    for c in ctx.thesis.get("claims", []):
        rule = CLAIMS.get(c["id"])
        if rule is None:
            out.append((c, Verdict("unclear", "", f"no rule for claim id {c['id']!r}")))
            continue
        if not ctx.jobs.get(c.get("experiment", ""), []):
            out.append((c, NOT_RUN))
            continue
        out.append((c, rule(ctx, c)))
    return out


__all__ = ["CLAIMS", "claim", "evaluate_claims"]
