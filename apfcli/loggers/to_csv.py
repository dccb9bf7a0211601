"""logger=csv: plain CSV files in the job's directory, readable by anything (docs/tracking.md).

`<job>/csv/metrics.csv`: one row per step, `step` then every step metric (record.py's
names; empty where a series has no value at that step, as the evaluation series between
evaluations); `final.csv`: one row per run metric — mean, ci95_lo, ci95_hi, n, then each
seed; `params.csv`: `key,value` for the flattened config. The sweep directory is the
experiment; `apf-report` gathers every job into results.parquet and episodes.parquet.
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass

import numpy as np

from ..atomic import atomic_write_bytes
from .registry import backend


@dataclass
class CsvOptions:
    """conf/logger/csv.yaml."""

    every: int = 1  # log the mean of each block of `every` episodes (1: every episode)
    per_seed: bool = True  # also each seed's series (jobs of several seeds)


def _csv(rows) -> bytes:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue().encode()


def _num(v) -> str:
    return "" if v is None else repr(float(v))


@backend("csv", CsvOptions)
def write_csv(rec, opts: CsvOptions) -> str:
    """Write metrics.csv, final.csv and params.csv into <job>/csv/."""
    out = rec.context.job_dir / "csv"
    series = rec.series(opts.every, opts.per_seed)
    steps = np.unique(np.concatenate([s.steps for s in series]))
    table = np.full((len(steps), len(series)), np.nan)
    for j, s in enumerate(series):
        table[np.searchsorted(steps, s.steps), j] = s.values
    text = np.where(np.isnan(table), "", table.astype(str).astype(object))
    rows = [["step", *(s.name for s in series)]]
    rows += [[str(st), *r] for st, r in zip(steps.tolist(), text.tolist())]
    atomic_write_bytes(out / "metrics.csv", _csv(rows), sync=False)
    by_seed = opts.per_seed and len(rec.seeds) > 1
    head = ["metric", "mean", "ci95_lo", "ci95_hi", "n"] + (
        [f"seed_{sd}" for sd in rec.seeds] if by_seed else [])
    final = [head]
    for name, m in rec.metrics.items():
        lo, hi = (m.get("ci95") or [None, None])[:2]
        row = [name, _num(m.get("mean")), _num(lo), _num(hi), str(m.get("n", ""))]
        final.append(row + ([_num(v) for v in m.get("per_seed") or []] if by_seed else []))
    atomic_write_bytes(out / "final.csv", _csv(final), sync=False)
    params = [["key", "value"]] + [[k, str(v)] for k, v in rec.params().items()]
    atomic_write_bytes(out / "params.csv", _csv(params), sync=False)
    return str(out)
