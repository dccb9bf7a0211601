"""What every logger logs of one job, and under which names (docs/model.md §7, §8).

A `JobRecord` holds a finished job as plain data: who it is (`JobContext`: the experiment
it belongs to, its run name, its directory), its resolved config, its per-episode series
(seeds, episodes), its d1 and d(Q, Q*) per evaluation episode, the run metrics of its
summary.json and the figures it drew. The names are the same in every backend:

    episode/<field>              mean over the seeds, at step = episode (1, 2, ...)
    episode/<field>/seed_<s>     one seed (only when the job has more than one)
    eval/d1, eval/d_qstar        at the episode of each ε = 0 evaluation (+ /seed_<s>)
    final/<metric>               summary.json's mean, at step = the last episode
    final/<metric>/ci95_lo, /ci95_hi, /seed_<s>

`every = N` logs the mean of each block of N episodes at the block's last episode (the
thesis draws 100-episode means, docs/model.md §7), so a backend that is slow per point
logs fewer points; the evaluation series are never thinned.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..learn.records import COLUMN, FIELDS

# the run directory's summary (apfcli.run.rundir.SUMMARY; this package sits below rundir)
SUMMARY = "summary.json"
# config keys that are about the tool, not the run: not logged as parameters
NOT_PARAMS = ("logger",)
# overrides left out of a run's name: they do not tell one job of a sweep from another
NAME_SKIPS = ("logger", "hydra", "progress", "resume", "plots")


@dataclass
class JobContext:
    """Where a job belongs: one experiment (group) per sweep, one run per job."""

    job_dir: Path
    experiment: str  # the sweep directory; "apf" for a single run
    run_name: str  # "<job number>: <the overrides that set it apart>", or the run directory's name
    job_num: int | None = None
    sweep_dir: str | None = None
    overrides: list[str] = field(default_factory=list)


@dataclass
class Series:
    """One step metric: values at steps (episode numbers)."""

    name: str
    steps: np.ndarray  # int, 1-based episode numbers
    values: np.ndarray  # float


@dataclass
class JobRecord:
    """A finished job as plain data, what every backend logs."""

    context: JobContext
    config: dict[str, Any]  # resolved, without NOT_PARAMS
    seeds: list[int]
    fields: dict[str, np.ndarray]  # FIELDS name -> (seeds, episodes)
    d1: np.ndarray  # (seeds, n_eval - 1)
    d_qstar: np.ndarray  # (seeds, n_eval)
    eval_every: int
    metrics: dict[str, dict[str, Any]]  # summary.json's: mean, ci95, per_seed, n
    figures: list[Path]
    summary_path: Path

    @property
    def episodes(self) -> int:
        return int(self.fields[FIELDS[0]].shape[1])

    def params(self) -> dict[str, Any]:
        """The config flattened: `setup`, `level`, ... (a group's choice), `kappa`, ...,
        `potential.table.0`; lists and None as JSON text; every value a str, number or bool."""
        out: dict[str, Any] = {}

        def walk(node, key):
            if isinstance(node, dict):
                for k, v in node.items():
                    if key and k == "name":  # a group's choice is the group's value
                        out[key] = v
                    else:
                        walk(v, f"{key}.{k}" if key else str(k))
            elif isinstance(node, (str, bool, int, float)):
                out[key] = node
            else:
                out[key] = json.dumps(node)
        walk(self.config, "")
        return out

    def tags(self) -> dict[str, str]:
        """Where the job is: directories, job number, its overrides."""
        c = self.context
        t = {"apf.job_dir": str(c.job_dir.resolve()), "apf.overrides": " ".join(c.overrides),
             "apf.setup": str(self.config["setup"]["name"]),
             "apf.level": str(self.config["level"]["name"])}
        if c.sweep_dir is not None:
            t["apf.sweep_dir"] = c.sweep_dir
            t["apf.job_num"] = str(c.job_num)
        return t

    def series(self, every: int = 1, per_seed: bool = True) -> list[Series]:
        """Every step metric (module docstring): the per-episode fields, then d1 and d(Q, Q*)."""
        ends = np.arange(every, self.episodes + 1, every)
        if len(ends) == 0 or ends[-1] != self.episodes:
            ends = np.append(ends, self.episodes)
        starts = np.concatenate([[0], ends[:-1]])
        by_seed = per_seed and len(self.seeds) > 1
        out = []
        for name in FIELDS:
            x = np.asarray(self.fields[name], float)
            blocks = np.add.reduceat(x, starts, axis=1) / (ends - starts)
            out.append(Series(f"episode/{name}", ends, blocks.mean(axis=0)))
            if by_seed:
                out += [Series(f"episode/{name}/seed_{sd}", ends, blocks[i])
                        for i, sd in enumerate(self.seeds)]
        for name, arr, first in (("d1", self.d1, 2), ("d_qstar", self.d_qstar, 1)):
            arr = np.asarray(arr, float)
            if arr.ndim != 2 or arr.shape[1] == 0:
                continue
            steps = (np.arange(arr.shape[1]) + first) * self.eval_every
            out.append(Series(f"eval/{name}", steps, arr.mean(axis=0)))
            if by_seed:
                out += [Series(f"eval/{name}/seed_{sd}", steps, arr[i])
                        for i, sd in enumerate(self.seeds)]
        return out

    def finals(self, per_seed: bool = True) -> dict[str, float]:
        """summary.json's metrics: final/<metric> and its interval (and seeds); None left out."""
        out: dict[str, float] = {}
        by_seed = per_seed and len(self.seeds) > 1
        for name, m in self.metrics.items():
            key = f"final/{name}"
            lo, hi = (m.get("ci95") or [None, None])[:2]
            vals = {key: m.get("mean"), f"{key}/ci95_lo": lo, f"{key}/ci95_hi": hi}
            if by_seed:
                vals.update({f"{key}/seed_{sd}": v
                             for sd, v in zip(self.seeds, m.get("per_seed") or [])})
            out.update({k: float(v) for k, v in vals.items()
                        if isinstance(v, (int, float)) and np.isfinite(v)})
        return out


def record_of(run: Any, job_dir: Path, context: JobContext) -> JobRecord:
    """A Run that was just written to job_dir (its summary.json lists the figures)."""
    job_dir = Path(job_dir)
    summary = json.loads((job_dir / SUMMARY).read_text())
    results = run.results
    figures = [job_dir / f for f in summary.get("files", []) if str(f).endswith(".png")]
    return JobRecord(
        context=context,
        config={k: v for k, v in summary["config"].items() if k not in NOT_PARAMS},
        seeds=[int(s) for s in summary["seeds"]],
        fields={name: np.stack([r.records[:, COLUMN[name]] for r in results]) for name in FIELDS},
        d1=np.stack([np.asarray(r.d1, float) for r in results]),
        d_qstar=np.stack([np.asarray(r.d_qstar, float) for r in results]),
        eval_every=int(summary["config"]["eval_every"]),
        metrics=summary["metrics"], figures=figures, summary_path=job_dir / SUMMARY)


def describe() -> str:
    """The names every logger uses, as a Markdown table (docs/tracking.md)."""
    from ..measure.metrics import RUN_METRICS

    rows = [("parameters", "the resolved config, flattened: `setup`, `level`, `potential`, "
             "`reward`, `epsilon` (the group choices), " + ", ".join(
                 f"`{k}`" for k in ("kappa", "q", "tau", "alpha", "gamma", "episodes",
                                    "seeds", "seed")) + ", ..., `potential.table.0`, "
             "`setup.map` (JSON); not `logger`"),
            ("tags", "`apf.job_dir`, `apf.sweep_dir`, `apf.job_num`, `apf.overrides`, "
             "`apf.setup`, `apf.level`"),
            ("step metrics, step = episode", ", ".join(f"`episode/{f}`" for f in FIELDS)
             + ": the mean over the seeds; `…/seed_<s>` each seed (a job of several seeds)"),
            ("step metrics, step = evaluation episode", "`eval/d1`, `eval/d_qstar` "
             "(and `…/seed_<s>`): d1 between consecutive ε = 0 episodes, mean \\|Q − Q*\\|"),
            ("final metrics, step = last episode", "`final/<metric>`, `final/<metric>/ci95_lo`, "
             "`final/<metric>/ci95_hi` (and `…/seed_<s>`) for every metric of summary.json: "
             + ", ".join(f"`{m}`" for m in RUN_METRICS)),
            ("files", "the run's figures (`figures/*.png`): MLflow artifacts (with "
             "`summary.json`), TensorBoard and W&B images; CSV leaves them in the run directory")]
    lines = ["| what | names |", "|---|---|"] + [f"| {a} | {b} |" for a, b in rows]
    return "\n".join(lines) + "\n"
