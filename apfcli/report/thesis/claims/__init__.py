"""The thesis' claims and the rule that tests each: one registry (`CLAIMS`, `@claim`).

A claim is one entry of the thesis data file (apfcli/report/thesis/data.yaml, `claims:` —
id, quote, section, experiment, params, its basis where a map or the equations decide it,
and what apf knows of why it may fail) and one function registered under the same id,
`(ctx, claim) -> Verdict`, in the module of this package for the preset it reads. Where the
thesis prints numbers the rule can read (Tables 7.1, 7.2), `@on_thesis(id)` registers the
same rule in point form on them: a rule that fails on its own source is wrong
(`rules_failing_on_thesis`). `evaluate_claims` runs every claim of the data file; a test
checks that the data file and the registry name the same claims.
"""
from __future__ import annotations

from typing import Any

from ..context import NOT_RUN, ThesisContext, Verdict
from .registry import CLAIMS, DESIGNS, THESIS_CHECKS, claim, on_thesis

CLAIMS.discover()  # each rule module registers its claims

NA_TEXT = "n/a: the thesis gives no number this rule reads (a figure or its text only)"


def evaluate_claims(ctx: ThesisContext) -> list[tuple[dict, Verdict]]:
    """Every claim of the data file with its verdict, in the data file's order; a "holds"
    whose claim names a basis (data.yaml `basis`: map / equations) carries it."""
    out = []
    for c in ctx.thesis.get("claims", []):
        rule = CLAIMS.get(c["id"])
        if rule is None:
            out.append((c, Verdict("unclear", "", f"no rule for claim id {c['id']!r}")))
            continue
        if not ctx.jobs.get(c.get("experiment", ""), []):
            out.append((c, Verdict(**{**NOT_RUN.__dict__, "tests": []})))
            continue
        v = rule(ctx, c)
        if v.basis == "test" and c.get("basis") and v.verdict == "holds":
            v.basis, v.basis_why = c["basis"], c.get("basis_why", "")
        out.append((c, v))
    return out


def on_thesis_numbers(thesis: dict[str, Any], c: dict,
                      checks: dict | None = None) -> tuple[str, str]:
    """(holds | does not hold | n/a, the numbers read): claim c's rule on the thesis' numbers."""
    fn = (THESIS_CHECKS if checks is None else checks).get(c["id"])
    if fn is None:
        return "n/a", NA_TEXT
    ok, text = fn(thesis, c)
    return ("holds" if ok else "does not hold"), text


def rules_failing_on_thesis(thesis: dict[str, Any], checks: dict | None = None) -> list[str]:
    """The claims whose rule does not hold on the thesis' own numbers: each one a rule that
    contradicts the source it operationalises (`id: numbers`)."""
    out = []
    for c in thesis.get("claims", []):
        status, text = on_thesis_numbers(thesis, c, checks)
        if status == "does not hold":
            out.append(f"{c['id']}: {text}")
    return out


__all__ = ["CLAIMS", "DESIGNS", "THESIS_CHECKS", "claim", "evaluate_claims", "on_thesis",
           "on_thesis_numbers", "rules_failing_on_thesis"]
