"""A sweep as two tidy tables for pandas: results.parquet and episodes.parquet (docs/tracking.md).

`results`: one row per job × seed × run metric (docs/model.md §7) — `job`, `setup`, `level`,
every swept key, `seed`, `metric`, `value`. `episodes`: one row per job × seed × episode —
the same key columns, `seed`, `episode` (1, 2, ...), every per-episode field of
episodes.npz, and `d1` / `d_qstar` at the ε = 0 evaluation episodes (empty elsewhere).

    r = pd.read_parquet("results.parquet")
    r[r.metric == "safmet"].groupby("kappa").value.agg(["mean", "sem"])

Parquet needs pyarrow (the `tidy` extra); without it the same tables are written as
results.csv and episodes.csv. A key column holds numbers where every job's value is a
number, else text; a metric a seed does not have (first_goal_episode of a seed that never
reached the goal) is empty.
"""
from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_write_bytes
from ..learn.records import FIELDS
from .jobs import Job

FIXED = ("setup", "level")  # always columns, so tables of several sweeps concatenate
EVAL_SERIES = (("d1", 2), ("d_qstar", 1))  # value i sits at episode (i + first) * eval_every


def key_columns(jobs: Sequence[Job], swept: Sequence[str]) -> dict[str, list[Any]]:
    """One value per job of `job`, setup, level and every swept key."""
    keys = list(FIXED) + [k for k in swept if k not in FIXED]
    cols: dict[str, list[Any]] = {"job": [j.name for j in jobs]}
    for k in keys:
        vals = [j.get(k) for j in jobs]
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals
                      if v is not None)
        cols[k] = vals if numeric else [None if v is None else str(v) for v in vals]
    return cols


def results_table(jobs: Sequence[Job], swept: Sequence[str]) -> dict[str, list[Any]]:
    """Long form: one row per job × seed × metric."""
    keys = key_columns(jobs, swept)
    out: dict[str, list[Any]] = {k: [] for k in [*keys, "seed", "metric", "value"]}
    for i, j in enumerate(jobs):
        for name, m in j.summary["metrics"].items():
            per_seed = list(m.get("per_seed") or [])
            for sd, v in zip(j.seeds, per_seed):
                for k in keys:
                    out[k].append(keys[k][i])
                out["seed"].append(int(sd))
                out["metric"].append(name)
                out["value"].append(None if v is None else float(v))
    return out


def episodes_table(jobs: Sequence[Job], swept: Sequence[str]) -> dict[str, Any]:
    """One row per job × seed × episode: the per-episode series as numpy columns."""
    keys = key_columns(jobs, swept)
    parts: list[dict[str, Any]] = []
    for i, j in enumerate(jobs):
        ep = j.episodes()
        if not ep or FIELDS[0] not in ep:
            continue
        n_seeds, n_ep = np.asarray(ep[FIELDS[0]]).shape
        seeds = j.seeds or list(range(n_seeds))
        part: dict[str, Any] = {k: [keys[k][i]] * (n_seeds * n_ep) for k in keys}
        part["seed"] = np.repeat(np.asarray(seeds, np.int64), n_ep)
        part["episode"] = np.tile(np.arange(1, n_ep + 1, dtype=np.int64), n_seeds)
        for f in FIELDS:
            part[f] = np.asarray(ep[f], np.float64).reshape(-1)
        every = int(j.get("eval_every") or 100)
        for name, first in EVAL_SERIES:
            col = np.full((n_seeds, n_ep), np.nan)
            vals = np.asarray(ep.get(name, np.zeros((n_seeds, 0))), np.float64)
            at = (np.arange(vals.shape[1]) + first) * every - 1
            ok = at < n_ep
            col[:, at[ok]] = vals[:, ok]
            part[name] = col.reshape(-1)
        parts.append(part)
    cols = [*keys, "seed", "episode", *FIELDS, *(n for n, _ in EVAL_SERIES)]
    if not parts:
        return {c: [] for c in cols}
    return {c: (np.concatenate([p[c] for p in parts]) if isinstance(parts[0][c], np.ndarray)
                else [v for p in parts for v in p[c]]) for c in cols}


def _parquet(table: dict[str, Any], meta: dict[str, str]) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    t = pa.table({k: (pa.array(v) if not isinstance(v, np.ndarray) else v) for k, v in table.items()})
    t = t.replace_schema_metadata({**(t.schema.metadata or {}), **meta})
    buf = io.BytesIO()
    pq.write_table(t, buf)
    return buf.getvalue()


def _csv(table: dict[str, Any]) -> bytes:
    cols = list(table)
    n = len(table[cols[0]]) if cols else 0

    def cell(v):
        if v is None or (isinstance(v, float) and np.isnan(v)):
            return ""
        return repr(v) if isinstance(v, float) else str(v)
    text = {c: (np.asarray(table[c]).tolist()) for c in cols}
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    w.writerows([cell(text[c][r]) for c in cols] for r in range(n))
    return buf.getvalue().encode()


def have_pyarrow() -> bool:
    """Can the tables be written as Parquet?"""
    try:
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


def write_tidy(jobs: Sequence[Job], swept: Sequence[str], out: Path) -> list[Path]:
    """Write OUT/results.parquet and OUT/episodes.parquet (.csv without pyarrow)."""
    out = Path(out)
    parquet = have_pyarrow()
    meta = {"apf.swept": json.dumps(list(swept)), "apf.jobs": json.dumps([str(j.path) for j in jobs])}
    written = []
    for name, table in (("results", results_table(jobs, swept)),
                        ("episodes", episodes_table(jobs, swept))):
        path = out / f"{name}.{'parquet' if parquet else 'csv'}"
        atomic_write_bytes(path, _parquet(table, meta) if parquet else _csv(table))
        (out / f"{name}.{'csv' if parquet else 'parquet'}").unlink(missing_ok=True)
        written.append(path)
    return written
