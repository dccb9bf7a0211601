"""Figures for print, round three (issue #27's review): every figure at most two columns
wide (style.PRINT_WIDTH_IN) with no text below style.MIN_FONT_PT, one colour map per
quantity, colour-blind-safe verdicts that read in greyscale, forest plots without moiré,
standstill moves marked, keys and labels where a reader needs them.

Each test fails on the drawing before this round."""
from __future__ import annotations

import numpy as np
from matplotlib.colors import to_hex
from matplotlib.patches import Rectangle
from test_robustness import _figure_summary

from apfcli.figures import style
from apfcli.robustness import figures as rob


def _print_ready(fig) -> None:
    """At most PRINT_WIDTH_IN wide, every visible text at least MIN_FONT_PT."""
    assert fig.get_figwidth() <= style.PRINT_WIDTH_IN + 1e-9, fig.get_figwidth()
    fig.canvas.draw()
    small = [(t.get_text(), t.get_fontsize()) for t in fig.findobj(lambda a: hasattr(a, "get_fontsize")
                                                                  and hasattr(a, "get_text"))
             if t.get_visible() and t.get_text().strip() and t.get_fontsize() < style.MIN_FONT_PT]
    assert not small, small
    r = fig.canvas.get_renderer()
    out = [getattr(t, "get_text", lambda: "a key")() for t in fig.texts + fig.legends
           if t.get_visible()
           and (lambda e: e.x0 < -1 or e.x1 > fig.bbox.x1 + 1)(t.get_window_extent(r))]
    assert not out, out  # the heading, the caption and the keys inside the canvas


def _grey(c) -> float:
    r, g, b = (int(to_hex(c)[i:i + 2], 16) / 255 for i in (1, 3, 5))
    return 0.299 * r + 0.587 * g + 0.114 * b


def test_verdict_colours_are_colour_blind_safe_and_differ_in_greyscale():
    """Review: holds green against does-not-hold red, the pair a red-green colour-blind
    reader cannot tell apart, and in greyscale both mid-grey."""
    c = style.VERDICT_COLOURS
    assert c["holds"].lower() != "#2e8b57" and c["does not hold"].lower() != "#c0392b"
    greys = sorted(_grey(c[v]) for v in ("holds", "does not hold", "unclear"))
    assert min(np.diff(greys)) >= 0.1, greys
    assert len({style.VERDICT_MARKERS[v] for v in ("holds", "does not hold", "unclear")}) == 3
    assert rob.COLOURS is style.VERDICT_COLOURS  # the figures draw the style's


def test_forest_is_two_columns_wide_with_readable_text_and_a_marker_per_verdict():
    """Review: 13.2 inches wide (12.6 at three panels a row) at 7 pt, unreadable in print;
    the verdicts told apart by colour alone."""
    fig = rob.forest_figure(_figure_summary())
    _print_ready(fig)
    markers = {}
    for ax in fig.axes:
        for ln in ax.lines:
            gid = str(ln.get_gid() or "")
            if gid.startswith("maps "):
                markers[gid[5:]] = ln.get_marker()
    # errorbar's data line carries no gid: read the markers from the containers
    for ax in fig.axes:
        for cont in ax.containers:
            v = str(cont.get_label())
            if v in ("holds", "does not hold", "undecided"):
                markers[v] = cont.lines[0].get_marker()
    assert len(set(markers.values())) == 3, markers


def test_forest_of_many_maps_draws_touching_bars_not_hairlines():
    """Review: 200 maps a panel were 200 hairline error bars 2-3 pixels apart: moiré at
    the raster's dpi. Now each interval is a bar one map wide, no edge, touching the next."""
    s = _figure_summary(n_maps=200)
    fig = rob.forest_figure(s)
    ax = next(a for a in fig.axes if a.get_ylabel().startswith("share of greedy"))
    assert not [c for c in ax.collections if len(getattr(c, "get_segments", lambda: [])()) > 40]
    bars = sorted((p for p in ax.patches if isinstance(p, Rectangle)), key=lambda p: p.get_x())
    assert len(bars) == 200
    assert all(p.get_width() == 1.0 and p.get_linewidth() == 0 for p in bars)
    assert all(abs(b.get_x() - (a.get_x() + 1.0)) < 1e-9 for a, b in zip(bars, bars[1:]))


def test_gallery_hatches_the_cells_that_do_not_hold():
    """Review: the verdict strip's cells differed by colour only (red and green)."""
    fig = rob.gallery_figure(_figure_summary(n_maps=6))
    hatched = [p for ax in fig.axes for p in ax.patches if p.get_hatch()]
    n_not = sum(v == "does not hold" for m in _figure_summary(n_maps=6)["maps"]
                for v in m["verdicts"].values())
    assert n_not and len(hatched) == n_not
    assert any(h.get_hatch() for lg in fig.legends for h in lg.legend_handles
               if hasattr(h, "get_hatch"))


def test_gallery_is_at_most_two_columns_wide_with_readable_numbers():
    """Review: six maps a row made it 11.4 inches wide, its strip numbers 5.5 pt."""
    _print_ready(rob.gallery_figure(_figure_summary(n_maps=24)))


# --------------------------------------------------------------------------- greedy paths

def _paths_figure(monkeypatch, n_jobs: int, standstill: bool = False):
    from test_report_figures import job

    from apfcli.report import charts

    figs = {}
    monkeypatch.setattr(charts, "save_figure", lambda fig, path: figs.setdefault("f", fig))
    traces = [{"cells": [[1, 4], [2, 3], [3, 3], [4, 2], [5, 1]], "collisions": [],
               "reaches_goal": True, **({"standstills": [[2, 3]]} if standstill else {})},
              {"cells": [[1, 4], [1, 3]], "reaches_goal": False, "collisions": []}]
    jobs = [job({"kappa": float(k)}, {}, traces=traces, seeds=(0, 1)) for k in range(n_jobs)]
    for j, k in zip(jobs, range(n_jobs)):  # not the same runs: one panel each
        j.summary["greedy_trace"] = [dict(t, moves=k) for t in traces]
    charts.fig_paths(jobs, [f"κ = {k}" for k in range(n_jobs)], "p.png", "Greedy paths")
    return figs["f"]


def test_greedy_paths_fit_two_columns_and_key_their_shade(monkeypatch):
    """Review: four panels a row made 13.4 inches at 6 pt ticks; the shade had no key."""
    fig = _paths_figure(monkeypatch, 4)
    _print_ready(fig)
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "cell on 1 of 2 paths" in texts and "cell on both paths" in texts


def test_greedy_paths_leave_no_blank_slot_and_put_the_key_in_a_spare_one(monkeypatch):
    """Review: 4 panels in rows of 4 slots left 3 blank; now 2 × 2, and 5 panels in rows of
    3 put the key in the sixth slot instead of under the figure."""
    fig = _paths_figure(monkeypatch, 4)
    panels = [ax for ax in fig.axes if ax.get_title(loc="left")]
    assert len(fig.axes) == len(panels) == 4
    assert len({round(ax.get_position().x0, 6) for ax in panels}) == 2
    fig5 = _paths_figure(monkeypatch, 5)
    fig5.canvas.draw()
    key = fig5.legends[0].get_window_extent()
    last = max(fig5.axes, key=lambda ax: ax.get_position().x0).get_window_extent()
    assert key.x0 >= last.x0 - 1 and key.y1 <= last.y0 + 1  # under the third column's panel


def test_greedy_paths_ring_a_standstill_and_key_it(monkeypatch):
    """Review: a move that stays in its cell (v' = 0) drew nothing at all."""
    fig = _paths_figure(monkeypatch, 2, standstill=True)
    rings = [ln for ax in fig.axes for ln in ax.lines if ln.get_gid() == "standstills"]
    assert len(rings) == 2 and rings[0].get_xydata().tolist() == [[2.0, 3.0]]
    assert "standstill (v' = 0)" in [t.get_text() for t in fig.legends[0].get_texts()]


def test_greedy_summary_lists_standstills_and_verify_accepts_them():
    """A standstill is a move whose path is its start cell alone (no sub-step planned)."""
    import apfcli
    from apfcli.measure.metrics import greedy_summary
    from apfcli.run.verify import _trace
    from apfcli.world.kinematics import N_ACTIONS

    w = apfcli.train(episodes=2, seeds=1, plots=False).world
    s0 = w.encode(*w.grid.start, 0, 0) if hasattr(w, "encode") else None
    if s0 is None:
        s0 = next(s for s in range(w.n_states) if w.decode(s) == (*w.grid.start, 0, 0))
    k = int(w.kin.vel_index(0, 0))
    still = next(a for a in range(N_ACTIONS) if int(w.kin.n[k, a]) == 0)
    moving = next(a for a in range(N_ACTIONS) if int(w.kin.n[k, a]) > 0
                  and not w.collision[s0 * N_ACTIONS + a])
    t = greedy_summary(w, [(s0, still), (s0, moving)])
    assert t["standstills"] == [list(w.grid.start)] and t["moves"] == 2
    _trace(t, "greedy_trace.0", (w.grid.width, w.grid.height))
    _trace({k: v for k, v in t.items() if k != "standstills"}, "old", (w.grid.width, w.grid.height))


# --------------------------------------------------------------------------- run figures

def _run_data(n_stills: int = 0):
    import dataclasses

    import apfcli
    from apfcli.figures import registry
    from apfcli.world.kinematics import N_ACTIONS

    run = apfcli.train(episodes=200, seeds=2, eval_every=50, plots=False)
    w, res = run.world, list(run.results)
    if n_stills:  # the first seed stays on S for n moves first (v' = (0, 0))
        s0 = int(res[0].trace[0][0])
        k = int(w.kin.vel_index(*w.decode(s0)[2:]))
        still = next(a for a in range(N_ACTIONS) if int(w.kin.n[k, a]) == 0
                     and not w.collision[s0 * N_ACTIONS + a])
        res[0] = dataclasses.replace(res[0], trace=[(s0, still)] * n_stills + list(res[0].trace))
    # the captions a run writes (the longest a default run has): they must fit too
    return registry.FigureData(w, res, caption=registry.run_caption(dict(run.config)),
                               map_caption=registry.map_caption(dict(run.config)),
                               eval_every=50, random_episodes=0, outside="edge")


def test_convergence_and_ptable_fit_two_columns_with_readable_text():
    """Review: convergence 13 inches (three panels in a row), ptable 11.4 (two 4.6-inch
    maps): printed two columns wide their text was 5 pt."""
    from apfcli.figures import curves, maps

    d = _run_data()
    _print_ready(curves.fig_convergence(d))
    _print_ready(maps.fig_ptable(d))


def test_phi_has_one_colour_map_in_every_run_figure():
    """Review: Φ grey in trace.png, magma in potential.png and ptable.png."""
    from apfcli.figures import maps
    from apfcli.figures import trace as tr

    d = _run_data()
    first = lambda fig: next(ax for ax in fig.axes if ax.images).images[0]  # noqa: E731
    names = {f.__name__: first(f(d)).get_cmap().name
             for f in (tr.fig_trace, maps.fig_potential, maps.fig_ptable)}
    assert set(names.values()) == {style.CMAPS["field"]}, names


def test_trace_rings_every_standstill_and_keys_it():
    """Review: a move with v' = (0, 0) left no mark: "13 moves" with 12 drawn."""
    from apfcli.figures import trace as tr

    d = _run_data(n_stills=2)
    fig = tr.fig_trace(d)
    rings = [ln for ln in fig.axes[0].lines if ln.get_gid() == "standstills"]
    start = tuple(map(float, d.world.decode(int(d.results[0].trace[0][0]))[:2]))
    want = [tr.standstills(tr.trace_moves(d.world, r.trace)) for r in d.results]
    assert len(rings) == sum(1 for w in want if w)
    assert [tuple(p) for p in rings[0].get_xydata()][:2] == [start, start]
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(f"seed 0: {len(d.results[0].trace)} moves" in t
               and f"{len(want[0])} standstills" in t for t in texts)
    assert any(t.startswith("standstill") for t in texts)


def test_a_rising_d_qstar_is_explained_on_its_panel():
    """Review: d(Q, Q*) rises in a default run, which reads as a bug. It is the metric
    (docs/model.md §11): Q* > 0 on most entries while the first updates learn penalties."""
    import dataclasses

    from apfcli.figures import curves

    d = _run_data()
    rising = [np.array([100.0, 100.2, 100.3, 100.4]), np.array([90.0, 90.1, 90.25, 90.3])]
    d.results[:] = [dataclasses.replace(r, d_qstar=v) for r, v in zip(d.results, rising)]
    note = " ".join(t.get_text() for t in curves.fig_convergence(d).axes[2].texts)
    assert "rises while updated entries learn the move penalties" in note.replace("\n", " ")
    assert "docs/model.md §11" in note


# --------------------------------------------------------------------------- κ sweep figures

def _kappa_jobs():
    from test_report_figures import job, metric

    rng = np.random.default_rng(1)
    out = []
    for i, k in enumerate((0.0, 5.0, 20.0)):
        ep = {"reward": rng.normal(size=(4, 300)) - i, "goal": (rng.random((4, 300)) < 0.3 + 0.2 * i) * 1.0}
        out.append(job({"kappa": k}, {"r_avg": metric(-800.0 - 100 * i, 20.0),
                                      "safmet": metric(0.5 * i, 0.1),
                                      "goal_rate_last500": metric(0.2 * i + 0.1, 0.05)}, ep))
    return out


def test_kappa_metrics_panels_have_y_labels_and_fit_two_columns(monkeypatch):
    """Review: no panel had a y-axis label; 11 inches wide."""
    from apfcli.report.sections import kappa

    figs = {}
    monkeypatch.setattr(kappa, "save_figure", lambda fig, path: figs.setdefault("f", fig))
    jobs = _kappa_jobs()
    kappa.fig_kappa_metrics([("", [{"kappa": j.get("kappa"), "job": j} for j in jobs])], "m.png")
    fig = figs["f"]
    _print_ready(fig)
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "mean episode reward", "mean squared\nobstacle speed", "share of episodes\nreaching G"]


def test_kappa_lines_have_the_family_colours_of_every_figure(monkeypatch):
    """Review: the κ lines of kappa_curves.png in tab10, the τ and q lines in viridis."""
    from matplotlib.colors import to_rgba

    from apfcli.report import charts

    figs = {}
    monkeypatch.setattr(charts, "save_figure", lambda fig, path: figs.setdefault("f", fig))
    jobs = _kappa_jobs()
    charts.fig_curves(jobs, [f"κ = {j.get('kappa'):g}" for j in jobs], "c.png", "κ", family=True)
    fig = figs["f"]
    _print_ready(fig)
    want = [to_rgba(c) for c in style.family_colours(3)]
    for ax in fig.axes:
        assert [to_rgba(ln.get_color()) for ln in ax.lines] == want


def test_every_run_figure_fits_two_columns_with_readable_text():
    """Review: reward and goal 8 inches, collisions 10, convergence 13, ptable 11.4."""
    from apfcli.figures import registry

    d = _run_data()
    for f in registry.load():
        if f.when is None or f.when(d):
            _print_ready(f.draw(d))


# --------------------------------------------------------------------------- REPORT.md figures

def test_report_figures_fit_two_columns_with_readable_text(monkeypatch):
    """Review: Table 7.1 10.5 inches, Figs. 7.11/7.12 12.5, escape 11, beyond 13, the
    q spread 11.5: each with its key on the right of the panels."""
    from pathlib import Path

    import test_figure_style as tfs
    from test_report_figures import job, metric

    from apfcli.report.sections import beyond, escape, levels, tau_q

    figs = {}
    for mod in (levels, tau_q, escape, beyond):
        monkeypatch.setattr(mod, "save_figure", lambda fig, path: figs.setdefault(Path(path).name, fig))
    jobs = [job({"level": {"name": lv}}, {m: metric(v, v / 10) for m in levels.TABLE71_METRICS})
            for lv, v in (("1", 1.0), ("4", 2.0), ("3c", 3.0))]
    levels.fig_levels(jobs, [], Path("t.png"), "Table 7.1", labels=["1", "4", "3c"])
    taus, qs = [1.0, 5.0, 15.0, 20.0, 30.0], [0.0, 1.0, 20.0, 40.0, 60.0, 100.0]
    cells = {(t, q): job({"tau": t, "q": q}, {"r_avg": metric(-900 - 10 * t, 30)})
             for t in taus for q in qs}
    tau_q.fig_tau_q(taus, qs, cells, "r_avg", Path("q.png"), "Fig. 7.11",
                    thesis={k: -300.0 for k in cells})
    ms = {"goal_rate_last500": tfs._m(0.5), "obstacle_hits_per_episode": tfs._m(2.0),
          "safmet": tfs._m(1.0), "r_avg": tfs._m(-100.0, 5), "optimal_return": tfs._m(400.0, 0),
          "safest_return": tfs._m(380.0, 0), "safest_collisions": tfs._m(0.0, 0)}
    rows = {k: {o: tfs._job({"kappa": k, "escape": {"name": o}}, ms) for o in ("none", "water")}
            for k in (2.0, 12.0)}
    escape.fig_escape(rows, ["none", "water"], None, Path("escape.png"), "Escape, setup 2")
    beyond.fig_scatter([("1", tfs._job({}, ms)), ("4", tfs._job({}, {**ms, "r_avg": tfs._m(-50.0, 5)}))],
                       Path("beyond.png"), "Beyond")
    assert set(figs) == {"t.png", "q.png", "escape.png", "beyond.png"}
    for name, fig in figs.items():
        _print_ready(fig)
        if name == "q.png":  # each panel's key under it, inside the canvas, over no panel
            r = fig.canvas.get_renderer()
            for ax in fig.axes:
                key = ax.get_legend().get_window_extent(r)
                assert key.y0 >= 0 and not any(key.overlaps(a.get_window_extent(r)) for a in fig.axes)


def test_water_figure_fits_two_columns_with_readable_text():
    """Review: 12.5 inches wide, its per-cell values at 6 pt."""
    import apfcli
    from apfcli.figures.water import water_figure

    r = apfcli.train(setup="2", escape="water", kappa=2.0, episodes=40, seeds=1, eval_every=10)
    _print_ready(water_figure(r.world, r.results, "setup 2"))


# ---------------------------------------------------------------- review of a full REPORT.md run

def test_tau_q_keeps_every_toolkit_bar_inside_its_axes(monkeypatch):
    """Review of a full reproduction: Figs. 7.11/7.12 took their y range from the thesis'
    values alone (the dodged bars' offset transform kept them out of the autoscaling), so
    apf's safmet (~1.2-2.7 against the thesis' 0.04-0.07) was not in the figure at all and
    the outer τ lines of r_avg were cut; the first and last bars stood on the axes' edges."""
    from pathlib import Path

    from test_report_figures import job, metric

    from apfcli.report.sections import tau_q

    figs = {}
    monkeypatch.setattr(tau_q, "save_figure", lambda fig, path: figs.setdefault("f", fig))
    taus, qs = [1.0, 5.0, 30.0], [0.0, 1.0, 100.0]
    cells = {(t, q): job({"tau": t, "q": q}, {"safmet": metric(1.0 + 0.05 * t, 0.1)})
             for t in taus for q in qs}
    tau_q.fig_tau_q(taus, qs, cells, "safmet", Path("q.png"), "Fig. 7.12",
                    thesis={k: 0.05 for k in cells})
    fig = figs["f"]
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    for ax in fig.axes:
        box = ax.get_window_extent(r)
        bars = [c for c in ax.collections if len(c.get_segments())]  # the error bars
        assert bars
        for c in bars:
            for seg in c.get_segments():
                (x0, y0), (x1, y1) = c.get_transform().transform(seg)
                assert box.x0 < min(x0, x1) and max(x0, x1) < box.x1
                assert box.y0 <= min(y0, y1) + 1e-6 and max(y0, y1) <= box.y1 + 1e-6


def test_kappa_metrics_caption_of_repeated_runs_fits_the_canvas(monkeypatch):
    """Review: with κ ≥ 20 the same runs (setup 1), the caption ran off the right edge."""
    from apfcli.report.sections import kappa

    figs = {}
    monkeypatch.setattr(kappa, "save_figure", lambda fig, path: figs.setdefault("f", fig))
    jobs = _kappa_jobs()
    pts = [{"kappa": k, "job": j} for k, j in zip((0.0, 5.0, 20.0, 25.0), jobs + jobs[-1:])]
    kappa.fig_kappa_metrics([("", pts)], "m.png")
    fig = figs["f"]
    assert any("open:" in t.get_text() for t in fig.texts)  # the repeated-runs caption
    _print_ready(fig)


def test_qspread_key_sits_inside_the_canvas(monkeypatch):
    """Review: the key of table7_2_qspread.png started mid-figure (its anchor divided by the
    bars' dodge width, not the figure's) and its last entry ran off the right edge."""
    from pathlib import Path

    from test_claims import _grid_like, _row_mean, ctx

    from apfcli.report.thesis import qspread

    figs = {}
    monkeypatch.setattr(qspread, "save_figure", lambda fig, path: figs.setdefault("f", fig))
    variants = [j for lv in ("3s", "3b_pbrs") for j in _grid_like(lv, _row_mean, 0.05)]
    for j in _grid_like("3b", _row_mean, 0.05):  # the reproduction's third variant
        j.summary["config"]["level"]["pnet_boost"] = 0.01
        j.flat["level.pnet_boost"] = 0.01
        variants.append(j)
    c = ctx(table7_2=_grid_like("3b", _row_mean, 0.05), table7_2_variants=variants)
    qspread.qspread_section(c, Path("."))
    fig = figs["f"]
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert len(labels) == 5 and "3b + Pnet boost 0.01" in labels, labels
    _print_ready(fig)
