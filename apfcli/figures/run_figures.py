"""Writing a run's figures (docs/model.md §8): every registered run figure into figures/.

`write_figures(outdir, world, results, config=...)` draws each figure of the registry
(apfcli/figures/registry.py) and writes it atomically. Two things keep it cheap:

- a figure registered `map_only` depends on the map alone: its PNG is kept in this process
  (`MAP_PNGS`, a few per map) and written again, byte for byte, for every later job on the
  same map, so a sweep draws it once per map — and so do forked writers, which inherit what
  their parent drew (`draw_map_figures` draws them ahead of a fork);
- with two CPUs or more, one forked helper renders about half of the figures while this
  process renders the rest (`PROCESSES`); it hands back PNG bytes through a pipe and writes
  nothing, so every file is written here. A helper that fails changes nothing: its figures
  are drawn here. The bytes are the same either way.
"""
from __future__ import annotations

import os
import pathlib
import pickle
import threading
from collections import OrderedDict
from collections.abc import Sequence

from ..atomic import atomic_write_bytes
from ..learn.records import AgentResult
from ..machine import usable_cpus
from . import style
from .canvas import png_bytes
from .registry import FigureData, RunFigure, load, map_caption, run_caption

# Processes that render one run's figures: None = automatic (two when this process may use
# two CPUs or more and runs no other thread, else one); 1 = this process only. Writers that
# are themselves one of several processes (the batched launcher's, apf-report's) set 1.
PROCESSES: int | None = None
MAP_PNGS: OrderedDict[tuple, bytes] = OrderedDict()
MAP_PNGS_KEPT = 32  # PNGs of map-only figures kept per process (tens of kB each)


def figure_data(world, results: Sequence[AgentResult], *, config: dict | None = None,
                title: str = "", eval_every: int | None = None) -> FigureData:
    """What the figures of a run are drawn from. With the run's `config` (a plain dict)
    the captions, eval_every, random starts and Pnet's outside rule come from it; `title`
    (without a config) is the caption of every figure."""
    if config is None:
        if eval_every is None:
            raise ValueError("figure_data: without a config, eval_every is needed")
        return FigureData(world, list(results), caption=title, map_caption=title,  # as a run of
                          eval_every=int(eval_every),  # no random starts, Pnet to the edge
                          random_episodes=0, outside="edge")
    start = config.get("start") or {}
    return FigureData(world, list(results), caption=run_caption(config),
                      map_caption=map_caption(config),
                      eval_every=int(eval_every or config.get("eval_every", 100)),
                      random_episodes=int(start.get("random_episodes") or 0),
                      outside=str((config.get("potential") or {}).get("outside", "edge")))


def _map_key(fig: RunFigure, data: FigureData) -> tuple:
    w = data.world
    return (fig.name, tuple(w.grid.rows), w.phi.tobytes(), data.outside, data.map_caption,
            style.OUTPUT.format, style.OUTPUT.dpi)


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


def draw_map_figures(world, results: Sequence[AgentResult], *, config: dict | None = None,
                     title: str = "") -> int:
    """Draw the map-only figures of a run into MAP_PNGS without writing them (before
    forking writers, so that every one of them inherits them); returns how many."""
    if config is not None:
        style.configure(config.get("figures"))
    data = figure_data(world, results, config=config, title=title)
    figs = [f for f in load() if f.map_only and (f.when is None or f.when(data))]
    for f in figs:
        map_png(f, data)
    return len(figs)


def write_figures(outdir: pathlib.Path, world, results: Sequence[AgentResult], *,
                  config: dict | None = None, title: str = "",
                  eval_every: int | None = None) -> list[pathlib.Path]:
    """Write every run figure of docs/model.md §8 into outdir/figures/; their paths in
    registry order. `results` are the seeds of one configuration."""
    if not results:
        raise ValueError("write_figures: no results to plot")
    if config is not None:
        style.configure(config.get("figures"))
    data = figure_data(world, results, config=config, title=title, eval_every=eval_every)
    figdir = pathlib.Path(outdir) / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    todo = [f for f in load() if f.when is None or f.when(data)]
    here, there = _split(todo, data) if _processes() > 1 else (todo, [])
    pngs = _render_elsewhere(there, data, here)
    paths = []
    for f in todo:
        path = figdir / style.file_name(f.name)
        atomic_write_bytes(path, pngs[f.name], sync=False)
        paths.append(path)
    return paths


def _render(f: RunFigure, data: FigureData) -> bytes:
    return map_png(f, data) if f.map_only else png_bytes(f.draw(data))


def _processes() -> int:
    if PROCESSES is not None:
        return max(1, int(PROCESSES))
    cpus = usable_cpus()
    # fork() copies only the calling thread: with another thread running (a GUI, a
    # progress bar, a worker pool's feeder) a lock it holds could never be released
    return 2 if cpus > 1 and hasattr(os, "fork") and threading.active_count() == 1 else 1


def _split(todo: list[RunFigure], data: FigureData):
    """(figures for this process, figures for the helper): about equal cost, the map-only
    figures here (their PNGs stay in this process's cache for the next run)."""
    here = [f for f in todo if f.map_only]
    there: list[RunFigure] = []
    load_here = sum(0.0 if _map_key(f, data) in MAP_PNGS else f.cost for f in here)
    load_there = 0.0
    for f in sorted((f for f in todo if not f.map_only), key=lambda f: -f.cost):
        if load_there <= load_here:
            there.append(f)
            load_there += f.cost
        else:
            here.append(f)
            load_here += f.cost
    return here, there


def _render_elsewhere(there: list[RunFigure], data: FigureData,
                      here: list[RunFigure]) -> dict[str, bytes]:
    """Every figure's PNG: `here` rendered in this process while a forked helper renders
    `there`; whatever the helper does not hand back whole is rendered here afterwards."""
    out: dict[str, bytes] = {}
    pid = None
    if there:
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the helper: render, send, leave without running any exit handler
            os.close(r)
            code = 1
            try:
                done = {}
                for f in there:
                    try:
                        done[f.name] = _render(f, data)
                    except Exception:  # noqa: BLE001 — rendered (and reported) here instead
                        pass
                with os.fdopen(w, "wb") as pipe:
                    pipe.write(pickle.dumps(done))
                code = 0
            finally:
                os._exit(code)
        os.close(w)
    try:
        for f in here:
            out[f.name] = _render(f, data)
        if pid is not None:
            with os.fdopen(r, "rb") as pipe:
                blob = pipe.read()
            _, status = os.waitpid(pid, 0)
            pid = None
            if status == 0:
                try:
                    out.update(pickle.loads(blob))
                except Exception:  # noqa: BLE001 — a broken hand-over: render here
                    pass
    finally:
        if pid is not None:  # interrupted while the helper runs: stop it, reap it
            import signal

            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
    for f in there:
        if f.name not in out:
            out[f.name] = _render(f, data)
    return out
