"""One figure style (apfcli/figures/style.py): every figure apf draws has the same heading
(a bold title on the left and one caption line), colour bars that say what they show, and
is written in the configured format and resolution (figures.format, figures.dpi)."""
from __future__ import annotations

from io import BytesIO
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

import apfcli
from apfcli.errors import ConfigError
from apfcli.figures import style, write_figures
from apfcli.figures.canvas import figure_bytes
from apfcli.figures.water import water_figure
from apfcli.report.jobs import Job, flatten
from apfcli.report.sections import beyond, escape
from apfcli.run.config import FiguresConf


@pytest.fixture(scope="module")
def water_run():
    return apfcli.train(setup="2", escape="water", kappa=2.0, episodes=40, seeds=1, eval_every=10)


def _heading_ok(fig) -> None:
    assert fig._suptitle is None, "a suptitle of its own"
    title, caption = fig.texts[0], fig.texts[1]
    assert title.get_fontweight() == "bold" and title.get_ha() == "left"
    assert title.get_position()[0] < 0.05 and caption.get_position()[0] < 0.05
    assert title.get_fontsize() == style.TITLE_SIZE and caption.get_fontsize() == style.CAPTION_SIZE


def test_format_and_dpi_come_from_the_config(tmp_path, water_run):
    cfg = dict(water_run.config)
    try:
        svg = write_figures(tmp_path / "svg", water_run.world, water_run.results,
                            config={**cfg, "figures": {"format": "svg", "dpi": 200}})
        assert [p.suffix for p in svg] == [".svg"] * len(svg) and "water.svg" in [p.name for p in svg]
        assert all(p.read_bytes().lstrip().startswith(b"<?xml") for p in svg)
        sizes = {}
        for dpi in (100, 200):
            style.configure({"format": "png", "dpi": dpi})
            sizes[dpi] = imread(BytesIO(figure_bytes(water_figure(water_run.world,
                                                                   water_run.results)))).shape
        assert sizes[200][1] == pytest.approx(2 * sizes[100][1], abs=2)
    finally:
        style.configure(FiguresConf())
    assert (style.OUTPUT.format, style.OUTPUT.dpi) == ("png", 200)  # the schema's figures.*


def test_a_bad_format_or_dpi_is_a_config_error():
    with pytest.raises(ConfigError, match="figures.format: must be png, svg or pdf"):
        apfcli.run.config.from_dict({"figures.format": "gif"})
    with pytest.raises(ConfigError, match="figures.dpi"):
        apfcli.run.config.from_dict({"figures.dpi": 10})


def test_water_figure_is_in_the_house_style(water_run):
    fig = water_figure(water_run.world, water_run.results, "setup 2")
    _heading_ok(fig)
    bars = [ax for ax in fig.axes if ax.get_ylabel() and not ax.get_xlabel()
            and ax.get_position().width < 0.05]
    assert sorted(ax.get_ylabel() for ax in bars) == ["belief P", "water W"]
    maps = [ax for ax in fig.axes if ax.images]
    assert not [p for ax in maps for p in ax.patches if p.get_hatch()], "no hatching of its own"
    assert maps[0].images[0].get_cmap().name == style.CMAPS["field"]
    assert maps[1].images[0].get_cmap().name == style.CMAPS["water"]


def _job(cfg, metrics):
    cfg = {"setup": {"name": "2"}, "level": {"name": "1"}, **cfg}
    return Job(path=Path("."), summary={"config": cfg, "metrics": metrics, "seeds": [0, 1, 2]},
               overrides=[], flat=flatten(cfg))


def _m(v, h=0.1):
    return {"mean": v, "ci95": [v - h, v + h], "per_seed": [v] * 3, "n": 3}


def test_report_figures_share_the_heading(monkeypatch):
    caught = {}
    for mod in (beyond, escape):
        monkeypatch.setattr(mod, "save_figure", lambda fig, path: caught.setdefault(Path(path).stem, fig))
    ms = {m: _m(0.5) for m in ("goal_rate_last500", "obstacle_hits_per_episode", "safmet",
                               "optimal_return", "safest_return", "safest_collisions")}
    ms["r_avg"] = _m(-100.0, 20)
    rows = {k: {o: _job({"kappa": k, "escape": {"name": o}}, ms) for o in ("none", "water")}
            for k in (0.0, 2.0)}
    escape.fig_escape(rows, ["none", "water"], None, Path("escape.png"), "Escape, setup 2")
    beyond.fig_scatter([("1", _job({}, ms)), ("4", _job({}, {**ms, "r_avg": _m(-50.0, 5)}))],
                       Path("beyond.png"), "Beyond, setup 2")
    for name in ("escape", "beyond"):
        _heading_ok(caught[name])
        for ax in caught[name].axes:
            assert ax.get_title(loc="center") == "", "panel titles on the left"
    assert np.isfinite(caught["beyond"].axes[0].get_xlim()).all()


@pytest.mark.parametrize("command", ["apf-report", "potential3d", "pareto"])
def test_a_command_that_draws_sets_the_format_from_the_schema_first(command, tmp_path):
    """Figures keep no format of their own: each command configures the schema's before it
    draws (here it stops at a missing directory, after configuring)."""
    from apfcli.report import cli, pareto, potential3d

    style.OUTPUT.format, style.OUTPUT.dpi = "", 0  # as a fresh process has it
    nope = str(tmp_path / "nope")
    if command == "apf-report":
        with pytest.raises(SystemExit):
            cli.main([nope])
    else:
        main = potential3d.main if command == "potential3d" else pareto.main
        assert main([nope] if command == "potential3d" else [nope, nope]) == 2
    assert (style.OUTPUT.format, style.OUTPUT.dpi) == (FiguresConf.format, FiguresConf.dpi)
