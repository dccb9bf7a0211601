"""The jobs a report reads (docs/model.md §8): run directories, their summaries, what was swept.

A job is one complete run directory (one Hydra job). `load_jobs` finds them under the
directories given, skipping incomplete ones with a warning; `swept_keys` says which config
keys differ between them; labels name a job by its level and the keys that set it apart.
"""
from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..agent.levels import LEVELS
from ..agent.levels import order as level_order
from ..run.config import NAMED_GROUPS
from ..run.rundir import SUMMARY
from ..run.sweep_dirs import check_sweep_dirs
from ..run.verify import UnverifiedRun, config_disagrees, load_episodes, verify_run
from .numbers import bounded

PROG = "apf-report"


GROUPS = NAMED_GROUPS  # report keys that are a group's choice (its option's name)


KEY_ORDER = ("setup", "level", "kappa", "tau", "q")


class ReportError(Exception):
    """Bad input: one line for stderr."""


class NotVerified(ReportError):
    """A run or sweep directory that does not verify (apfcli/run/verify.py): nothing is reported."""


def warn(msg: str) -> None:
    """A warning line on stderr, prefixed with the program's name."""
    print(f"{PROG}: warning: {msg}", file=sys.stderr, flush=True)


@dataclass
class Job:
    """One complete run directory (one Hydra job)."""

    path: Path
    summary: dict[str, Any]
    overrides: list[str]
    flat: dict[str, Any]
    name: str = ""
    _episodes: Any = field(default=None, repr=False)

    def get(self, key: str) -> Any:
        """A config value by report key: `setup`/`level` are the group choices."""
        if key in GROUPS:
            return self.flat.get(f"{key}.name")
        return self.flat.get(key)

    def metric(self, name: str) -> dict[str, Any]:
        """The summary's metric `name` (mean, ci95, per_seed, n), empty if it is missing;
        with the range of its values (`bounds`, measure.metrics.RANGES) for printing and
        drawing it."""
        m = self.summary.get("metrics", {}).get(name)
        if m is None:
            return {"mean": None, "ci95": [None, None], "per_seed": [], "n": 0}
        return bounded(name, m, {"vmax": self.get("vmax"), "episodes": self.get("episodes"),
                                 "start.random_episodes": self.get("start.random_episodes")},
                       self.optimal_return())

    def optimal_return(self) -> float | None:
        """The optimal episode's return from S (its summary's optimal_return), None without
        one: what the job's returns and rewards cannot exceed (measure.metrics.RANGES)."""
        from ..measure.metrics import optimal_of

        m = self.summary.get("metrics", {}).get("optimal_return") or {}
        return optimal_of(m.get("per_seed"))

    @property
    def seeds(self) -> list[int]:
        return list(self.summary.get("seeds", []))

    def episodes(self) -> dict[str, np.ndarray] | None:
        """episodes.npz as a dict of arrays (seeds, episodes), read from the verified file
        (NotVerified if it changed since load_jobs verified it). A job built in memory (no
        recorded file digests: robustness, tests) has no file to read: None."""
        if self._episodes is None:
            if "file_digests" not in self.summary:
                return None
            try:
                self._episodes = load_episodes(self.path, self.summary)
            except UnverifiedRun as e:
                raise NotVerified(str(e)) from None
        return self._episodes or None


def flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    """A nested config as {dotted key: value}; lists as JSON text."""
    out: dict[str, Any] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(flatten(v, f"{prefix}{k}."))
        return out
    key = prefix[:-1]
    if isinstance(d, list):
        return {key: json.dumps(d, sort_keys=True)}
    return {key: d}


def _numeric_name(p: Path) -> tuple:
    return (0, int(p.name), "") if p.name.isdigit() else (1, 0, p.name)


def _looks_like_job(p: Path) -> bool:
    return (p / SUMMARY).exists() or (p / ".hydra").is_dir()


def _is_sweep_job(p: Path, sweep: Path) -> bool:
    """Was p written by a multirun into a folder named like `sweep`? (.hydra/hydra.yaml
    says so.) What makes a folder without multirun.yaml — a sampling sweeper's (Optuna) —
    a sweep directory, while runs or sweep jobs copied into a shared folder are not."""
    try:
        import yaml

        h = yaml.safe_load((p / ".hydra" / "hydra.yaml").read_text(errors="replace"))["hydra"]
        return h.get("mode") == "MULTIRUN" and \
            Path(str(h["runtime"]["output_dir"])).parent.name == sweep.resolve().name
    except Exception:  # noqa: BLE001 — no readable hydra.yaml: not a sweep job
        return False


def job_dirs(d: Path) -> list[Path]:
    """The run directories of DIR: itself if it is a run, else the jobs of the sweep it
    is. Anything else — a file, an empty folder, a folder that merely holds job
    directories (a shared temporary folder with old runs in it) — is a ReportError, so
    nothing is read from it and nothing written into it."""
    if not d.exists():
        raise ReportError(f"{d}: no such directory")
    if not d.is_dir():
        raise ReportError(f"{d}: not a directory (give a run or multirun directory)")
    if (d / SUMMARY).exists():
        return [d]
    subs = sorted((p for p in d.iterdir() if p.is_dir() and _looks_like_job(p)), key=_numeric_name)
    if (d / "multirun.yaml").exists() or (subs and _is_sweep_job(subs[0], d)):
        return subs
    if (d / ".hydra").is_dir():
        return [d]  # a run that has not written its summary (yet)
    if not any(d.iterdir()):
        raise ReportError(f"{d}: not a run or multirun directory (it is empty)")
    if any((p / "multirun.yaml").exists() for p in d.iterdir() if p.is_dir()):
        raise ReportError(f"{d}: a directory of sweeps, not one; give the sweeps as DIRs (or "
                          "--thesis for the thesis presets' root)")
    held = f"; it holds {len(subs)} run director{'y' if len(subs) == 1 else 'ies'} of no " \
        "sweep: give them as DIRs" if subs else ""
    raise ReportError(f"{d}: not a run or multirun directory (no summary.json, .hydra/ or "
                      f"multirun.yaml){held}")


def _overrides(p: Path) -> list[str]:
    f = p / ".hydra" / "overrides.yaml"
    if not f.exists():
        return []
    try:
        import yaml

        v = yaml.safe_load(f.read_text())
        return [str(x) for x in v] if isinstance(v, list) else []
    except Exception:  # noqa: BLE001 — overrides are informative only
        return []


def load_jobs(dirs: Sequence[Path | str], *, quiet: bool = False) -> list[Job]:
    """Every complete job under `dirs`, each verified (apfcli/run/verify.py); a job without
    summary.json is skipped with a warning (none complete at all is a ReportError, without
    the warnings). One job or sweep that does not verify refuses them all (NotVerified,
    one line naming it): a report is of every run it names or of none."""
    if not dirs:
        raise ReportError("no directory given")
    jobs: list[Job] = []
    warnings: list[str] = []
    bad: list[str] = []
    seen: set[Path] = set()
    n_dirs = 0
    for d in map(Path, dirs):
        subs = job_dirs(d)
        if not subs:
            warnings.append(f"{d}: multirun directory without jobs")
        elif (d / "multirun.yaml").exists():
            try:
                check_sweep_dirs(d, subs)
            except UnverifiedRun as e:
                bad.append(str(e))
        for p in subs:
            rp = p.resolve()
            if rp in seen:
                continue
            seen.add(rp)
            n_dirs += 1
            if not (p / SUMMARY).exists():
                warnings.append(f"skipping incomplete job {p} (no {SUMMARY})")
                continue
            try:
                s = verify_run(p)
                arrays = load_episodes(p, s)  # all of it now: nothing fails once writing began
            except UnverifiedRun as e:
                bad.append(str(e))
                continue
            overrides = _overrides(p)
            other = config_disagrees(s["config"], overrides)
            if other:
                bad.append(f"{p}: holds another job's run: {other}")
                continue
            jobs.append(Job(path=p, summary=s, overrides=overrides, flat=flatten(s["config"]),
                            _episodes=arrays))
    if bad:
        more = f" ({len(bad)} of {n_dirs} job(s) do not verify)" if len(bad) > 1 else ""
        raise NotVerified(f"{bad[0]}{more}; nothing was written")
    if not jobs:
        n = sum(w.startswith("skipping") for w in warnings)
        raise ReportError(f"no complete run summaries in {', '.join(map(str, dirs))}"
                          + (f" ({n} incomplete job(s))" if n else ""))
    if not quiet:
        for w in warnings:
            warn(w)
    names = [j.path.name for j in jobs]
    for j in jobs:  # short unique names: the job number, or parent/number across sweeps
        j.name = j.path.name if names.count(j.path.name) == 1 else f"{j.path.parent.name}/{j.path.name}"
    return jobs


def swept_keys(jobs: Sequence[Job]) -> list[str]:
    """Config keys whose value differs between jobs; a group whose choice differs is one key."""
    keys = set().union(*(j.flat for j in jobs))
    varying = {k for k in keys if len({_hashable(j.flat.get(k)) for j in jobs}) > 1}
    varying.discard("progress")
    varying.discard("quiet")
    varying = {k for k in varying if not k.startswith("logger.")}  # where it was logged
    for g in GROUPS:
        if f"{g}.name" in varying:
            varying = {k for k in varying if not k.startswith(f"{g}.")} | {g}
    return sorted(varying, key=lambda k: (KEY_ORDER.index(k) if k in KEY_ORDER else 99, k))


def _hashable(v: Any) -> Any:
    return json.dumps(v, sort_keys=True) if isinstance(v, (dict, list)) else v


def group_by(jobs: Sequence[Job], keys: Sequence[str]) -> list[tuple[dict[str, Any], list[Job]]]:
    """Jobs grouped by their values of `keys`, in order of first appearance."""
    out: dict[tuple, list[Job]] = {}
    for j in jobs:
        out.setdefault(tuple(_hashable(j.get(k)) for k in keys), []).append(j)
    return [(dict(zip(keys, k)), v) for k, v in out.items()]


def sortval(v: Any) -> tuple:
    """A sort key that puts numbers (by value) before strings."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return (0, float(v), "")
    return (1, 0.0, str(v))


def level_rank(lvl: Any) -> int:
    """A level's place in tables: the level registry's order."""
    return level_order(str(lvl))


def group_title(g: dict[str, Any]) -> str:
    """`k = v, ...` for a group's key values."""
    return ", ".join(f"{k} = {fmt_value(v)}" for k, v in g.items()) if g else ""


def fmt_value(v: Any) -> str:
    """A config value as a report prints it (floats as %g)."""
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


SYMBOLS = {"kappa": "κ", "tau": "τ", "level.cutoff": "cutoff"}


def level_label(job: Job, swept: Sequence[str]) -> str:
    """A Table 7.1 row name: `1 (κ = 15)`, `4`, `3b`, `3b (τ = 5, q = 40)`: the level and,
    where the sweep varies any of them, the parameters its registry entry names (level 1:
    always, κ decides what it does)."""
    lvl = str(job.get("level"))
    info = LEVELS.get(lvl)
    if info is None or not info.params:
        return lvl
    if not (info.always_label or any(p in swept for p in info.params)):
        return lvl
    vals = ", ".join(f"{SYMBOLS.get(p, p)} = {fmt_value(job.get(p))}" for p in info.params)
    return f"{lvl} ({vals})"


def job_label(job: Job, swept: Sequence[str]) -> str:
    """`κ = 5, q = 40` (the swept keys by their symbols), or the job's name."""
    return ", ".join(f"{SYMBOLS.get(k, k)} = {fmt_value(job.get(k))}" for k in swept) or job.name


def matches(job: Job, match: dict[str, Any]) -> bool:
    """Does the job have every value of `match` (numbers compared as floats)?"""
    for k, v in match.items():
        jv = job.get(k)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            if jv is None or not isinstance(jv, (int, float)) or abs(float(jv) - float(v)) > 1e-9:
                return False
        elif str(jv) != str(v):
            return False
    return True


def find_job(jobs: Sequence[Job], match: dict[str, Any]) -> Job | None:
    """The first job matching `match`, or None."""
    hits = [j for j in jobs if matches(j, match)]
    return hits[0] if hits else None
