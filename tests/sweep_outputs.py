"""What the tests compare of a sweep's or a study's outputs, bit for bit: each complete job
directory of a sweep with its summary and overrides, and JSON without the fields that
measure time (they differ from run to run)."""
from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from omegaconf import OmegaConf

from apfcli.run.rundir import read_summary

# the run times, and summary.json's digest of itself (it covers the times)
TIMING = {"wall_time_s", "train_time_s", "map_wall_s", "wall_s", "train_s", "summary_sha256"}


def untimed(o):
    """A JSON value without the TIMING fields."""
    if isinstance(o, dict):
        return {k: untimed(v) for k, v in o.items() if k not in TIMING}
    if isinstance(o, list):
        return [untimed(v) for v in o]
    return o


def complete_jobs(sweep: Path) -> Iterator[tuple[Path, dict, list[str]]]:
    """Each job directory of a sweep, in order: the directory, its summary.json (which must
    be complete) and its overrides (.hydra/overrides.yaml)."""
    for d in sorted(p for p in sweep.iterdir() if p.is_dir() and p.name.isdigit()):
        s = read_summary(d)
        assert s is not None, f"{d} has no complete summary.json"
        yield d, s, [str(x) for x in OmegaConf.load(d / ".hydra" / "overrides.yaml")]
