"""The report's figures say what they show: bounded bands, labels clear of error bars,
keys clear of bars, q = 0 apart from q = 1, paths on their cells with a seed key.

Built from synthetic jobs (no training): each figure function is called as the report
calls it, and the figure is caught before it is saved.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from apfcli.report import charts
from apfcli.report.jobs import Job, flatten
from apfcli.report.numbers import bounded
from apfcli.report.sections import kappa, levels, tau_q

MAP = ["....G", ".##..", ".....", "S...."]


def metric(mean, half, n=4):
    return {"mean": mean, "ci95": [mean - half, mean + half], "per_seed": [mean] * n, "n": n}


def job(config: dict, metrics: dict, episodes: dict | None = None, traces=None, seeds=(0, 1, 2, 3)):
    cfg = {"setup": {"name": "t"}, "level": {"name": "1"}, **config}
    summary = {"config": cfg, "metrics": metrics, "seeds": list(seeds),
               "world": {"map": MAP, "start": [1, 4], "goal": [5, 1]},
               "greedy_trace": traces or []}
    j = Job(path=Path("."), summary=summary, overrides=[], flat=flatten(cfg))
    j._episodes = episodes
    return j


@pytest.fixture
def caught(monkeypatch):
    """The figures the report functions would save, by file name."""
    figs = {}

    def save(fig, path):
        figs[Path(path).name] = fig
        return Path(path)
    for mod in (charts, kappa, levels, tau_q):
        monkeypatch.setattr(mod, "save_figure", save)
    return figs


def _draw(fig):
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def test_curves_keep_a_rate_band_in_0_1_and_merge_identical_runs(caught):
    rng = np.random.default_rng(0)
    goal = (rng.random((3, 300)) < np.array([[0.02], [0.9], [0.98]])).astype(float)
    ep = {"reward": rng.normal(size=(3, 300)), "goal": goal}
    other = {"reward": ep["reward"] + 1, "goal": goal[::-1].copy()}
    jobs = [job({"kappa": k}, {}, e) for k, e in ((20.0, ep), (25.0, ep), (5.0, other))]
    charts.fig_curves(jobs, ["κ = 20", "κ = 25", "κ = 5"], Path("c.png"), "t")
    fig = caught["c.png"]
    _, goal_ax = fig.axes[:2]
    for band in goal_ax.collections:
        y = np.concatenate([p.vertices[:, 1] for p in band.get_paths()])
        assert y.min() >= 0.0 and y.max() <= 1.0
    assert [ln.get_label() for ln in goal_ax.lines] == ["κ = 20, 25 (the same runs)", "κ = 5"]
    assert "episode" in goal_ax.get_xlabel() and "goal rate" in goal_ax.get_ylabel()


def _kappa_series():
    # κ = 5's point sits right of κ = 1's long vertical bar: a label at the usual place
    # (up and to the right of its point) would lie on it
    pts = []
    for k, (r, rh, s) in {1.0: (-750, 25, 0.023), 5.0: (-905, 120, 0.0433),
                          10.0: (-786, 100, 0.245), 15.0: (-847, 117, 2.0)}.items():
        j = job({"kappa": k}, {"r_avg": metric(r, rh), "safmet": metric(s, s * 0.2)})
        inv = 1 / s
        pts.append({"kappa": k, "job": j, "r_avg": j.metric("r_avg"), "safmet": j.metric("safmet"),
                    "inv_safmet": {"mean": inv, "ci95": [inv / 1.25, inv / 0.75], "n": 4}})
    pts.append({**pts[0], "kappa": 1.2,
                "r_avg": metric(-760, 300), "inv_safmet": {"mean": 50.0, "ci95": [49.0, 51.0]}})
    return [("", pts)]


def test_kappa_labels_cover_no_error_bar(caught):
    kappa.fig_kappa_tradeoff(_kappa_series(), Path("k.png"))
    fig = caught["k.png"]
    ax = fig.axes[0]
    r = _draw(fig)
    bars = [c for c in ax.collections if type(c).__name__ == "LineCollection"]
    pts = charts.segment_points(ax, bars)
    labels = [t for t in ax.texts if t.get_text().startswith("κ = ")]
    assert sorted(t.get_text() for t in labels) == ["κ = 1", "κ = 1.2", "κ = 10", "κ = 15",
                                                    "κ = 5"]
    for t in labels:
        assert not charts._hits(t.get_window_extent(r), pts), t.get_text()


def test_kappa_metrics_cut_the_goal_rate_interval_at_1(caught):
    pts = [{"kappa": k, "job": job({"kappa": k}, {
        "r_avg": metric(-800, 50), "safmet": metric(0.02, 0.05),
        "goal_rate_last500": metric(0.97, 0.2)})} for k in (1.0, 5.0)]
    kappa.fig_kappa_metrics([("", pts)], Path("m.png"))
    fig = caught["m.png"]
    for ax, top, bottom in ((fig.axes[1], None, 0.0), (fig.axes[2], 1.0, 0.0)):
        segs = np.concatenate([np.asarray(s) for c in ax.collections for s in c.get_segments()])
        assert segs[:, 1].min() >= bottom - 1e-12
        if top is not None:
            assert segs[:, 1].max() <= top + 1e-12
    assert bounded("goal_rate_last500", {})["bounds"] == (0.0, 1.0)


def test_table71_key_covers_no_bar(caught):
    jobs = [job({"level": {"name": lv}}, {m: metric(v, v / 10) for m in levels.TABLE71_METRICS})
            for lv, v in (("1", 1.0), ("4", 2.0), ("3c", 3.0))]
    thesis = {m: [1.0, 2.0, 3.0] for m in levels.TABLE71_METRICS}
    levels.fig_levels(jobs, [], Path("t.png"), "Table 7.1", thesis=thesis,
                      labels=["1", "4", "3c"])
    fig = caught["t.png"]
    r = _draw(fig)
    key = fig.legends[0].get_window_extent(r)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        "toolkit: mean, 95% interval", "thesis"]
    for ax in fig.axes:
        assert not key.overlaps(ax.get_window_extent(r))


def test_tau_q_sets_q0_apart_from_q1_with_a_short_legend(caught):
    taus, qs = [1.0, 5.0, 15.0, 20.0, 30.0], [0.0, 1.0, 20.0, 40.0, 60.0, 100.0]
    cells = {(t, q): job({"tau": t, "q": q}, {"r_avg": metric(-900 - 10 * t, 30)})
             for t in taus for q in qs}
    thesis = {k: -300.0 for k in cells}
    tau_q.fig_tau_q(taus, qs, cells, "r_avg", Path("q.png"), "Fig. 7.11", thesis=thesis)
    fig = caught["q.png"]
    ax_q = fig.axes[0]
    _draw(fig)
    x0, x1, x20 = ax_q.transData.transform([(0, 0), (1, 0), (20, 0)])[:, 0]
    assert x1 - x0 > 25 and x20 - x1 > 25  # pixels: no two q values on top of each other
    for ax, lines in ((fig.axes[0], taus), (fig.axes[1], qs)):
        assert len(ax.get_legend().get_texts()) == len(lines) + 2


def test_paths_are_small_multiples_on_cell_centres_with_a_seed_key(caught):
    traces = [{"cells": [[1, 4], [2, 3], [3, 3], [4, 2], [5, 1]], "collisions": [],
               "reaches_goal": True},
              {"cells": [[1, 4], [1, 3]], "reaches_goal": False,
               "collisions": [{"cell": [1, 3], "kind": "wall", "speed": 1.0}]}]
    jobs = [job({"kappa": k}, {}, traces=traces, seeds=(0, 1)) for k in (2.0, 12.0)]
    charts.fig_paths(jobs, ["κ = 2", "κ = 12"], Path("p.png"), "Setup 2")
    fig = caught["p.png"]
    panels = [ax for ax in fig.axes if ax.get_title(loc="left")]
    assert [ax.get_title(loc="left") for ax in panels] == ["κ = 2: 1/2 reach G",
                                                          "κ = 12: 1/2 reach G"]
    assert all(ax.get_xlabel() == "x (column)" for ax in panels)
    assert panels[0].get_ylabel() == "y (row)"
    for ax in panels:
        paths = [ln for ln in ax.lines if ln.get_linestyle() == "-"]
        assert [ln.get_xydata().tolist() for ln in paths] == [
            [[float(x), float(y)] for x, y in t["cells"]] for t in traces]
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        "seed 0", "seed 1", "collision", "cell on 1 of 2 paths", "cell on both paths"]


def test_segment_box_test_is_exact():
    from matplotlib.transforms import Bbox

    box = Bbox.from_extents(10, 10, 20, 20)
    seg = lambda *p: np.array([p], float).reshape(1, 2, 2)  # noqa: E731
    assert charts._hits(box, seg(15, 0, 15, 100))  # a bar through it, no end inside
    assert charts._hits(box, seg(12, 12, 12, 12))  # a point inside
    assert not charts._hits(box, seg(5, 0, 5, 100))  # beside it
    assert not charts._hits(box, seg(0, 25, 25, 50))  # a diagonal above its corner
    assert charts._hits(box, seg(0, 0, 30, 30))  # a diagonal through it


def test_kappa_metrics_draw_a_repeated_run_as_one_point(caught):
    # κ = 25 and 30 are bit for bit κ = 20's runs (level 4): not new points on the trend
    rng = np.random.default_rng(1)
    same = {"reward": rng.normal(size=(4, 50)), "goal": np.ones((4, 50))}
    other = {"reward": same["reward"] - 1, "goal": np.zeros((4, 50))}
    ms = {"r_avg": metric(-800, 50), "safmet": metric(0.5, 0.1),
          "goal_rate_last500": metric(0.5, 0.1)}
    pts = [{"kappa": k, "job": job({"kappa": k}, ms, e)}
           for k, e in ((5.0, other), (20.0, same), (25.0, same), (30.0, same))]
    kappa.fig_kappa_metrics([("", pts)], Path("m.png"))
    fig = caught["m.png"]
    for ax in fig.axes[:3]:
        trend = ax.lines[0]
        repeats = [ln for ln in ax.lines if ln.get_linestyle() == ":"]
        assert list(trend.get_xdata()) == [5.0, 20.0]
        assert sorted(ln.get_xdata()[-1] for ln in repeats) == [25.0, 30.0]
        assert all(ln.get_markerfacecolor() == "white" and ln.get_xdata()[0] == 20.0
                   for ln in repeats)
    assert "the same runs" in fig.texts[1].get_text()


def test_paths_of_the_same_runs_share_one_panel(caught):
    traces = [{"cells": [[1, 4], [2, 3], [3, 3], [4, 2], [5, 1]], "collisions": [],
               "reaches_goal": True}]
    same = {"reward": np.arange(6.0).reshape(1, 6), "goal": np.ones((1, 6))}
    other = {"reward": -same["reward"], "goal": np.zeros((1, 6))}
    jobs = [job({"kappa": k}, {}, e, traces=traces, seeds=(0,))
            for k, e in ((5.0, other), (20.0, same), (25.0, same))]
    charts.fig_paths(jobs, ["kappa=5", "kappa=20", "kappa=25"], Path("p.png"), "Greedy paths")
    panels = [ax for ax in caught["p.png"].axes if ax.get_title(loc="left")]
    assert [ax.get_title(loc="left") for ax in panels] == [
        "kappa=5: 1/1 reach G", "kappa=20, 25 (the same runs): 1/1 reach G"]
    assert all(ax.get_xlabel() == "x (column)" for ax in panels)


def test_a_path_panel_with_none_below_has_its_x_label(caught):
    traces = [{"cells": [[1, 4], [1, 3]], "collisions": [], "reaches_goal": False}]
    jobs = [job({"kappa": float(k)}, {}, traces=traces, seeds=(0,)) for k in range(5)]
    charts.fig_paths(jobs, [f"κ = {k}" for k in range(5)], Path("p.png"), "t")
    panels = [ax for ax in caught["p.png"].axes if ax.get_title(loc="left")]
    # rows of three (two columns wide): the third panel has an empty slot, the key, below it
    assert [bool(ax.get_xlabel()) for ax in panels] == [False, False, True, True, True]


# --------------------------------------------------------------------------- round two (issue 27)

def _many_kappa(n=14, open_at=None):
    """n κ with r_avg rising and 1/safmet falling, not monotone in κ order; `open_at`: the
    κ whose 1/safmet interval reaches ∞ (safmet's reaches 0)."""
    pts = []
    rng = np.random.default_rng(3)
    for i in range(n):
        k = float(i)
        r, s = -900 + 40 * i + 60 * rng.normal(), 0.05 + 0.1 * i + 0.05 * rng.random()
        j = job({"kappa": k}, {"r_avg": metric(r, 40), "safmet": metric(s, s * 0.2)})
        inv = {"mean": 1 / s, "ci95": [1 / (s * 1.2), math.inf if k == open_at else 1 / (s * 0.8)],
               "n": 4}
        pts.append({"kappa": k, "job": j, "r_avg": j.metric("r_avg"), "safmet": j.metric("safmet"),
                    "inv_safmet": inv})
    return [("", pts)]


def test_kappa_tradeoff_does_not_join_points_in_kappa_order(caught):
    kappa.fig_kappa_tradeoff(_many_kappa(), Path("k.png"))
    ax = caught["k.png"].axes[0]
    data = [ln for ln in ax.lines if len(ln.get_xdata()) == 14]
    assert data and all(ln.get_linestyle() == "None" for ln in data)
    front, = [ln for ln in ax.lines if ln.get_gid() == "non-dominated"]
    assert list(front.get_xdata()) == sorted(front.get_xdata())  # left to right, no zig-zag


def test_kappa_tradeoff_draws_an_infinite_bound_as_an_arrow(caught):
    kappa.fig_kappa_tradeoff(_many_kappa(open_at=3.0), Path("k.png"))
    ax = caught["k.png"].axes[0]
    tips = [ln for ln in ax.lines if ln.get_gid() == "open interval"]
    assert len(tips) == 1 and tips[0].get_marker() == ">"
    x_edge = ax.get_xlim()[1]
    assert tips[0].get_xdata()[0] == pytest.approx(x_edge)
    # no error-bar cap at the edge: the open end is not drawn as a finite bound
    caps = [ln for ln in ax.lines if ln.get_marker() == "|"]
    assert all(not np.isclose(ln.get_xdata(), x_edge).any() for ln in caps)


def test_kappa_labels_and_caption_stay_inside_at_many_kappa(caught):
    """Many κ with open intervals: every label inside the axes, the caption one line
    inside the figure (a note per κ ran it off the edge)."""
    series = _many_kappa()
    for p in series[0][1]:
        p["inv_safmet"] = {**p["inv_safmet"], "ci95": [p["inv_safmet"]["ci95"][0], math.inf]}
    kappa.fig_kappa_tradeoff(series, Path("k.png"))
    fig = caught["k.png"]
    ax = fig.axes[0]
    r = _draw(fig)
    box = ax.get_window_extent(r)
    labels = [t for t in ax.texts if t.get_text().startswith("κ = ")]
    assert len(labels) == 14
    for t in labels:
        e = t.get_window_extent(r)
        assert box.x0 <= e.x0 and e.x1 <= box.x1 and box.y0 <= e.y0 and e.y1 <= box.y1, t.get_text()
    caption = fig.texts[1]
    assert "\n" not in caption.get_text() and caption.get_window_extent(r).x1 <= fig.bbox.width


def test_pareto_has_fig_7_8_s_axes_like_kappa_tradeoff(caught, monkeypatch, tmp_path):
    from apfcli.figures import canvas
    from apfcli.report import pareto

    def sweep(pts, labels):
        p = np.array(pts, float)
        return pareto.SweepPoints(tmp_path, [str(i) for i in range(len(p))], labels, p,
                                  pareto.pareto_front(p))
    sweeps = {"t": sweep([(-800, 0.5), (-700, 0.9), (-900, 0.2)], ["a", "b", "c"]),
              "g": sweep([(-750, 0.6), (-850, 0.0)], ["kappa=5", "kappa=20"])}
    monkeypatch.setattr(pareto, "read_sweep", lambda d: sweeps[Path(d).name])
    monkeypatch.setattr(canvas, "save_figure", lambda fig, path: caught.setdefault("pareto", fig))
    pareto.plot_pareto(tmp_path / "t", tmp_path / "g", tmp_path / "pareto.png")
    ax = caught["pareto"].axes[0]
    kappa.fig_kappa_tradeoff(_many_kappa(), Path("k.png"))
    ref = caught["k.png"].axes[0]
    assert "1/safmet" in ref.get_xlabel().replace(" ", "") and "r_avg" in ref.get_ylabel()
    assert "1/safmet" in ax.get_xlabel().replace(" ", "") and "r_avg" in ax.get_ylabel()


def test_table71_is_two_rows_of_panels_not_a_strip(caught):
    jobs = [job({"level": {"name": lv}}, {m: metric(v, v / 10) for m in levels.TABLE71_METRICS})
            for lv, v in (("1", 1.0), ("4", 2.0), ("3c", 3.0))]
    levels.fig_levels(jobs, [], Path("t.png"), "Table 7.1", labels=["1", "4", "3c"])
    fig = caught["t.png"]
    w, h = fig.get_size_inches()
    assert w / h <= 2.0 and w <= 11, (w, h)
    panels = [ax for ax in fig.axes if ax.patches]
    assert len(panels) == 5
    assert len({round(ax.get_position().y0, 3) for ax in panels}) == 2  # two rows


def test_tau_q_error_bars_of_one_x_stand_side_by_side(caught):
    taus, qs = [1.0, 5.0, 30.0], [0.0, 40.0]
    cells = {(t, q): job({"tau": t, "q": q}, {"r_avg": metric(-900.0, 30)})
             for t in taus for q in qs}  # every line at the same values: fully stacked before
    tau_q.fig_tau_q(taus, qs, cells, "r_avg", Path("q.png"), "Fig. 7.11")
    fig = caught["q.png"]
    _draw(fig)
    ax = fig.axes[0]
    bars = [c for c in ax.collections if type(c).__name__ == "LineCollection"]
    xs = [round(float(c.get_transform().transform(c.get_segments()[0])[0, 0]), 1) for c in bars]
    assert len(bars) == len(taus) and len(set(xs)) == len(taus), xs


def test_greedy_paths_name_keys_by_their_symbols_and_show_s(caught):
    from apfcli.report.jobs import job_label

    j = job({"kappa": 0.0, "q": 40.0}, {})
    assert job_label(j, ["kappa", "q"]) == "κ = 0, q = 40"
    traces = [{"cells": [[1, 4], [1, 3]], "collisions": [], "reaches_goal": False}]
    charts.fig_paths([job({"kappa": 0.0}, {}, traces=traces, seeds=(0,))], ["κ = 0"],
                     Path("p.png"), "t")
    ax = [a for a in caught["p.png"].axes if a.get_title(loc="left")][0]
    s, = [t for t in ax.texts if t.get_text() == "S"]
    assert s.get_path_effects(), "S outlined: readable on its tinted, shaded, crossed cell"


def _review_kappa_series():
    """The review's sweep: κ = 1 beats every other κ on both axes (one non-dominated point),
    1/safmet from 0.32 to 30 (a log axis), κ = 20…35 one point just left of κ = 15's."""
    pts = []
    for k, (r, inv) in {1.0: (-700, 30.0), 5.0: (-900, 5.0), 10.0: (-860, 1.5),
                        15.0: (-847, 0.5), 20.0: (-830, 0.32), 25.0: (-830, 0.32)}.items():
        s = 1 / inv
        j = job({"kappa": k, "episodes": 500}, {"r_avg": metric(r, 30),
                                                "safmet": metric(s, s * 0.2)})
        pts.append({"kappa": k, "job": j, "r_avg": j.metric("r_avg"), "safmet": j.metric("safmet"),
                    "inv_safmet": {"mean": inv, "ci95": [inv / 1.25, inv / 0.75], "n": 4}})
    return [("", pts)]


def test_kappa_tradeoff_marks_a_single_non_dominated_point(caught):
    """Review: the caption promised a dashed line through the non-dominated κ, but none (nor
    any mark) was drawn when only one is non-dominated."""
    kappa.fig_kappa_tradeoff(_review_kappa_series(), Path("k.png"))
    fig = caught["k.png"]
    ax = fig.axes[0]
    rings = [ln for ln in ax.lines if ln.get_gid() == "non-dominated points"]
    assert len(rings) == 1 and list(rings[0].get_xdata()) == [30.0]
    assert list(rings[0].get_ydata()) == [-700]
    assert "ringed" in fig.texts[1].get_text()
    assert fig.texts[1].get_text().startswith("4 seeds × 500 episodes · ")  # review: omitted
    # several: each ringed and the dashed line through them
    kappa.fig_kappa_tradeoff(_many_kappa(), Path("k.png"))
    ax = caught["k.png"].axes[0]
    front, = [ln for ln in ax.lines if ln.get_gid() == "non-dominated"]
    rings, = [ln for ln in ax.lines if ln.get_gid() == "non-dominated points"]
    assert list(rings.get_xdata()) == list(front.get_xdata())


def test_kappa_tradeoff_log_axis_labels_plain_numbers_around_every_point(caught):
    """Review: three mathtext decade labels (10⁰, 10¹, 10²), the two leftmost points left
    of the first; and double spaces in the axis labels."""
    kappa.fig_kappa_tradeoff(_review_kappa_series(), Path("k.png"))
    fig = caught["k.png"]
    ax = fig.axes[0]
    _draw(fig)
    assert ax.get_xscale() == "log"
    ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
    texts = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
    assert len(texts) >= 3 and not any("$" in t or "^" in t for t in texts), texts
    assert min(ticks) <= 0.32 and max(ticks) >= 30.0
    assert [t.get_text() for t in ax.xaxis.get_minorticklabels() if t.get_text()] == []
    for lab in (ax.get_xlabel(), ax.get_ylabel()):
        assert "  " not in lab, lab


def test_kappa_labels_sit_nearest_their_own_point(caught):
    """Review: "κ = 15" sat above-left of the κ = 20…35 point, not next to its own."""
    for series in (_review_kappa_series(), _kappa_series()):
        kappa.fig_kappa_tradeoff(series, Path("k.png"))
        fig = caught["k.png"]
        ax = fig.axes[0]
        r = _draw(fig)
        anns = [t for t in ax.texts if t.get_text().startswith("κ = ")]
        pts = ax.transData.transform(np.array([a.xy for a in anns], float))
        for i, a in enumerate(anns):
            b = a.get_window_extent(r)
            dx = np.maximum(np.maximum(b.x0 - pts[:, 0], pts[:, 0] - b.x1), 0)
            dy = np.maximum(np.maximum(b.y0 - pts[:, 1], pts[:, 1] - b.y1), 0)
            d = np.hypot(dx, dy)
            assert d[i] <= np.delete(d, i).min() + 1e-6, a.get_text()


def test_a_marker_only_line_blocks_its_markers_not_the_gaps_between_them(caught):
    """An errorbar's points are a Line2D without a line style: segment_points joined them
    in κ order, so a label beside κ = 15 (review: placed up-left, by κ = 20…35's point)
    'hit' an imaginary line to κ = 10 and went to a far offset."""
    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    ln, = ax.plot([0, 1, 2], [0, 1, 0], ls="none", marker="o")
    segs = charts.segment_points(ax, [ln])
    assert len(segs) == 3 and np.allclose(segs[:, 0], segs[:, 1])  # the markers alone
    # the review's sweep (3 seeds × 500 episodes): every label at the first offset, up
    # and to the right of its own point
    pts = []
    for k, (inv, ci, r, rci) in {
            1.0: (42.86, (25.44, 135.8), -747.9, (-770.9, -725.0)),
            5.0: (23.08, (19.64, 27.98), -905.8, (-1028.5, -783.2)),
            10.0: (4.083, (3.189, 5.674), -786.1, (-887.9, -684.3)),
            15.0: (0.5022, (0.4345, 0.5950), -847.0, (-963.8, -730.2)),
            20.0: (0.3179, (0.2872, 0.3559), -937.0, (-986.7, -887.3))}.items():
        j = job({"kappa": k}, {"r_avg": {"mean": r, "ci95": list(rci), "per_seed": [r] * 3, "n": 3},
                               "safmet": metric(1 / inv, 0.1 / inv)})
        pts.append({"kappa": k, "job": j, "r_avg": j.metric("r_avg"), "safmet": j.metric("safmet"),
                    "inv_safmet": {"mean": inv, "ci95": list(ci), "n": 3}})
    kappa.fig_kappa_tradeoff([("", pts)], Path("k.png"))
    ax = caught["k.png"].axes[0]
    anns = {t.get_text(): t for t in ax.texts if t.get_text().startswith("κ = ")}
    assert tuple(anns["κ = 15"].xyann) == charts.OFFSETS[0]
