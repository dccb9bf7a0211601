"""The figures of one run (docs/model.md §8), drawn with matplotlib on an Agg canvas.

    canvas.py       making and saving a figure (shared with the reports)
    run_figures.py  the eight PNGs of a run directory's figures/ (`write_figures`)
    water.py        water.png, a run with escape: the water beside the belief

Importing this package does not import matplotlib; `write_figures` does.
"""
from __future__ import annotations

FIGURES = ("reward.png", "goal.png", "collisions.png", "convergence.png", "ptable.png",
           "trace.png", "map.png", "potential.png")


def write_figures(outdir, world, results, title: str = "", eval_every: int = 100):
    """Write the eight figures into outdir/figures/ (run_figures.write_figures)."""
    from .run_figures import write_figures as draw
    from .water import write_water_figure

    paths = draw(outdir, world, results, title=title, eval_every=eval_every)
    # a run with escape also draws water.png (docs/model.md §6.12)
    return paths + write_water_figure(paths[0].parent, world, results, title)
