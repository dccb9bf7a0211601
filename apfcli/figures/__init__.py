"""The figures of one run (docs/model.md §8), drawn with matplotlib on an Agg canvas.

    registry.py     the run figures' registry (`@run_figure`), FigureData, the captions
    run_figures.py  `write_figures`: every registered figure into figures/; map-only PNGs
                    drawn once per map and process
    canvas.py       making, heading and saving a figure (shared with the reports)
    frames.py       one figure per kind of figure, reset and reused (no new axes or ticks)
    grid.py         cell coordinates, obstacles, S and G, field colours
    curves.py       reward.png, goal.png, collisions.png, convergence.png
    maps.py         map.png, potential.png, ptable.png
    trace.py        trace.png
    surface.py      Φ as a 3-D terraced surface (an option, not a run figure)
    water.py        water.png, a run with escape: the water beside the belief

`FIGURES` is the registered file names in order. Importing this package does not import
matplotlib; `write_figures` and `FIGURES` do.
"""
from __future__ import annotations


def write_figures(outdir, world, results, *, config=None, title: str = "", eval_every=None):
    """Write every run figure into outdir/figures/ (run_figures.write_figures)."""
    from .run_figures import write_figures as draw
    from .water import write_water_figure

    paths = draw(outdir, world, results, config=config, title=title, eval_every=eval_every)
    if not paths or results[0].water is None:
        return paths
    from .registry import run_caption

    # a run with escape also draws water.png (docs/model.md §6.12)
    return paths + write_water_figure(paths[0].parent, world, results,
                                      title or (run_caption(config) if config else ""))


def draw_map_figures(world, results, *, config=None, title: str = "") -> int:
    """Draw the map-only figures into this process's cache (run_figures.draw_map_figures)."""
    from .run_figures import draw_map_figures as draw

    return draw(world, results, config=config, title=title)


def __getattr__(name: str):
    if name == "FIGURES":
        from .registry import names

        return names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
