"""In-memory runs as the report's Jobs, and each claim judged by its rule from the registry.

The claim rules (apfcli/report/thesis/claims, `CLAIMS`) read a ThesisContext whose
`.jobs[preset]` are report Jobs (summary.json and episodes.npz of a run directory). Here a
Job is made from a Run in memory, with the summary and the arrays that writing its run
directory would give (apfcli/run/rundir.py), so a rule cannot tell the two apart: REPORT.md and
a robustness study use the same rule functions.

A claim's number on a map is its rule's own: the effect, the threshold it is compared
with, the direction, the effect's interval and the p-value of its test (Verdict), the same
numbers REPORT.md prints for the fixed map.
"""
from __future__ import annotations

import traceback
from pathlib import Path
from typing import Any

from ..atomic import finite
from ..report.jobs import Job, flatten
from ..report.thesis.claims import CLAIMS
from ..report.thesis.context import NOT_RUN, ThesisContext, Verdict
from ..report.thesis.effects import finite_number
from ..run.rundir import EPISODES, episodes_arrays, summary_dict


def job_of(run, where: str, name: str, overrides: list[str]) -> Job:
    """The report Job of an in-memory Run: what its run directory would hold."""
    summary = finite(summary_dict(run, {"files": [EPISODES]}))
    j = Job(path=Path(where), summary=summary, overrides=list(overrides),
            flat=flatten(summary["config"]), name=name)
    j._episodes = episodes_arrays(run)
    return j


def judge(ctx: ThesisContext, claim: dict, marks: dict) -> dict[str, Any]:
    """One claim on one map: the rule's verdict, its words, its effect and test.
    A claim parameter named like one of the map's marks (setup 3's `gap`) takes the map's
    cell. A rule that raises gives `unclear`, with the error as its note."""
    c = dict(claim)
    params = dict(c.get("params") or {})
    params.update({k: list(v) for k, v in marks.items() if k in params})
    c["params"] = params
    rule = CLAIMS.get(c["id"])
    if rule is None:
        v = Verdict("unclear", "", f"no rule for claim id {c['id']!r}")
    elif not ctx.jobs.get(c.get("experiment", "")):
        v = NOT_RUN
    else:
        try:
            v = rule(ctx, c)
        except Exception as ex:  # noqa: BLE001 — one odd map must not end a study
            last = traceback.extract_tb(ex.__traceback__)[-1]
            v = Verdict("unclear", "", f"the rule raised {type(ex).__name__}: {ex} "
                        f"({Path(last.filename).name}:{last.lineno})")
    return {"verdict": v.verdict, "rule": v.rule, "numbers": v.numbers, "note": v.note,
            "effect": finite_number(v.effect), "threshold": finite_number(v.threshold), "direction": v.direction,
            "effect_ci": [finite_number(x) for x in v.effect_ci] if v.effect_ci else None,
            "effect_is": v.effect_is, "p_value": finite_number(v.p_value), "test": v.statistic}

