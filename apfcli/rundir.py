"""What one run leaves in its directory (docs/model.md §8): episodes.npz, figures/, summary.json.

Every file is written to a temporary name and renamed, and summary.json comes last: a
summary with `complete: true` means everything beside it is whole. A run that was stopped
(Ctrl-C, SIGTERM) writes no summary.json but `interrupted.json`: `complete: false`, the
reason and how far it got. summary.json is strict JSON: a non-finite number is null.
"""
from __future__ import annotations

import functools
import io
import json
import platform
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import atomic_write_bytes, atomic_write_json, finite
from .learn.records import FIELDS, AgentResult, F
from .measure import metrics as mt
from .run import agent_specs, shared_of, world_from_config

SUMMARY = "summary.json"
EPISODES = "episodes.npz"
INTERRUPTED = "interrupted.json"
# config keys that do not change a run's results: ignored when resume=true compares configs
# (`plots` is compared only one way: a run with figures also serves plots=false)
RESUME_IGNORES = ("resume", "progress")


def versions() -> dict[str, str]:
    """Python's and the packages' versions, for summary.json."""
    return dict(_versions())


@functools.lru_cache(maxsize=1)  # importlib.metadata costs ~0.1 s a call; a study writes many
def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for pkg in ("apf", "numpy", "hydra-core", "omegaconf", "matplotlib", "rich"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "unknown"
    return out


def episodes_arrays(run) -> dict[str, np.ndarray]:
    """Every per-episode series as (seeds, episodes), with d1, d(Q, Q*) and the final
    P-tables."""
    arrs = {name: np.stack([r.records[:, F[name]] for r in run.results]) for name in FIELDS}
    arrs["seeds"] = np.array(run.seeds)
    arrs["d1"] = np.stack([r.d1 for r in run.results])
    arrs["d_qstar"] = np.stack([r.d_qstar for r in run.results])  # mean |Q - Q*| per eval
    arrs["ptable"] = np.stack([r.ptable for r in run.results])
    arrs["phi"] = run.world.phi
    arrs["trace"] = traces_array([r.trace for r in run.results])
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
    summary = read_summary(outdir)
    if summary is None:
        raise ValueError(f"{outdir}: no complete {SUMMARY}")
    try:
        z = np.load(outdir / EPISODES)
    except (OSError, ValueError) as e:
        raise ValueError(f"{outdir / EPISODES}: cannot be read ({e})") from None
    with z:
        if "trace" not in z.files:
            raise ValueError(f"{outdir / EPISODES}: no greedy traces (written by an apf "
                             "before figures could be drawn later); rerun it with plots=true")
        arrs = {k: z[k] for k in z.files}
    cfg = OmegaConf.create(summary["config"])
    cfg.setup.map = list(summary["world"]["map"])  # the map as run, whatever setup.path was
    cfg.setup.path = None
    world = world_from_config(cfg)
    shared = shared_of(cfg)
    results = []
    for i, spec in enumerate(agent_specs(cfg)):
        records = np.stack([arrs[name][i] for name in FIELDS], 1)
        trace = [(int(s), int(a)) for s, a in arrs["trace"][i] if s >= 0]
        results.append(AgentResult(spec, records, arrs["d1"][i], np.zeros((0, 9)),
                                   arrs["ptable"][i], trace, float(summary["train_time_s"]),
                                   shared.max_steps, arrs["d_qstar"][i]))
    return summary["config"], world, results


def add_files(outdir: Path, names: list[str]) -> dict[str, Any]:
    """Add `names` to a complete summary's file list (rewritten atomically)."""
    summary = read_summary(outdir)
    if summary is None:
        raise ValueError(f"{outdir}: no complete {SUMMARY}")
    files = list(summary.get("files", []))
    summary["files"] = files + [n for n in names if n not in files]
    atomic_write_json(Path(outdir) / SUMMARY, summary)
    return summary


def write_episodes(outdir: Path, run) -> Path:
    """episodes.npz: every per-episode series and the run's arrays, written atomically."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **episodes_arrays(run))
    path = outdir / EPISODES
    atomic_write_bytes(path, buf.getvalue())
    return path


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
            "phi_clipped": w.phi_clipped,
        },
        "greedy_trace": per_seed_traces,
        **(extra or {}),
    }


def figure_title(config: dict) -> str:
    """The title prefix of a run's figures."""
    return f"setup {config['setup']['name']} · level {config['level']['name']}"


def write_run(outdir: Path, run, *, plots: bool = True) -> dict[str, Any]:
    """Write the run's files into outdir; returns the summary written."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    write_episodes(outdir, run)
    figures: list[str] = []
    if plots:
        from .figures import write_figures

        figures = [str(p.relative_to(outdir)) for p in
                   write_figures(outdir, run.world, run.results, title=figure_title(run.config),
                                 eval_every=int(run.config["eval_every"]))]
    summary = finite(summary_dict(run, {"files": [EPISODES, *figures]}))
    atomic_write_json(outdir / SUMMARY, summary)
    return summary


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
    s = read_summary(outdir)
    if s is None:
        return None, []
    diff = config_diff(s.get("config") or {}, config)
    return (None, diff) if diff else (s, [])


def read_summary(path: Path) -> dict[str, Any] | None:
    """A run's summary if it is complete, else None."""
    p = Path(path)
    p = p / SUMMARY if p.is_dir() else p
    try:
        s = json.loads(p.read_text())
    except (OSError, ValueError):
        return None
    return s if s.get("complete") is True else None
