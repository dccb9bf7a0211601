"""The figures of a run (docs/model.md §8): every PNG is written, readable, not blank,
atomically, and each figure shows what it says (cells, units, scales, captions)."""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest
from defaults import default_shared, default_spec, thesis_world
from matplotlib.figure import Figure
from matplotlib.image import imread
from matplotlib.transforms import Bbox
from omegaconf import OmegaConf

from apfcli.agent.belief import p_act
from apfcli.figures import curves, maps, registry
from apfcli.figures import run_figures as plots
from apfcli.figures import trace as tr
from apfcli.figures.canvas import png_bytes
from apfcli.learn import train_agents
from apfcli.learn.records import COLUMN
from apfcli.measure.metrics import greedy_summary
from apfcli.world import parse_map
from apfcli.world.tables import NO_COLLISION, OBSTACLE, WALL

ROOT = Path(__file__).resolve().parents[1]
EXPECTED = ("reward.png", "goal.png", "collisions.png", "convergence.png", "ptable.png",
            "trace.png", "map.png", "potential.png")


@pytest.fixture(scope="module")
def world():
    cfg = OmegaConf.load(ROOT / "conf" / "setup" / "1.yaml")
    return thesis_world(parse_map(list(cfg.map)))


@pytest.fixture(scope="module")
def results(world):
    return train_agents(world, [default_spec(seed=0, episodes=30), default_spec(seed=1, episodes=30)],
                 default_shared(eval_every=10))


def data_of(world, results, **kw):
    settings = {"eval_every": 10, "random_episodes": 0, "outside": "edge", **kw}
    return registry.FigureData(world, list(results), caption="setup 1 · test",
                               map_caption="setup 1", **settings)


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


def test_registry_lists_the_eight_figures_in_order():
    from apfcli.figures import FIGURES

    assert FIGURES == EXPECTED
    only_map = {f.name for f in registry.load() if f.map_only}
    assert only_map == {"map.png", "potential.png"}


def test_write_figures_two_seeds(outdir, world, results):
    paths = plots.write_figures(outdir, world, results, title="setup 1, test", eval_every=10)
    _check_pngs(outdir / "figures", paths)


def test_write_figures_degenerate_run_overwrites(outdir, world, results):
    """One seed, shorter than the window, no d1 values, an empty trace; figures/ exists
    already and its files are replaced."""
    before = {p.name: p.stat().st_mtime_ns for p in (outdir / "figures").iterdir()}
    r = dataclasses.replace(results[0], records=results[0].records[:3], d1=np.zeros(0),
                            trace=[], d_qstar=np.zeros(0))
    paths = plots.write_figures(outdir, world, [r], eval_every=100)
    _check_pngs(outdir / "figures", paths)
    assert all(p.stat().st_mtime_ns >= before[p.name] for p in paths)


def test_no_temp_file_on_failure(tmp_path, world, results, monkeypatch):
    class Broken(Figure):
        def savefig(self, fname, **kw):
            fname.write(b"partial")
            raise RuntimeError("disk full")

    entry = registry.load()[0]
    monkeypatch.setitem(registry.RUN_FIGURES, entry.name,
                        dataclasses.replace(entry, draw=lambda d: Broken()))
    with pytest.raises(RuntimeError):
        plots.write_figures(tmp_path, world, results, eval_every=100)
    assert list((tmp_path / "figures").iterdir()) == []


def test_rolling_mean_and_ratio():
    x, m = curves.rolling_mean(np.arange(1, 201, dtype=float), 100)
    assert x[0] == 100 and x[-1] == 200 and len(m) == 101
    assert m[0] == pytest.approx(50.5) and m[-1] == pytest.approx(150.5)
    x, m = curves.rolling_mean(np.array([1.0, 0.0, 0.0]), 100)  # shorter than the window
    assert list(x) == [3] and m[0] == pytest.approx(1 / 3)
    assert len(curves.rolling_mean(np.zeros(0))[0]) == 0
    # Σ speed / Σ hits: two hits at 2 and one at 5 in the window -> 3; no hit -> nan
    x, v = curves.rolling_ratio(np.array([4.0, 0.0, 5.0, 0.0]), np.array([2.0, 0.0, 1.0, 0.0]), 3)
    assert list(x) == [3, 4] and v[0] == pytest.approx(3.0) and v[1] == pytest.approx(5.0)
    _, v = curves.rolling_ratio(np.zeros(3), np.zeros(3), 3)
    assert np.isnan(v).all()


def test_mean_band_of_a_rate_stays_in_0_1():
    curves_ = [(np.arange(3), np.array([1.0, 0.0, 0.5])), (np.arange(3), np.array([0.0, 0.0, 1.0])),
               (np.arange(3), np.array([0.5, 0.0, 1.0]))]
    _, m, lo, hi = curves.mean_band(curves_, 0.0, 1.0)
    assert list(m) == [0.5, 0.0, pytest.approx(2.5 / 3)]
    assert (lo >= 0).all() and (hi <= 1).all() and lo[0] == 0 and hi[0] == 1
    # two seeds: no band (t = 12.7 would fill the plot), the seeds and their mean alone
    _, m, lo, hi = curves.mean_band(curves_[:2], 0.0, 1.0)
    assert list(m) == [0.5, 0.0, 0.75] and np.isnan(lo).all() and np.isnan(hi).all()


# --------------------------------------------------------------------------- trace.png

def _inside(fig, ax, artists, tol=1.5):
    """The artists whose drawn extent leaves the axes (pixels, with `tol` of slack)."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    box = ax.get_window_extent(r)
    box = Bbox.from_extents(box.x0 - tol, box.y0 - tol, box.x1 + tol, box.y1 + tol)
    out = []
    for a in artists:
        e = a.get_window_extent(r)
        if not np.isfinite(e.get_points()).all() or (e.width == 0 and e.height == 0):
            continue  # draws nothing
        if not (box.contains(e.x0, e.y0) and box.contains(e.x1, e.y1)):
            out.append((a, e))
    return out


def _visible_children(ax):
    return [a for a in ax.get_children() if a.get_visible() and a not in
            (ax.xaxis, ax.yaxis, ax.patch, ax.title, ax._left_title, ax._right_title)
            and not type(a).__name__ == "Spine"]


def test_trace_vertices_are_the_cells_of_the_greedy_trace(world, results):
    fig = tr.fig_trace(data_of(world, results))
    ax = fig.axes[0]
    for r in results:
        line, = [ln for ln in ax.lines if ln.get_gid() == f"path seed {r.spec.seed}"]
        cells = greedy_summary(world, r.trace)["cells"]
        assert line.get_xydata().tolist() == [[float(x), float(y)] for x, y in cells]
    # ticks sit on the cell centres, the limits on the outer edges
    assert list(ax.get_xticks()) == list(range(1, world.grid.width + 1))
    assert ax.get_xlim() == (0.5, world.grid.width + 0.5)
    assert ax.get_ylim() == (world.grid.height + 0.5, 0.5)


def _collision_moves(world):
    """One move per kind of collision near each border (wall) and an obstacle."""
    W, H = world.grid.width, world.grid.height
    found = {}
    for sa in np.flatnonzero(world.collision != NO_COLLISION):
        s, a = divmod(int(sa), 9)
        x, y, _, _ = world.decode(s)
        kind = int(world.collision[sa])
        side = ("obstacle" if kind == OBSTACLE else
                "right" if x == W else "left" if x == 1 else "top" if y == 1 else
                "bottom" if y == H else None)
        if side and side not in found and kind in (OBSTACLE, WALL):
            found[side] = (s, a)
    return found


def test_trace_markers_and_labels_stay_on_the_grid(world, results):
    """A collision's cross and its speed label lie inside the axes, at every border."""
    moves = _collision_moves(world)
    assert set(moves) == {"obstacle", "right", "left", "top", "bottom"}
    fake = [dataclasses.replace(results[0], trace=[sa], spec=dataclasses.replace(
        results[0].spec, seed=i)) for i, sa in enumerate(moves.values())]
    fig = tr.fig_trace(data_of(world, fake))
    ax = fig.axes[0]
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert [t for t in labels if "(wall " in t], "speeds in the seeds' legend entries"
    assert _inside(fig, ax, _visible_children(ax)) == []
    for (_s, _a), (cells, coll, _) in zip(moves.values(), [tr.trace_moves(world, [m])[0]
                                                         for m in moves.values()]):
        px, py = coll[2]
        lx, ly = cells[-1]
        assert max(abs(px - lx), abs(py - ly)) == pytest.approx(tr.INSET)  # inside its cell


def test_trace_has_a_key_for_the_field_and_the_start_on_the_path(world, results):
    fig = tr.fig_trace(data_of(world, results))
    cbar_axes = [a for a in fig.axes if a is not fig.axes[0]]
    assert cbar_axes and "Φ" in cbar_axes[0].get_ylabel()
    ax = fig.axes[0]
    sx, sy = world.grid.start
    start_cell = [p for p in ax.patches if p.get_xy() == (sx - 0.5, sy - 0.5)]
    assert start_cell, "the S cell is marked"
    line = [ln for ln in ax.lines if (ln.get_gid() or "").startswith("path seed")][0]
    assert tuple(line.get_xydata()[0]) == (sx, sy)


def test_trace_moves_follow_world_path(world, results):
    """Every move's cells start at the move's cell and continue with World.path."""
    for r in results:
        moves = tr.trace_moves(world, r.trace)
        assert len(moves) == len(r.trace)
        for (s, a), (cells, coll, _) in zip(r.trace, moves):
            x, y, _, _ = world.decode(s)
            assert cells[0] == (x, y) and cells[1:] == world.path(s, a)
            kind = int(world.collision[s * 9 + a])
            assert (coll is None) == (kind == 0)
            if coll is not None:
                assert coll[0] == kind and coll[1] == pytest.approx(float(world.speed[s * 9 + a]))


# --------------------------------------------------------------------------- curves

def test_goal_strip_has_no_meaningless_tick(world, results):
    one = curves.fig_goal(data_of(world, results[:1]))
    strip = one.axes[1]
    assert list(strip.get_yticks()) == []
    two = curves.fig_goal(data_of(world, results))
    assert [t.get_text() for t in two.axes[1].get_yticklabels()] == ["seed 0", "seed 1"]


def test_collisions_separate_how_often_from_how_fast(world, results):
    fig = curves.fig_collisions(data_of(world, results[:1]))
    often, fast = fig.axes[0], fig.axes[1]
    assert "hits per episode" in often.get_ylabel()
    assert "cells per move" in fast.get_ylabel()
    rec = results[0].records
    hits, speed = rec[:, COLUMN["obstacle_hits"]], rec[:, COLUMN["obstacle_speed"]]
    x, y = fast.lines[0].get_data()
    w = len(rec)  # 30 episodes: one window of all of them
    assert list(x) == [w]
    want = (speed * hits).sum() / hits.sum() if hits.sum() else np.nan
    assert np.allclose(y, [want], equal_nan=True)


def test_convergence_shows_the_gap_to_the_optimum_and_d_qstar_from_zero(world, results):
    d = data_of(world, results)
    fig = curves.fig_convergence(d)
    d1, gap, dq = fig.axes[:3]
    opt = d.yardsticks()["optimal_return"]
    x, g = gap.lines[0].get_data()
    rec = results[0].records
    assert list(x) == [10, 20, 30]
    assert np.allclose(g, opt - rec[np.array(x) - 1, COLUMN["reward"]])
    # d(Q, Q*) as its change since the first evaluation: every seed's line starts at 0
    assert all(ln.get_ydata()[0] == 0.0 for ln in dq.lines[:2])


def test_headings_are_one_short_line_inside_the_figure(world, results):
    d = data_of(world, results)
    for f in registry.load():
        fig = f.draw(d)
        title, caption = fig.texts[0], fig.texts[1]
        assert "\n" not in title.get_text() and len(title.get_text()) <= 45, f.name
        assert "\n" not in caption.get_text() and caption.get_text().startswith("setup 1")
        r = fig.canvas.get_renderer()  # text extents need no drawing
        for t in (title, caption):
            e = t.get_window_extent(r)
            assert e.x0 >= 0 and e.x1 <= fig.bbox.width and e.y1 <= fig.bbox.height, (f.name, t)


# --------------------------------------------------------------------------- maps

def test_potential_is_a_2d_field_with_p_act_arrows(world, results):
    fig = maps.fig_potential(data_of(world, results))
    ax = fig.axes[0]
    assert ax.name == "rectilinear"
    q, = [c for c in ax.collections if type(c).__name__ == "Quiver"]
    W, H = world.grid.width, world.grid.height
    pa = p_act(world.phi.reshape(1, -1), W, H, "edge")[0].reshape(H, W, 2)
    for (x, y), u, v in zip(q.get_offsets(), q.U, q.V):
        assert (u, v) == pytest.approx(tuple(pa[int(y) - 1, int(x) - 1]))
        assert not world.grid.obstacle[int(y) - 1, int(x) - 1]  # arrows on free cells only
    # the longest arrow is under half a cell: it stays inside its cell
    assert max(np.hypot(q.U, q.V)) / q.scale <= 0.45 + 1e-9


def test_ptable_puts_belief_beside_the_field_on_one_scale(world, results):
    sensed_nothing = dataclasses.replace(results[0], ptable=np.zeros_like(results[0].ptable))
    fig = maps.fig_ptable(data_of(world, [sensed_nothing]))
    a0, a1 = fig.axes[:2]
    n0, n1 = a0.images[0].norm, a1.images[0].norm
    assert (n0.vmin, n0.vmax) == (n1.vmin, n1.vmax)
    outlines = [c for c in a1.collections if type(c).__name__ == "LineCollection"
                and len(c.get_segments()) != world.grid.width + world.grid.height - 2]
    differs = int((~np.isclose(world.phi, 0.0)).sum())
    assert len(outlines[0].get_segments()) == differs
    assert f"{differs} cells" in fig.texts[1].get_text()


def test_map_only_figures_are_drawn_once_per_map(world, results):
    """Two runs on one map (another World object, other seeds): map.png is drawn once."""
    plots.MAP_PNGS.clear()
    calls = []
    entry = registry.RUN_FIGURES["map.png"]
    counted = dataclasses.replace(entry, draw=lambda d: calls.append(1) or entry.draw(d))
    other = thesis_world(parse_map(list(world.grid.rows)))
    a = plots.map_png(counted, data_of(world, results[:1]))
    b = plots.map_png(counted, data_of(other, results[1:]))
    data = registry.FigureData(other, results, map_caption="setup 1 bis", eval_every=10,
                               random_episodes=0, outside="edge")
    c = plots.map_png(counted, data)
    assert a == b and len(calls) == 2 and c != a  # a new caption is a new figure
    plots.MAP_PNGS.clear()


def test_a_shared_canvas_renders_the_same_bytes(world, results):
    """Figures of one size share a canvas (and its text cache): same pixels as alone."""
    d = data_of(world, results)
    first = png_bytes(curves.fig_reward(d))
    png_bytes(curves.fig_reward(data_of(world, results[:1])))  # another figure, same size
    assert png_bytes(curves.fig_reward(d)) == first


def test_a_helper_process_renders_part_and_a_failing_one_changes_nothing(
        world, results, tmp_path, monkeypatch):
    """With two processes a forked helper renders some figures (the bytes are those of one
    process); a figure the helper fails to render is rendered here instead."""
    parent = os.getpid()

    def marked(d):  # leaves the pid of the process that drew it
        (tmp_path / f"pid-{os.getpid()}").touch()
        return curves.fig_goal(d)

    def flaky(d):  # fails in the helper only
        if os.getpid() != parent:
            raise RuntimeError("helper failure")
        return curves.fig_reward(d)

    # by cost: a.png to the helper, c.png here, b.png to the helper
    figs = registry.Registry("figure")  # these three alone (no package to discover)
    figs.update({"a.png": registry.RunFigure("a.png", 1, marked, cost=1.0),
                 "b.png": registry.RunFigure("b.png", 2, flaky, cost=0.9),
                 "c.png": registry.RunFigure("c.png", 3, curves.fig_reward, cost=1.0)})
    monkeypatch.setattr(registry, "RUN_FIGURES", figs)
    monkeypatch.setattr(plots, "PROCESSES", 2)
    two = plots.write_figures(tmp_path / "two", world, results, title="t", eval_every=100)
    monkeypatch.setattr(plots, "PROCESSES", 1)
    one = plots.write_figures(tmp_path / "one", world, results, title="t", eval_every=100)
    assert [p.name for p in two] == ["a.png", "b.png", "c.png"]
    assert [p.read_bytes() for p in two] == [p.read_bytes() for p in one]
    pids = {int(p.name.split("-")[1]) for p in tmp_path.glob("pid-*")}
    assert parent in pids and len(pids) == 2  # a.png was drawn by the helper


def test_a_reused_frame_renders_the_bytes_of_a_fresh_figure(world, results):
    """Every run figure drawn after another run's (a reused frame: other seeds, a log axis
    or none, a legend or none) gives the bytes it gives drawn first on a fresh frame."""
    from apfcli.figures import frames

    short = dataclasses.replace(results[0], records=results[0].records[:3], d1=np.zeros(0),
                                trace=[], d_qstar=np.zeros(0))
    a, b = data_of(world, results), data_of(world, [short])
    for f in registry.load():
        if f.map_only:
            continue
        frames.clear()
        fresh_b = png_bytes(f.draw(b))
        frames.clear()
        png_bytes(f.draw(a))  # rendered: a's lazy state (ticks, legend) is on the frame
        # a's richer figure (more seeds, a log axis, a legend) leaves nothing on b's
        assert png_bytes(f.draw(b)) == fresh_b, f.name


# --------------------------------------------------------------------------- round two (issue 27)

def _with(results, **fields):
    return [dataclasses.replace(r, **{k: v[i] if isinstance(v, list) else v
                                      for k, v in fields.items()}) for i, r in enumerate(results)]


@pytest.mark.parametrize("d1", [
    [np.array([0.058, 0.04, 0.03]), np.array([0.05, 0.033, 0.021])],
    # 0.12 to 0.26 (a 3-seed run of 600 episodes): integer steps gave 0.2 alone
    [np.array([0.26, 0.2, 0.16, 0.12]), np.array([0.24, 0.21, 0.15, 0.13])]])
def test_convergence_d1_within_one_decade_has_labelled_ticks(world, results, d1):
    """d1 between 0.021 and 0.058: a decades-only log axis labels no tick at all."""
    fig = curves.fig_convergence(data_of(world, _with(results, d1=d1)))
    a1 = fig.axes[0]
    fig.canvas.draw()
    lo, hi = a1.get_ylim()
    shown = [t.get_text() for t in a1.get_yticklabels()
             if t.get_text() and lo <= t.get_position()[1] <= hi]
    assert a1.get_yscale() == "log" and len(shown) >= 3, shown


def test_convergence_d_qstar_is_not_a_flat_line(world, results):
    """A change of 0.3 % of d(Q, Q*) fills its panel instead of a line at 1.00."""
    dq = [np.array([100.0, 100.2, 100.3]), np.array([90.0, 90.1, 90.25])]
    fig = curves.fig_convergence(data_of(world, _with(results, d_qstar=dq)))
    ax = fig.axes[2]
    lo, hi = ax.get_ylim()
    assert hi - lo < 10 * 0.3, (lo, hi)
    assert np.allclose(ax.lines[0].get_ydata(), [0.0, 0.2, 0.3])


def test_convergence_panels_end_at_the_last_episode(world, results):
    fig = curves.fig_convergence(data_of(world, results))
    n = len(results[0].records)
    assert [ax.get_xlim() for ax in fig.axes[:3]] == [(0, n + 1)] * 3
    diamonds = [ln for ln in fig.axes[1].lines if ln.get_marker() == "D"]
    assert diamonds and all(not ln.get_clip_on() for ln in diamonds)  # drawn on the frame


def _legend_boxes(fig):
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    return [(lg, lg.get_window_extent(r)) for lg in fig.legends + [a.get_legend() for a in fig.axes
                                                                    if a.get_legend()]]


@pytest.mark.parametrize("draw", [curves.fig_reward, curves.fig_goal, curves.fig_collisions,
                                  curves.fig_convergence])
def test_legends_cover_no_plotting_area(world, results, draw):
    fig = draw(data_of(world, results))
    r = fig.canvas.get_renderer()
    boxes = _legend_boxes(fig)
    assert boxes
    for _, box in boxes:
        for ax in fig.axes:
            assert not box.overlaps(ax.get_window_extent(r)), (draw.__name__, ax.get_title())
        for t in fig.texts:  # nor the heading
            assert not box.overlaps(t.get_window_extent(r)), (draw.__name__, t.get_text())


def test_goal_strip_rows_do_not_blur_into_each_other(world, results):
    """Between seed rows the strip is blank: every row drawn at its own pixels."""
    from io import BytesIO

    rec = [r.records.copy() for r in results]
    for x in rec:
        x[:, COLUMN["goal"]] = 1.0  # every episode a goal: both rows solid
    fig = curves.fig_goal(data_of(world, _with(results, records=rec)))
    strip = fig.axes[1]
    img = imread(BytesIO(png_bytes(fig)))
    scale = img.shape[1] / fig.bbox.width  # saved at another dpi than drawn
    n = len(rec[0])
    x, y = strip.transData.transform((n / 2, 1.0))  # the boundary of the two rows
    col, row = int(x * scale), int(img.shape[0] - y * scale)
    assert np.allclose(img[row, col, :3], 1.0), img[row, col]
    x, y = strip.transData.transform((n / 2, 0.5))  # the middle of seed 0's row: its colour
    assert not np.allclose(img[int(img.shape[0] - y * scale), int(x * scale), :3], 1.0)


def test_trace_marks_each_move_once_and_shows_its_direction(world, results):
    fig = tr.fig_trace(data_of(world, results))
    ax = fig.axes[0]
    for r in results:
        line, = [ln for ln in ax.lines if ln.get_gid() == f"path seed {r.spec.seed}"]
        moves = tr.trace_moves(world, r.trace)
        assert len(line.get_markevery()) == len(r.trace) + 1  # S and where each move ends
        ends = line.get_xydata()[line.get_markevery()]
        assert [tuple(e) for e in ends[1:]] == [tuple(map(float, m[0][-1])) for m in moves]
    arrows = [c for c in ax.collections if c.get_gid() == "directions"]
    want = sum(m[0][0] != m[0][-1] for r in results for m in tr.trace_moves(world, r.trace))
    assert sum(len(q.U) for q in arrows) == want
    # nothing written on the grid but S and G: speeds are in the legend
    assert sorted(t.get_text() for t in ax.texts) == ["G", "S"]


def _inside_canvas(fig, artist, tol=1.0):
    """Is the artist's drawn extent inside the figure's canvas (pixels, `tol` of slack)?"""
    fig.canvas.draw()
    e = artist.get_window_extent(fig.canvas.get_renderer())
    b = fig.bbox
    return (e.x0 >= b.x0 - tol and e.y0 >= b.y0 - tol and e.x1 <= b.x1 + tol
            and e.y1 <= b.y1 + tol), (e, b)


@pytest.mark.parametrize("seeds,per_seed", [(3, 4), (2, 5), (1, 12), (4, 3), (3, 20), (8, 1),
                                            (12, 1)])
def test_trace_key_with_collision_lists_fits_the_canvas(world, results, seeds, per_seed):
    """Review: with a collision row (multi-seed runs) the two-column key ran off both edges
    of the canvas. Every seed's collision list in the key, and the key inside the canvas,
    clear of the axes and their x label."""
    moves = list(_collision_moves(world).values()) * 4
    fake = [dataclasses.replace(results[0], trace=(moves[i:] + moves[:i])[:per_seed],
                                spec=dataclasses.replace(results[0].spec, seed=i))
            for i in range(seeds)]
    fig = tr.fig_trace(data_of(world, fake))
    key = fig.legends[0]
    ok, (e, b) = _inside_canvas(fig, key)
    assert ok, f"key {e} leaves the canvas {b}"
    r = fig.canvas.get_renderer()
    ax = fig.axes[0]
    below_axes = min(ax.get_window_extent(r).y0, ax.xaxis.get_tightbbox(r).y0)
    assert e.y1 <= below_axes + 1.0, "the key overlaps the axes or their x label"
    texts = [t.get_text() for t in key.get_texts()]
    if seeds <= tr.NESTED_SEEDS:
        assert sum(t.startswith("seed ") for t in texts) == seeds


def _three_seeds(results, n=300):
    """Three seeds of n episodes (records zeroed, to be filled by a test)."""
    base = results[0]
    rec = np.zeros((n, base.records.shape[1]), base.records.dtype)
    return [dataclasses.replace(base, records=rec.copy(), spec=dataclasses.replace(
        base.spec, seed=i)) for i in range(3)]


def _band_limits(ax):
    """(lowest, highest) y of the axes' filled bands."""
    ys = np.concatenate([p.vertices[:, 1] for c in ax.collections
                         if type(c).__name__ in ("PolyCollection", "FillBetweenPolyCollection")
                         for p in c.get_paths()])
    ys = ys[np.isfinite(ys)]
    return float(ys.min()), float(ys.max())


def test_reward_band_stops_at_the_optimal_return(world, results):
    """Review: the band reached +661 where no episode earns more than the optimal +397.8."""
    res = _three_seeds(results)
    d = data_of(world, res)
    opt = d.yardsticks()["optimal_return"]
    for i, r in enumerate(res):
        r.records[:, COLUMN["reward"]] = opt if i < 2 else opt - 2000.0
    fig = curves.fig_reward(d)
    lo, hi = _band_limits(fig.axes[0])
    assert hi <= opt + 1e-9, (hi, opt)
    assert lo < opt - 500  # the band is drawn, only cut at the top
    # with random starts an episode may start off S and earn more: no cut
    fig = curves.fig_reward(data_of(world, res, random_episodes=10))
    assert _band_limits(fig.axes[0])[1] > opt + 100


def test_collision_speed_band_stays_at_or_above_1_and_the_mean_needs_every_seed(world, results):
    """Review: speed bands went down to 0.2 cells/move though every collision has |v'| ≥ 1;
    and the black "mean of 3 seeds" was drawn where one or two seeds had a collision."""
    res = _three_seeds(results)
    for i, r in enumerate(res):
        r.records[:, COLUMN["obstacle_hits"]] = 1.0
        r.records[:, COLUMN["obstacle_speed"]] = [1.0, 1.0, 4.2][i]
        if i == 2:  # seed 2 stops colliding after episode 150
            r.records[150:, COLUMN["obstacle_hits"]] = 0.0
            r.records[150:, COLUMN["obstacle_speed"]] = 0.0
    fig = curves.fig_collisions(data_of(world, res))
    fast = fig.axes[1]
    lo, hi = _band_limits(fast)
    assert lo >= 1.0 - 1e-12 and hi <= 3 * np.sqrt(2) + 1e-9
    mean, = [ln for ln in fast.lines if ln.get_color() == "k" and ln.get_linewidth() == 2.0]
    x, y = mean.get_data()
    assert np.isfinite(y[x < 150]).all()  # every seed has a collision in the window
    assert np.isnan(y[x >= 250]).all()  # seed 2 has none: no "mean of 3 seeds" there
    assert "in any seed" in " ".join(t.get_text() for t in fig.texts)


def test_collisions_key_prints_over_no_panel_title(world, results):
    """Review: the key above the top-left axes overprinted its title ("how oftenseed 0")."""
    fig = curves.fig_collisions(data_of(world, _three_seeds(results)))
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    boxes = _legend_boxes(fig)
    assert boxes
    for _, box in boxes:
        for ax in fig.axes:
            for t in (ax.title, ax._left_title, ax._right_title):
                if t.get_text():
                    assert not box.overlaps(t.get_window_extent(r)), t.get_text()
        assert box.x0 >= 0 and box.x1 <= fig.bbox.x1 and box.y1 <= fig.bbox.y1


def test_convergence_writes_q_k_plus_1_as_an_index_and_one_seed_is_no_mean(world, results):
    """Review: "Q_k+1" read as "Q_k plus 1"; a 1-seed run's note said "mean over seeds"."""
    fig = curves.fig_convergence(data_of(world, results[:1]))
    title = fig.axes[0].get_title(loc="left")
    assert "Q_{k+1}" in title and title.count("$") % 2 == 0 and "Q_k+1" not in title
    notes = " ".join(t.get_text() for t in fig.axes[2].texts)
    assert "mean over" not in notes
    fig = curves.fig_convergence(data_of(world, results))
    assert "mean over 2 seeds" in " ".join(t.get_text() for t in fig.axes[2].texts)


def test_ptable_caption_names_its_seed_and_both_panels_label_columns(world, results):
    """Review: "3 seeds … the belief is Φ on every cell" read as all seeds' (only the first
    seed's belief is drawn); the right panel had no x label; convergence's d1 panel no y
    label."""
    fig = maps.fig_ptable(data_of(world, results))
    seed = results[0].spec.seed
    assert f"seed {seed}'s belief" in fig.texts[1].get_text()
    assert all(ax.get_xlabel() == "x (column)" for ax in fig.axes[:2])
    fig = curves.fig_convergence(data_of(world, results))
    assert fig.axes[0].get_ylabel()
