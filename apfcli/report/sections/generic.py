"""The table of every run: every swept key against every run metric (report.md, table.csv)."""
from __future__ import annotations

import csv
import io
from collections.abc import Sequence

from ...measure.metrics import RUN_METRICS
from ..jobs import KEY_ORDER, Job, fmt_value
from ..numbers import fmt_ci
from ..render import md_table, rich_table
from .base import Section

CONSOLE_METRICS = ("r_avg", "safmet", "goal_rate", "goal_rate_last500",
                   "obstacle_hits_per_episode", "max_obstacle_speed_100", "greedy_reaches_goal")


def metric_names(jobs: Sequence[Job]) -> list[str]:
    """Every run metric some job has, RUN_METRICS first."""
    names = list(RUN_METRICS)
    for j in jobs:
        names += [n for n in j.summary.get("metrics", {}) if n not in names]
    return [n for n in names if any(n in j.summary.get("metrics", {}) for j in jobs)]


def generic_section(jobs: Sequence[Job], swept: Sequence[str], metrics: Sequence[str]) -> Section:
    """The table of every job: swept keys and every metric (report.md; the console shows a few)."""
    extra = [] if "seeds" in swept else ["seeds"]
    ident = lambda j: [j.name] + [fmt_value(j.get(k)) for k in swept] + (  # noqa: E731
        [str(len(j.seeds))] if extra else [])
    headers = ["job"] + list(swept) + extra + list(metrics)
    rows = [ident(j) + [fmt_ci(j.metric(m)) for m in metrics] for j in jobs]
    md = ("### All runs: every swept key against every run metric\n\n" +
          md_table(headers, rows, "l" * (len(swept) + 1)))
    cm = [m for m in CONSOLE_METRICS if m in metrics]
    ch = ["job"] + list(swept) + extra + cm
    crow = [ident(j) + [fmt_ci(j.metric(m)) for m in cm] for j in jobs]
    return Section("generic", "All runs", md, [rich_table("All runs (every metric: report.md, "
                                                          "table.csv)", ch, crow)])


def table_csv(jobs: Sequence[Job], swept: Sequence[str], metrics: Sequence[str]) -> str:
    """One row per job: its directory, the identifying and swept keys, and for every metric
    its mean, 95% interval and number of seeds (full precision, empty where undefined)."""
    ident = list(dict.fromkeys(list(KEY_ORDER) + list(swept) + ["seed", "seeds", "episodes"]))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["job", "path"] + ident +
               [f"{m}.{p}" for m in metrics for p in ("mean", "ci_lo", "ci_hi", "n")])
    v = lambda x: "" if x is None else (repr(float(x)) if isinstance(x, float) else x)  # noqa: E731
    for j in jobs:
        row = [j.name, str(j.path)] + [v(j.get(k)) for k in ident]
        for m in metrics:
            mm = j.metric(m)
            lo, hi = (mm.get("ci95") or [None, None])[:2]
            row += [v(mm.get("mean")), v(lo), v(hi), mm.get("n", "")]
        w.writerow(row)
    return buf.getvalue()
