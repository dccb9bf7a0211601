"""What the thesis comparison works on: the preset sweeps, the thesis' data, verdicts, tests.

`ThesisContext` loads the preset sweeps under a root (conf/experiment/*.yaml) and the
thesis' own numbers and claims (data.yaml beside this module); a claim rule returns a
`Verdict`. The helpers here are what several rules share: rank comparisons on per-seed
values at the level `ALPHA` (Mann–Whitney between runs, a sign-flip test within one run's
seeds), trends by a rank correlation, the setup-2/3 κ jobs and their greedy paths.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from ...measure.stats import mann_whitney, sign_flip, spearman, spearman_test
from ..jobs import Job, NotVerified, ReportError, find_job, load_jobs
from ..numbers import fmt_ci, fnum, seed_series_metric
from ..sections.tau_q import tau_q_grid
from .effects import cliff, clip_to, effect_range, finite_number, rho_interval, sign_balance

PRESETS = ("table7_1", "table7_2", "kappa_tradeoff", "setup2", "setup3", "table7_2_variants")

ALPHA = 0.05  # the level of every test a claim is decided by


def load_thesis() -> dict[str, Any]:
    """The thesis' own numbers and claims (data.yaml beside this module)."""
    import yaml

    text = resources.files(__package__).joinpath("data.yaml").read_text(encoding="utf-8")
    return yaml.safe_load(text)


@dataclass
class Verdict:
    """A claim's verdict, the rule that decided it, the numbers, and why it is not `holds`;
    `statistic`: what the p-value is where a test decided it, else the measured quantity the
    verdict rests on; the p-value and every single test (`tests`: what, test, statistic,
    p_value)."""

    verdict: str  # holds | does not hold | unclear | not run
    rule: str
    numbers: str
    note: str = ""  # what decided a verdict other than "holds"
    statistic: str = ""
    p_value: float | None = None
    tests: list[dict[str, Any]] = field(default_factory=list)
    # why the verdict is what it is: "test" (the data decided it), "map" (how the map was
    # built or selected), "equations" (the model's algebra, e.g. identical runs); BASES
    basis: str = "test"
    basis_why: str = ""
    # the claim as a number: its effect, the threshold it is compared with and how
    # (DIRECTIONS), the effect's 95% interval where one is known, and what the effect is
    effect: float | None = None
    threshold: float | None = None
    direction: str = ""
    effect_ci: list | None = None
    effect_is: str = ""


# how an effect is compared with its threshold: "above" (>), "at least" (≥), "below" (<),
# "at most" (≤), "equal", "inside ±" (|effect| < threshold)
DIRECTIONS = ("above", "at least", "below", "at most", "equal", "inside ±")


def beyond(effect: float | None, threshold: float | None, direction: str) -> bool | None:
    """Is the effect on the claimed side of its threshold? None if either is missing."""
    if effect is None or threshold is None:
        return None
    e, t = float(effect), float(threshold)
    return {"above": e > t, "at least": e >= t, "below": e < t, "at most": e <= t,
            "equal": abs(e - t) <= 1e-12 * max(1.0, abs(t)), "inside ±": abs(e) < t}[direction]


def with_effect(v: Verdict, effect: Any, threshold: Any, direction: str, ci: Any = None,
                what: str = "") -> Verdict:
    """The verdict with its numeric effect, threshold, direction (and interval) set."""
    assert direction in DIRECTIONS, direction
    v.effect, v.threshold, v.direction = finite_number(effect), finite_number(threshold), direction
    if what:
        v.effect_is = what
    if ci is not None and all(finite_number(x) is not None for x in ci):
        # cut at the values the effect can take (a ratio's interval never below 0)
        v.effect_ci = clip_to([finite_number(ci[0]), finite_number(ci[1])], effect_range(v.effect_is))
    return v


EFFECT_OF_TESTS = ("the weakest comparison's effect, −1 to 1 (Cliff's δ between runs, the sign "
                   "balance of paired seeds, Spearman's ρ for a trend)")


def effect_from_tests(v: Verdict) -> Verdict:
    """A verdict without an effect of its own: the smallest effect of its tests (each must
    hold: an intersection–union claim is as strong as its weakest comparison), threshold 0."""
    if v.effect is not None:
        return v
    have = [t for t in v.tests if finite_number(t.get("effect")) is not None]
    if not have:
        return v
    worst = min(have, key=lambda t: t["effect"])
    return with_effect(v, worst["effect"], 0.0, "above", worst.get("effect_ci"),
                       f"{EFFECT_OF_TESTS}: here {worst.get('what', '')}")


def effect_entry(kind: str, a: Any, b: Any = None, sign: float = 1.0) -> dict[str, Any]:
    """A test's effect: Cliff's δ of a vs b (kind "between"), the sign balance of the paired
    differences a (kind "paired"), or Spearman's ρ a over b points (kind "rho"); `sign` −1
    turns it to the claimed direction."""
    if kind == "between":
        e, lo, hi = cliff(a, b)
    elif kind == "paired":
        e, lo, hi = sign_balance(a)
    else:
        e, lo, hi = rho_interval(a, int(b))
    if e is None:
        return {}
    lo, hi = (lo, hi) if sign > 0 else (-hi, -lo)
    return {"effect": sign * e, "effect_ci": [lo, hi]}


BASES = ("test", "map", "equations")


def by_equations(v: Verdict, why: str) -> Verdict:
    """The verdict, marked as following from the model's equations (`why`), not from a test."""
    v.basis, v.basis_why = "equations", why
    return v


def three_way(ok: bool, bad: bool) -> str:
    """holds / does not hold / unclear from the two conditions."""
    return "holds" if ok else ("does not hold" if bad else "unclear")


def ci_order_text(name_a, a, name_b, b) -> str:
    """`a m ± h vs b m ± h`."""
    return f"{name_a} {fmt_ci(a)} vs {name_b} {fmt_ci(b)}"


def fp(p: float | None) -> str:
    """A p-value as text: 3 significant digits, `< 0.0001` below that."""
    if p is None or (isinstance(p, float) and math.isnan(p)):
        return "—"
    return "< 0.0001" if p < 1e-4 else f"{p:.3g}"


def p_equals(p: float | None) -> str:
    """`p = 0.0123`, or `p < 0.0001`."""
    t = fp(p)
    return f"p {t}" if t.startswith("<") else f"p = {t}"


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
            except NotVerified:  # a sweep that ran but does not verify is no missing one
                raise
            except ReportError:
                self.missing.append(name)
                self.jobs[name] = []

    @classmethod
    def from_jobs(cls, jobs: dict[str, list[Job]], thesis: dict[str, Any] | None = None,
                  root: Path = Path(".")) -> ThesisContext:
        """A context of jobs already in memory (preset -> jobs; presets left out: not run),
        with the thesis' data.yaml unless `thesis` is given."""
        ctx = cls.__new__(cls)
        ctx.root, ctx.thesis = root, thesis if thesis is not None else load_thesis()
        ctx.jobs = {name: list(jobs.get(name, [])) for name in PRESETS}
        ctx.missing = [name for name in PRESETS if not ctx.jobs[name]]
        return ctx

    def table71_jobs(self) -> dict[str, Job | None]:
        """Table 7.1's rows: row key -> its job (None if it did not run)."""
        return {r["key"]: find_job(self.jobs.get("table7_1", []), r["match"])
                for r in self.thesis["table7_1"]["rows"]}

    def table71_ran(self, *keys: str) -> list[Job]:
        """The jobs of these Table 7.1 rows; `NotRun` unless every one ran."""
        rows = self.table71_jobs()
        return [ran(rows.get(k)) for k in keys]


NOT_RUN = Verdict("not run", "", "the preset's runs are missing")


class NotRun(Exception):
    """A run the rule reads did not run: the claim is NOT_RUN (registry.claim catches it)."""


class NoData(Exception):
    """The runs are there, not the per-episode data the rule reads: the claim is unclear
    (series.NO_DATA; registry.claim catches it)."""


def ran(job: Job | None) -> Job:
    """The job; `NotRun` if it did not run."""
    if job is None:
        raise NotRun
    return job


def with_data(x: Any) -> Any:
    """A per-episode measure (series.py); `NoData` where it is missing (None)."""
    if x is None:
        raise NoData
    return x


def label71(ctx, key) -> str:
    """Table 7.1's label of a row key."""
    for r in ctx.thesis["table7_1"]["rows"]:
        if r["key"] == key:
            return r["label"]
    return key


def values(m: Any) -> list[float]:
    """Per-seed values: a metric dict's `per_seed` or a sequence, undefined ones left out."""
    v = m.get("per_seed") or [] if isinstance(m, dict) else list(m)
    return [float(x) for x in v if x is not None and math.isfinite(float(x))]


def mean_text(v: Any) -> str:
    """A metric dict or per-seed values as `mean ± 95% half-width`."""
    return fmt_ci(v) if isinstance(v, dict) else fmt_ci(seed_series_metric(values(v)))


RANK_RULE = f"each by a one-sided Mann–Whitney test on the per-seed values at α = {ALPHA:g}"
PAIRED_RULE = (f"each by a one-sided sign-flip test on the per-seed differences at α = "
               f"{ALPHA:g}")


class Comparisons:
    """The comparisons "a above b" a claim needs, each by a one-sided rank test at `ALPHA`
    on per-seed values: Mann–Whitney between two runs, a sign-flip test on the per-seed
    differences of two quantities of the same seeds (`paired`). The claim holds only if
    every comparison does (an intersection–union test, so no multiplicity correction); it
    does not hold if one is significant the other way round."""

    def __init__(self, alpha: float = ALPHA):
        self.alpha = alpha
        self.res: list[bool | None] = []
        self.tests: list[dict[str, Any]] = []
        self.weak: list[str] = []
        self.reversed: list[str] = []

    def need(self, name_a: str, a: Any, name_b: str, b: Any, what: str = "",
             paired: bool = False) -> bool | None:
        """Require a above b (a, b: metric dicts or per-seed values); True / False (the
        other way round, significantly) / None (neither significant)."""
        if paired:
            pa = a.get("per_seed") if isinstance(a, dict) else list(a)
            pb = b.get("per_seed") if isinstance(b, dict) else list(b)
            d = [x - y for x, y in zip(pa, pb) if x is not None and y is not None]
            stat, p = sign_flip(d, "greater")
            _, p_rev = sign_flip(d, "less")
            kind, sname = "sign-flip (paired, one-sided)", "mean difference"
        else:
            stat, p = mann_whitney(values(a), values(b), "greater")
            _, p_rev = mann_whitney(values(a), values(b), "less")
            kind, sname = "Mann–Whitney (one-sided)", "U"
        r = True if p < self.alpha else (False if p_rev < self.alpha else None)
        self.res.append(r)
        label = f"{what + ': ' if what else ''}{name_a} > {name_b}"
        eff = effect_entry("paired", d) if paired else effect_entry("between", values(a), values(b))
        self.tests.append({"what": label, "test": kind, "statistic": finite_number(stat),
                           "p_value": finite_number(p), **eff})
        txt = (f"{what + ': ' if what else ''}{name_a} {mean_text(a)} vs {name_b} {mean_text(b)} "
               f"({sname} = {fnum(stat)}, {p_equals(p)})")
        if r is None:
            self.weak.append(txt)
        elif r is False:
            self.reversed.append(txt + f", the other way round {p_equals(p_rev)}")
        return r

    def verdict(self) -> str:
        """holds if every comparison holds, does not hold if one is reversed, else unclear."""
        return three_way(bool(self.res) and all(r is True for r in self.res),
                         any(r is False for r in self.res))

    @property
    def p_value(self) -> float | None:
        """The intersection–union test's p-value: the largest single p."""
        ps = [t["p_value"] for t in self.tests if t["p_value"] is not None]
        return max(ps) if ps else None

    def statistic(self) -> str:
        """What `p_value` is."""
        n = len(self.tests)
        return ("one-sided p of the single comparison" if n == 1 else
                f"largest of the {n} one-sided p-values (intersection–union test)")

    def numbers(self) -> str:
        """Every comparison with its means and p-value."""
        return "; ".join(f"{t['what']}: {p_equals(t['p_value'])}" for t in self.tests)

    def note(self) -> str:
        """The comparisons that did not hold, as text."""
        out = []
        if self.reversed:
            out.append("significantly the other way round: " + "; ".join(self.reversed))
        if self.weak:
            out.append(f"not significant at α = {self.alpha:g}: " + "; ".join(self.weak))
        return ". ".join(out)

    def result(self, rule: str, numbers: str, note: str = "") -> Verdict:
        """The claim's Verdict from these comparisons; its effect the weakest comparison's."""
        return effect_from_tests(Verdict(
            self.verdict(), rule, numbers, "; ".join(x for x in (self.note(), note) if x),
            self.statistic(), self.p_value, self.tests))


def against_every_row(ctx: ThesisContext, key: str, label: str, metrics: Sequence[str],
                      above: bool, what: str = "") -> tuple[Comparisons, Job]:
    """Comparisons of Table 7.1's row `key` (named `label`) above (`above`) or below every
    other row that ran, on each metric (named `what`, else the metric), and its job; NotRun
    unless it and one other row ran."""
    rows = ctx.table71_jobs()
    job = ran(rows.get(key))
    others = {k: j for k, j in rows.items() if k != key and j is not None}
    if not others:
        raise NotRun
    cmp = Comparisons()
    for m in metrics:
        for k, j in others.items():
            mine, theirs = (label, job.metric(m)), (label71(ctx, k), j.metric(m))
            cmp.need(*(mine + theirs if above else theirs + mine), what or m)
    return cmp, job


def iu_p(tests: Sequence[dict[str, Any]]) -> float | None:
    """The intersection–union p-value of tests that must all hold: the largest single p."""
    ps = [t["p_value"] for t in tests if t.get("p_value") is not None]
    return max(ps) if ps else None


def shifted_sign_flip(d: Sequence[float], margin: float) -> tuple[float, float, float, float]:
    """Equivalence of per-seed differences `d` to 0 within ± margin, by two one-sided
    sign-flip tests (TOST): (p below +margin, p above −margin, p above +margin, p below
    −margin); inside the band needs the first two, outside it either of the last two."""
    d = [float(x) for x in d]
    return (sign_flip([x - margin for x in d], "less")[1], sign_flip([x + margin for x in d], "greater")[1],
            sign_flip([x - margin for x in d], "greater")[1], sign_flip([x + margin for x in d], "less")[1])


def rows71(ctx: ThesisContext, metric: str, keys: Sequence[str] | None = None) -> str:
    """A metric over Table 7.1's rows (or the given row keys), as text."""
    return "; ".join(f"{label71(ctx, k)} {fmt_ci(j.metric(metric))}" for k, j in ctx.table71_jobs().items()
                     if j and (keys is None or k in keys))


TREND_RULE = (f"Spearman's ρ between the parameter and the per-seed values (every seed of every "
              f"distinct run; runs that are bit-identical count once) with a one-sided "
              f"permutation p-value, and a one-sided Mann–Whitney test between the smallest and "
              f"the largest parameter; holds if both are significant at α = {ALPHA:g} in the "
              f"claimed direction; does not hold if either is significant the other way; else "
              f"unclear")


def trend(xs: Sequence[float], ms: Sequence[Any], up: bool) -> tuple[str, str, list[dict]]:
    """Does the metric rise (up=True) or fall with x? (verdict, numbers, tests), by
    TREND_RULE; ms: one metric dict (or per-seed values) per x."""
    px = [x for x, m in zip(xs, ms) for _ in values(m)]
    py = [v for m in ms for v in values(m)]
    want, other = ("greater", "less") if up else ("less", "greater")
    rho, p = spearman_test(px, py, want)
    _, p_rev = spearman_test(px, py, other)
    u, p_end = mann_whitney(values(ms[-1]), values(ms[0]), want)
    _, p_end_rev = mann_whitney(values(ms[-1]), values(ms[0]), other)
    sig = lambda q: q is not None and not math.isnan(q) and q < ALPHA  # noqa: E731
    v = three_way(sig(p) and sig(p_end), sig(p_rev) or sig(p_end_rev))
    means = [seed_series_metric(values(m))["mean"] for m in ms]
    rho_m = spearman(xs, means) if len(xs) > 1 else float("nan")
    s = 1.0 if up else -1.0
    tests = [{"what": f"Spearman ρ, parameter vs per-seed value ({'rises' if up else 'falls'})",
              "test": "permutation (one-sided)", "statistic": finite_number(rho), "p_value": finite_number(p),
              **effect_entry("rho", finite_number(rho), len(px), s)},
             {"what": f"x = {xs[-1]:g} {'>' if up else '<'} x = {xs[0]:g}",
              "test": "Mann–Whitney (one-sided)", "statistic": finite_number(u), "p_value": finite_number(p_end),
              **effect_entry("between", values(ms[-1]), values(ms[0]), s)}]
    return v, (f"ρ = {rho:.2f} over {len(px)} seed values ({p_equals(p)}; of the means: "
               f"{rho_m:.2f}); x = {xs[0]:g}: {mean_text(ms[0])}, x = {xs[-1]:g}: "
               f"{mean_text(ms[-1])} (U = {fnum(u)}, {p_equals(p_end)})"), tests


def t72_cells(ctx: ThesisContext, preset: str = "table7_2", level: str | None = None):
    """A τ × q grid of a preset (the jobs of one level if given): (taus, qs, cells)."""
    jobs = [j for j in ctx.jobs.get(preset, []) if level is None or str(j.get("level")) == level]
    return tau_q_grid(jobs) if jobs else ([], [], {})


def kappa_job(ctx, preset, kappa) -> Job | None:
    """The level-1 job of a preset at κ, or None."""
    return find_job(ctx.jobs.get(preset, []), {"level": "1", "kappa": kappa})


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
