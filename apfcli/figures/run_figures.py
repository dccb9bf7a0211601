"""Writing a run's figures (docs/model.md §8): every registered run figure into figures/.

`write_figures(outdir, world, results, config=...)` draws each figure of the registry
(apfcli/figures/registry.py) and writes it atomically. A figure registered `map_only`
depends on the map alone: its PNG is kept in this process (`MAP_PNGS`, a few per map) and
written again, byte for byte, for every later job on the same map, so a sweep draws it
once per map — and so do forked writers, which inherit what their parent drew
(`draw_map_figures` draws them ahead of a fork).
"""
from __future__ import annotations

import pathlib
from collections import OrderedDict
from typing import Optional, Sequence

from ..atomic import atomic_write_bytes
from ..learn.records import AgentResult
from .canvas import png_bytes
from .registry import FigureData, RunFigure, load, map_caption, run_caption

MAP_PNGS: "OrderedDict[tuple, bytes]" = OrderedDict()
MAP_PNGS_KEPT = 32  # PNGs of map-only figures kept per process (tens of kB each)


def figure_data(world, results: Sequence[AgentResult], *, config: Optional[dict] = None,
                title: str = "", eval_every: Optional[int] = None) -> FigureData:
    """What the figures of a run are drawn from. With the run's `config` (a plain dict)
    the captions, eval_every, random starts and Pnet's outside rule come from it; `title`
    (without a config) is the caption of every figure."""
    if config is None:
        return FigureData(world, list(results), caption=title, map_caption=title,
                          eval_every=int(eval_every or 100))
    start = config.get("start") or {}
    return FigureData(world, list(results), caption=run_caption(config),
                      map_caption=map_caption(config),
                      eval_every=int(eval_every or config.get("eval_every", 100)),
                      random_episodes=int(start.get("random_episodes") or 0),
                      outside=str((config.get("potential") or {}).get("outside", "edge")))


def _map_key(fig: RunFigure, data: FigureData) -> tuple:
    w = data.world
    return (fig.name, tuple(w.grid.rows), w.phi.tobytes(), data.outside, data.map_caption)


def map_png(fig: RunFigure, data: FigureData) -> bytes:
    """The PNG of a map-only figure: drawn once per map (and caption), then reused."""
    key = _map_key(fig, data)
    png = MAP_PNGS.get(key)
    if png is None:
        png = png_bytes(fig.draw(data))
        MAP_PNGS[key] = png
        while len(MAP_PNGS) > MAP_PNGS_KEPT:
            MAP_PNGS.popitem(last=False)
    else:
        MAP_PNGS.move_to_end(key)
    return png


def draw_map_figures(world, results: Sequence[AgentResult], *, config: Optional[dict] = None,
                     title: str = "") -> int:
    """Draw the map-only figures of a run into MAP_PNGS without writing them (before
    forking writers, so that every one of them inherits them); returns how many."""
    data = figure_data(world, results, config=config, title=title)
    figs = [f for f in load() if f.map_only and (f.when is None or f.when(data))]
    for f in figs:
        map_png(f, data)
    return len(figs)


def write_figures(outdir: pathlib.Path, world, results: Sequence[AgentResult], *,
                  config: Optional[dict] = None, title: str = "",
                  eval_every: Optional[int] = None) -> list[pathlib.Path]:
    """Write every run figure of docs/model.md §8 into outdir/figures/; their paths in
    registry order. `results` are the seeds of one configuration."""
    if not results:
        raise ValueError("write_figures: no results to plot")
    data = figure_data(world, results, config=config, title=title, eval_every=eval_every)
    figdir = pathlib.Path(outdir) / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    paths = []
    for f in load():
        if f.when is not None and not f.when(data):
            continue
        png = map_png(f, data) if f.map_only else png_bytes(f.draw(data))
        atomic_write_bytes(figdir / f.name, png, sync=False)
        paths.append(figdir / f.name)
    return paths
