"""What one run leaves in its directory (SPEC §8): episodes.npz, figures/, summary.json.

Every file is written to a temporary name and renamed, and summary.json comes last: a
summary with `complete: true` means everything beside it is whole.
"""
from __future__ import annotations

import io
import json
import os
import platform
import tempfile
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from . import metrics as mt
from .trainer import F, FIELDS

SUMMARY = "summary.json"
EPISODES = "episodes.npz"


def atomic_write_bytes(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_json(path: Path, obj: Any) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=2, allow_nan=False) + "\n").encode())


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for pkg in ("apf", "numpy", "hydra-core", "omegaconf", "matplotlib", "rich"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "unknown"
    return out


def episodes_arrays(run) -> dict[str, np.ndarray]:
    """Every per-episode series as (seeds, episodes), with d1 and the final P-tables."""
    arrs = {name: np.stack([r.records[:, F[name]] for r in run.results]) for name in FIELDS}
    arrs["seeds"] = np.array(run.seeds)
    arrs["d1"] = np.stack([r.d1 for r in run.results])
    arrs["ptable"] = np.stack([r.ptable for r in run.results])
    arrs["phi"] = run.world.phi
    return arrs


def write_episodes(outdir: Path, run) -> Path:
    buf = io.BytesIO()
    np.savez_compressed(buf, **episodes_arrays(run))
    path = outdir / EPISODES
    atomic_write_bytes(path, buf.getvalue())
    return path


def summary_dict(run, extra: dict | None = None) -> dict[str, Any]:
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


def write_run(outdir: Path, run, *, plots: bool = True) -> dict[str, Any]:
    """Write the run's files into outdir; returns the summary written."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    write_episodes(outdir, run)
    figures: list[str] = []
    if plots:
        from .plots import write_figures

        title = f"setup {run.config['setup']['name']} · level {run.config['level']['name']}"
        figures = [str(p.relative_to(outdir)) for p in
                   write_figures(outdir, run.world, run.results, title=title,
                                 eval_every=int(run.config["eval_every"]))]
    summary = summary_dict(run, {"files": [EPISODES, *figures]})
    atomic_write_json(outdir / SUMMARY, summary)
    return summary


def read_summary(path: Path) -> dict[str, Any] | None:
    """A run's summary if it is complete, else None."""
    p = Path(path)
    p = p / SUMMARY if p.is_dir() else p
    try:
        s = json.loads(p.read_text())
    except (OSError, ValueError):
        return None
    return s if s.get("complete") is True else None
