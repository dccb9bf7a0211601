"""What one run leaves in its directory (docs/model.md §8): episodes.npz, figures/, summary.json.

Every file is written to a temporary name and renamed, and summary.json comes last: a
summary with `complete: true` means everything beside it is whole, and it records each
file's size and SHA-256 and the map's. A run whose Q-values or metrics are not all finite
writes nothing (`check_finite`): NaN is not a result. A run that was stopped (Ctrl-C,
SIGTERM) writes no summary.json but `interrupted.json`: `complete: false`, the reason and
how far it got. summary.json is strict JSON: a non-finite number is null.

`resume_check` says whether a directory holds a run that a job may skip, or why not.
"""
from __future__ import annotations

import functools
import io
import json
import math
import os
import platform
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_write_bytes, atomic_write_json, finite
from ..errors import NumericalError
from ..learn.records import COLUMN, ESCAPE_FIELDS, FIELDS, AgentResult
from ..measure import metrics as mt
from . import lock
from .training import agent_specs, shared_of, world_from_config
from .verify import (
    EPISODES,
    RERUN,
    SUMMARY,
    UnverifiedRun,
    file_digest,
    load_episodes,
    map_digest,
    seal,
    verify_run,
)

INTERRUPTED = "interrupted.json"
# config keys that do not change a run's results: ignored when resume=true compares configs
# (`plots` is compared only one way: a run with figures also serves plots=false)
RESUME_IGNORES = ("resume", "progress", "quiet", "logger", "limits")
# apfcli/atomic.py's temporary names, .<name>.<pid>.<8 hex>.tmp, and the same with the
# name's suffix kept last (.<stem>.<pid>.<8 hex>.png.tmp), as writers that need a format
# from the file name make them
TEMP = re.compile(r"^\..+\.\d+\.[0-9a-f]{8}(\.[A-Za-z0-9]{1,8})?\.tmp$")


def versions() -> dict[str, str]:
    """Python's and the packages' versions, for summary.json."""
    return dict(_versions())


@functools.lru_cache(maxsize=1)  # a study writes many summaries
def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for pkg in ("apf", "numpy", "hydra-core", "omegaconf", "matplotlib", "rich"):
        out[pkg] = _dist_version(pkg)
    return out


def _dist_version(pkg: str) -> str:
    """`importlib.metadata.version(pkg)` ("unknown" if not installed), read as it reads it —
    the Version header of the first `<name>[-<version>].dist-info|.egg-info` folder on
    sys.path (its METADATA, else PKG-INFO) — without importing importlib.metadata and its
    email parser (~0.05 s of a tiny run). What that lookup might find otherwise (two
    candidates in one folder, a zip, a finder of its own on sys.meta_path) is left to it."""
    import importlib.machinery

    want = re.sub(r"[-_.]+", "_", pkg).lower()
    fast = all(f is importlib.machinery.PathFinder for f in sys.meta_path
               if hasattr(f, "find_distributions"))
    for entry in sys.path if fast else ():
        folder = entry or "."
        if not os.path.isdir(folder):
            if os.path.exists(folder):  # a zip: importlib.metadata reads it
                break
            continue
        try:
            hits = [n for n in os.listdir(folder) if n.lower().endswith((".dist-info", ".egg-info"))
                    and re.sub(r"[-_.]+", "_", n.lower().rpartition(".")[0].partition("-")[0])
                    == want]
        except OSError:
            break
        if not hits:
            continue
        if len(hits) == 1 and os.path.isdir(os.path.join(folder, hits[0])):
            for name in ("METADATA", "PKG-INFO"):
                version = _version_header(os.path.join(folder, hits[0], name))
                if version is not None:
                    return version
        break
    from importlib import metadata

    try:
        return metadata.version(pkg)
    except metadata.PackageNotFoundError:
        return "unknown"


def _version_header(path: str) -> str | None:
    """The Version header of a core-metadata file (None: no such file or header)."""
    try:
        with open(path, encoding="utf-8") as f:
            for line in f:
                if not line.strip():
                    return None  # the headers end here
                if line.startswith("Version:"):
                    return line[len("Version:"):].strip()
    except (OSError, UnicodeDecodeError):
        return None
    return None


def episodes_arrays(run) -> dict[str, np.ndarray]:
    """Every per-episode series as (seeds, episodes), with d1, d(Q, Q*) and the final
    P-tables."""
    arrs = {name: np.stack([r.records[:, COLUMN[name]] for r in run.results]) for name in FIELDS}
    arrs["seeds"] = np.array(run.seeds)
    arrs["d1"] = np.stack([r.d1 for r in run.results])
    arrs["d_qstar"] = np.stack([r.d_qstar for r in run.results])  # mean |Q - Q*| per eval
    arrs["ptable"] = np.stack([r.ptable for r in run.results])
    arrs["phi"] = run.world.phi
    arrs["trace"] = traces_array([r.trace for r in run.results])
    if run.results and run.results[0].escape is not None:  # escape (docs/model.md §6.12)
        for i, name in enumerate(ESCAPE_FIELDS):
            arrs[name] = np.stack([r.escape[:, i] for r in run.results])
        arrs["water"] = np.stack([r.water for r in run.results])
    return arrs


def traces_array(traces: list[list]) -> np.ndarray:
    """The final policies' (state, action) moves as (seeds, longest, 2) int32, padded −1."""
    out = np.full((len(traces), max((len(t) for t in traces), default=0), 2), -1, np.int32)
    for i, t in enumerate(traces):
        if t:
            out[i, :len(t)] = t
    return out


def load_results(outdir: Path):
    """A complete run directory read back as (config, world, results) — what its figures
    are drawn from, so they can be drawn later (`apf-report --job-figures`). The results
    carry no Q (it is not saved); everything else is as trained. Raises ValueError."""
    from omegaconf import OmegaConf

    outdir = Path(outdir)
    summary = verify_run(outdir)  # UnverifiedRun is a ValueError
    arrs = load_episodes(outdir, summary)
    cfg = OmegaConf.create(summary["config"])
    cfg.setup.map = list(summary["world"]["map"])  # the map as run, whatever setup.path was
    cfg.setup.path = None
    world = world_from_config(cfg)
    shared = shared_of(cfg)
    results = []
    for i, spec in enumerate(agent_specs(cfg)):
        records = np.stack([arrs[name][i] for name in FIELDS], 1)
        trace = [(int(s), int(a)) for s, a in arrs["trace"][i] if s >= 0]
        escape = (np.stack([arrs[name][i] for name in ESCAPE_FIELDS], 1), arrs["water"][i]) \
            if "water" in arrs else ()
        results.append(AgentResult(spec, records, arrs["d1"][i], np.zeros((0, 9)),
                                   arrs["ptable"][i], trace, float(summary["train_time_s"]),
                                   shared.max_steps, arrs["d_qstar"][i], *escape))
    return summary["config"], world, results


def add_files(outdir: Path, names: list[str]) -> dict[str, Any]:
    """Add `names` to a complete summary's file list, with their sizes and hashes
    (rewritten atomically)."""
    summary = read_summary(outdir)
    if summary is None:
        raise ValueError(f"{outdir}: no complete {SUMMARY}")
    files = list(summary.get("files", []))
    summary["files"] = files + [n for n in names if n not in files]
    summary["file_digests"] = {**summary.get("file_digests", {}),
                               **{n: file_digest(Path(outdir) / n) for n in names}}
    summary = seal(summary)
    atomic_write_json(Path(outdir) / SUMMARY, summary)
    return summary


def write_episodes(outdir: Path, run) -> Path:
    """episodes.npz: every per-episode series and the run's arrays, written atomically."""
    path = outdir / EPISODES
    atomic_write_bytes(path, npz_bytes(episodes_arrays(run)))
    return path


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """np.savez_compressed's file, with every member dated 1980-01-01 instead of now: the
    same arrays give the same bytes, so the SHA-256 that summary.json records is a
    property of the results, not of when they were written."""
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, a in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            with z.open(info, "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(a), allow_pickle=False)
    return buf.getvalue()


def summary_dict(run, extra: dict | None = None) -> dict[str, Any]:
    """summary.json's content: metrics, config, world, greedy traces, times, versions."""
    w = run.world
    per_seed_traces = [mt.greedy_summary(w, r.trace) for r in run.results]
    return {
        "complete": True,
        "config": run.config,
        "seeds": run.seeds,
        "wall_time_s": run.wall_time_s,
        "train_time_s": run.train_time_s,
        "moves_total": run.moves_total,
        "versions": versions(),
        "metrics": run.metrics,
        "world": {
            "width": w.grid.width, "height": w.grid.height, "start": list(w.grid.start),
            "goal": list(w.grid.goal), "map": list(w.grid.rows), "clusters": w.grid.n_clusters,
            "phi_clipped": w.phi_clipped, "map_sha256": map_digest(w.grid.rows),
        },
        "greedy_trace": per_seed_traces,
        **(extra or {}),
    }


def write_run(outdir: Path, run, *, plots: bool = True,
              on_stage: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Write the run's files into outdir; returns the summary written. NumericalError,
    and nothing written, if the run is not all finite. on_stage(name) tells what it is
    writing (for an interrupt's note)."""
    stage = on_stage or (lambda name: None)
    check_finite(run)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    stage("writing episodes.npz")
    write_episodes(outdir, run)
    figures: list[str] = []
    if plots:
        from ..figures import write_figures

        stage("figures")
        figures = [str(p.relative_to(outdir)) for p in
                   write_figures(outdir, run.world, run.results, config=run.config)]
    stage("writing summary.json")
    files = [EPISODES, *figures]
    summary = seal(finite(summary_dict(run, {"files": files, "file_digests": {
        name: file_digest(outdir / name) for name in files}})))
    atomic_write_json(outdir / SUMMARY, summary)
    return summary


def check_finite(run) -> None:
    """NumericalError unless every seed's Q, records, d1, d(Q, Q*) and every metric is
    finite (docs/model.md §9): a run that left float64 has no result to write."""
    for sd, r in zip(run.seeds, run.results):
        for what, arr in (("Q", r.q), ("the per-episode records", r.records),
                          ("d1", r.d1), ("d(Q, Q*)", r.d_qstar)):
            a = np.asarray(arr, float)
            if a.size and not np.isfinite(a).all():
                n = int(a.size - np.count_nonzero(np.isfinite(a)))
                raise NumericalError(f"{what} of seed {sd} holds {n} non-finite value(s) "
                                     "(NaN or inf)")
    for name, m in run.metrics.items():
        for sd, v in zip(run.seeds, m.get("per_seed", [])):
            if isinstance(v, (float, np.floating)) and not math.isfinite(v):
                raise NumericalError(f"metric {name} of seed {sd} is {v}")
        v = m.get("mean")
        if isinstance(v, (float, np.floating)) and not math.isfinite(v):
            raise NumericalError(f"metric {name} (the mean over seeds) is {v}")


def clean_temp(outdir: Path) -> list[Path]:
    """Remove the temporary files a killed run left in outdir (atomic writes that never
    got renamed); only while this process holds outdir's lock. Returns what it removed."""
    outdir = Path(outdir)
    if not lock.held(outdir) or not outdir.is_dir():
        return []
    gone = []
    for p in outdir.rglob(".*.tmp"):
        if TEMP.match(p.name) and p.is_file() and ".hydra" not in p.relative_to(outdir).parts:
            p.unlink(missing_ok=True)
            gone.append(p)
    return gone


def clear_run(outdir: Path) -> None:
    """Before a run starts in outdir: remove an earlier run's summary and note, so that a
    summary.json there can only ever describe the run that wrote the files beside it."""
    for name in (SUMMARY, INTERRUPTED):
        (Path(outdir) / name).unlink(missing_ok=True)


def write_interrupted(outdir: Path, note: dict[str, Any]) -> Path:
    """The note an interrupted run leaves instead of a summary (never `complete: true`)."""
    path = Path(outdir) / INTERRUPTED
    atomic_write_json(path, finite({**note, "complete": False}))
    return path


def _normal(config: dict[str, Any]) -> dict[str, Any]:
    """A config as summary.json stores it (JSON keys are strings), without RESUME_IGNORES."""
    c = json.loads(json.dumps(finite(config)))
    return {k: v for k, v in c.items() if k not in RESUME_IGNORES}


def config_diff(stored: dict[str, Any], wanted: dict[str, Any]) -> list[str]:
    """Dotted keys whose values differ between a stored run's config and a job's config."""
    a, b = _normal(stored), _normal(wanted)
    if a.get("plots") is True or b.get("plots") is False:
        a.pop("plots", None)
        b.pop("plots", None)
    out: list[str] = []

    def walk(x, y, key):
        if isinstance(x, dict) and isinstance(y, dict):
            for k in sorted(set(x) | set(y)):
                walk(x.get(k), y.get(k), f"{key}.{k}" if key else k)
        elif x != y:
            out.append(key)
    walk(a, b, "")
    return out


def resumable(outdir: Path, config: dict[str, Any]) -> tuple[dict | None, list[str]]:
    """(the complete summary in outdir if it was made with `config`, else None; the keys
    that differ when a complete summary is there but for another config)."""
    done, _, diff = resume_check(outdir, config)
    return done, diff


def resume_check(outdir: Path, config: dict[str, Any], rows: list[str] | None = None
                 ) -> tuple[dict | None, str | None, list[str]]:
    """Whether a job may skip outdir (resume=true; docs/model.md §9): (its summary if it
    may, else None; why it may not, None if outdir holds nothing; the config keys that
    differ). It may only if its summary is complete, its config matches, its map (`rows`,
    the map the job would run now) has the recorded hash, and every file the summary lists
    is there with its recorded size and hash."""
    outdir = Path(outdir)
    p = outdir / SUMMARY
    if not p.exists():
        note = _read_json(outdir / INTERRUPTED)
        if isinstance(note, dict):
            how = note.get("stage") or "running"
            return None, f"its earlier run was interrupted ({note.get('reason')} while {how})", []
        return None, None, []
    s = _read_json(p)
    if not isinstance(s, dict):
        return None, f"its {SUMMARY} is not a run summary", []
    if s.get("complete") is not True:
        return None, f"its {SUMMARY} is not complete", []
    diff = config_diff(s.get("config") or {}, config)
    if diff:
        return None, f"it holds a run of another config (differs in {', '.join(diff[:5])})", diff
    world = s.get("world") or {}
    if rows is not None:
        recorded = world.get("map_sha256") or (map_digest(world["map"]) if "map" in world
                                               else None)
        if recorded != map_digest(rows):
            src = (config.get("setup") or {}).get("path")
            what = f"the map file {src}" if src else "the map"
            return None, f"{what} is not the one it ran (its content hash differs)", []
    try:  # the summary's fields and every file it lists, by size and SHA-256
        verify_run(outdir, files="all")
    except UnverifiedRun as e:
        return None, e.what.removesuffix(f"; {RERUN}"), []
    return s, None, []


def _read_json(p: Path) -> Any:
    try:
        return json.loads(Path(p).read_text())
    except (OSError, ValueError):
        return None


def read_summary(path: Path) -> dict[str, Any] | None:
    """A run's summary if it is complete, else None."""
    p = Path(path)
    p = p / SUMMARY if p.is_dir() else p
    s = _read_json(p)
    return s if isinstance(s, dict) and s.get("complete") is True else None


def note_stopped_jobs(sweep: Path, note: dict[str, Any]) -> list[Path]:
    """After an interrupt, the jobs of a sweep whose worker processes were stopped before
    they could write their own note: a lock file no live process holds, no summary, no
    note. Each gets interrupted.json (`note` + complete: false). Returns their notes."""
    out = []
    sweep = Path(sweep)
    if not sweep.is_dir():
        return out
    for d in sorted(p for p in sweep.iterdir() if p.is_dir()):
        if (d / SUMMARY).exists() or (d / INTERRUPTED).exists() or not lock.stale(d):
            continue
        out.append(write_interrupted(d, {**note, **_saved_config(d)}))
    return out


def _saved_config(d: Path) -> dict[str, Any]:
    """{"config": ...} from the job's .hydra/config.yaml (Hydra saves it before the job
    starts), so that a note its sweep wrote says which job it was; {} if there is none."""
    try:
        from omegaconf import OmegaConf

        return {"config": OmegaConf.to_container(OmegaConf.load(d / ".hydra" / "config.yaml"))}
    except Exception:  # no config saved, or not readable: the note still says it stopped
        return {}
