"""The figures of a run (docs/model.md §8): every PNG is written, readable, not blank, atomically."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.image import imread
from omegaconf import OmegaConf

from apfcli.figures import run_figures as plots
from apfcli.learn import AgentSpec, Shared, train
from apfcli.world import build_world, parse_map

ROOT = Path(__file__).resolve().parents[1]
EXPECTED = ("reward.png", "goal.png", "collisions.png", "convergence.png", "ptable.png",
            "trace.png", "map.png", "potential.png")


@pytest.fixture(scope="module")
def world():
    cfg = OmegaConf.load(ROOT / "conf" / "setup" / "1.yaml")
    return build_world(parse_map(list(cfg.map)))


@pytest.fixture(scope="module")
def results(world):
    return train(world, [AgentSpec(seed=0, episodes=30), AgentSpec(seed=1, episodes=30)],
                 Shared(eval_every=10))


def _check_pngs(figdir: Path, paths):
    assert [p.name for p in paths] == list(EXPECTED)
    for p in paths:
        assert p.parent == figdir and p.is_file(), p
        img = imread(p)  # raises on a broken PNG
        assert img.ndim == 3 and img.shape[2] in (3, 4), (p.name, img.shape)
        h, w = img.shape[:2]
        assert 300 <= h <= 3000 and 300 <= w <= 3000, (p.name, img.shape)
        assert float(np.std(img[..., :3])) > 0.0, f"{p.name} is blank"
    # nothing but the figures: no temp files left behind
    assert sorted(x.name for x in figdir.iterdir()) == sorted(EXPECTED)


@pytest.fixture(scope="module")
def outdir(tmp_path_factory):
    return tmp_path_factory.mktemp("run")


def test_write_figures_two_seeds(outdir, world, results):
    paths = plots.write_figures(outdir, world, results, title="setup 1, test", eval_every=10)
    _check_pngs(outdir / "figures", paths)


def test_write_figures_degenerate_run_overwrites(outdir, world, results):
    """One seed, shorter than the window, no d1 values, an empty trace; figures/ exists
    already and its files are replaced."""
    before = {p.name: p.stat().st_mtime_ns for p in (outdir / "figures").iterdir()}
    r = dataclasses.replace(results[0], records=results[0].records[:3], d1=np.zeros(0),
                            trace=[])
    paths = plots.write_figures(outdir, world, [r])
    _check_pngs(outdir / "figures", paths)
    assert all(p.stat().st_mtime_ns >= before[p.name] for p in paths)


def test_no_temp_file_on_failure(tmp_path, world, results, monkeypatch):
    class Broken(Figure):
        def savefig(self, fname, **kw):
            fname.write(b"partial")
            raise RuntimeError("disk full")

    monkeypatch.setattr(plots, "fig_reward", lambda *a, **k: Broken())
    with pytest.raises(RuntimeError):
        plots.write_figures(tmp_path, world, results)
    assert list((tmp_path / "figures").iterdir()) == []


def test_rolling_mean():
    x, m = plots.rolling_mean(np.arange(1, 201, dtype=float), 100)
    assert x[0] == 100 and x[-1] == 200 and len(m) == 101
    assert m[0] == pytest.approx(50.5) and m[-1] == pytest.approx(150.5)
    x, m = plots.rolling_mean(np.array([1.0, 0.0, 0.0]), 100)  # shorter than the window
    assert list(x) == [3] and m[0] == pytest.approx(1 / 3)
    assert len(plots.rolling_mean(np.zeros(0))[0]) == 0


def test_trace_segments_follow_world_path(world, results):
    """Every move's polyline starts at the move's cell and continues with World.path; a
    collision is marked on the boundary half a cell from the last cell reached."""
    for r in results:
        moves = plots._trace_segments(world, r.trace)
        assert len(moves) == len(r.trace)
        for (s, a), (cells, coll, _) in zip(r.trace, moves):
            x, y, _, _ = world.decode(s)
            assert cells[0] == (x, y) and cells[1:] == world.path(s, a)
            kind = int(world.collision[s * 9 + a])
            assert (coll is None) == (kind == 0)
            if coll is not None:
                k, speed, (px, py), _ = coll
                assert k == kind and speed == pytest.approx(float(world.speed[s * 9 + a]))
                lx, ly = cells[-1]
                assert max(abs(px - lx), abs(py - ly)) == pytest.approx(0.5)
