"""What the thesis comparison works on: the preset sweeps, the thesis' data, verdicts.

`ThesisContext` loads the preset sweeps under a root (conf/experiment/*.yaml) and the
thesis' own numbers and claims (data.yaml beside this module); a claim rule returns a
`Verdict`. The helpers here are what several rules share: interval comparisons, trends,
the setup-2/3 κ jobs and their greedy paths.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Optional, Sequence

from ...measure.stats import spearman
from ..jobs import Job, ReportError, find_job, load_jobs
from ..numbers import above, fci
from ..sections.tau_q import tau_q_grid

PRESETS = ("table7_1", "table7_2", "kappa_tradeoff", "setup2", "setup3")


def load_thesis() -> dict[str, Any]:
    """The thesis' own numbers and claims (data.yaml beside this module)."""
    import yaml

    text = resources.files(__package__).joinpath("data.yaml").read_text(encoding="utf-8")
    return yaml.safe_load(text)


@dataclass
class Verdict:
    """A claim's verdict, the rule that decided it, the numbers, and why it is not `holds`."""

    verdict: str  # holds | does not hold | unclear | not run
    rule: str
    numbers: str
    note: str = ""  # what decided a verdict other than "holds"


def three_way(ok: bool, bad: bool) -> str:
    """holds / does not hold / unclear from the two conditions."""
    return "holds" if ok else ("does not hold" if bad else "unclear")


def ci_order_text(name_a, a, name_b, b) -> str:
    """`a m ± h vs b m ± h`."""
    return f"{name_a} {fci(a)} vs {name_b} {fci(b)}"


class ThesisContext:
    """The preset sweeps under a root, and the thesis' data."""

    def __init__(self, root: Path, thesis: dict[str, Any]):
        self.root = root
        self.thesis = thesis
        self.jobs: dict[str, list[Job]] = {}
        self.missing: list[str] = []
        for name in PRESETS:
            d = root / name
            try:
                self.jobs[name] = load_jobs([d], quiet=False)
            except ReportError:
                self.missing.append(name)
                self.jobs[name] = []

    def t71(self) -> dict[str, Optional[Job]]:
        """Table 7.1's rows: row key -> its job (None if it did not run)."""
        return {r["key"]: find_job(self.jobs["table7_1"], r["match"])
                for r in self.thesis["table7_1"]["rows"]}


def all_ran(*jobs) -> bool:
    """Did every one of these jobs run?"""
    return all(j is not None for j in jobs)


NOT_RUN = Verdict("not run", "", "the preset's runs are missing")


def label71(ctx, key) -> str:
    """Table 7.1's label of a row key."""
    for r in ctx.thesis["table7_1"]["rows"]:
        if r["key"] == key:
            return r["label"]
    return key


class Comparisons:
    """Interval comparisons "a above b" that a claim needs; collects the ones that fail."""

    def __init__(self):
        self.res: list[Optional[bool]] = []
        self.overlap: list[str] = []
        self.reversed: list[str] = []

    def need(self, name_a: str, a: dict, name_b: str, b: dict, what: str = "") -> None:
        """Require a's interval to lie above b's."""
        r = above(a, b)
        self.res.append(r)
        txt = f"{what + ': ' if what else ''}{name_a} {fci(a)} vs {name_b} {fci(b)}"
        if r is None:
            self.overlap.append(txt)
        elif r is False:
            self.reversed.append(txt)

    def verdict(self) -> str:
        """holds if every comparison holds, does not hold if one is reversed, else unclear."""
        return three_way(all(r is True for r in self.res), any(r is False for r in self.res))

    def note(self) -> str:
        """The comparisons that did not hold, as text."""
        out = []
        if self.reversed:
            out.append("the other way round: " + "; ".join(self.reversed))
        if self.overlap:
            out.append("intervals overlap: " + "; ".join(self.overlap))
        return ". ".join(out)


def rows71(ctx: ThesisContext, metric: str) -> str:
    """A metric over Table 7.1's rows, as text."""
    return "; ".join(f"{label71(ctx, k)} {fci(j.metric(metric))}" for k, j in ctx.t71().items() if j)


def trend(xs: Sequence[float], ms: Sequence[dict], up: bool) -> tuple[str, str]:
    """Does the metric rise (up=True) or fall with x? (verdict, numbers)."""
    means = [m["mean"] for m in ms]
    rho = spearman(xs, means)
    end = above(ms[-1], ms[0])  # largest x vs smallest x
    want = end is True if up else end is False
    against = end is False if up else end is True
    sgn = rho if up else -rho
    if not math.isnan(rho) and sgn >= 0.7 and want:
        v = "holds"
    elif against or (not math.isnan(rho) and sgn <= 0):
        v = "does not hold"
    else:
        v = "unclear"
    rev = [f"{xs[i]:g}→{xs[i + 1]:g}" for i in range(len(xs) - 1)
           if above(ms[i + 1], ms[i]) is (not up)]
    return v, (f"Spearman ρ = {rho:.2f}; x = {xs[0]:g}: {fci(ms[0])}, x = {xs[-1]:g}: "
               f"{fci(ms[-1])}; steps between neighbours against the trend with non-overlapping "
               f"intervals: {', '.join(rev) or 'none'}")


TREND_RULE = ("holds if Spearman's rank correlation between the parameter and the mean is at "
              "least 0.7 in the claimed direction and the intervals at the smallest and largest "
              "parameter do not overlap, in that direction; does not hold if the correlation has "
              "the wrong sign (or is 0) or the end intervals are ordered the other way; else unclear")


def t72_cells(ctx: ThesisContext):
    """The Table 7.2 preset's τ × q grid."""
    jobs = [j for j in ctx.jobs["table7_2"]]
    return tau_q_grid(jobs) if jobs else ([], [], {})


def kappa_job(ctx, preset, kappa) -> Optional[Job]:
    """The level-1 job of a preset at κ, or None."""
    return find_job(ctx.jobs[preset], {"level": "1", "kappa": kappa})


def greedy_traces_of(j: Job) -> list[dict]:
    """The job's greedy traces, one per seed."""
    return j.summary.get("greedy_trace") or []


def passes_through(trace: dict, cell: Sequence[int]) -> bool:
    """Does the greedy trace pass through `cell`?"""
    return any(list(c) == list(cell) for c in trace.get("cells") or [])


def route(trace: dict, gap: Sequence[int]) -> str:
    """How a greedy path crosses the barrier row of setup 3: "gap" (through the gap cell),
    "around" (the row, elsewhere: past a cluster's end) or "none" (it never crosses)."""
    cells = trace.get("cells") or []
    if any(list(c) == list(gap) for c in cells):
        return "gap"
    if any(c[1] == gap[1] for c in cells):
        return "around"
    return "none"
