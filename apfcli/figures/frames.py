"""Figure frames: one Figure with its axes per kind of figure, reused for the next one.

Creating an axes and the ticks it draws costs more than the data on it (each tick is five
artists), and a sweep draws the same kind of figure for every job. `frame(key, build)`
builds a figure once per key (its kind, size and layout) and afterwards hands the same
figure back, reset: every artist added after `build` removed (lines, images, collections,
texts, legends, colour bars), titles and axis labels cleared, data limits emptied,
autoscaling on, linear scales, the colour cycle restarted. A drawer then sets everything
it shows, every time — limits, scales, locators, labels — so a reused frame renders the
same bytes as a fresh one (tests/test_plots.py checks every run figure). Frames are kept
per process (forked writers inherit them) and rendered one at a time.
"""
from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable

from matplotlib.figure import Figure
from matplotlib.transforms import Bbox

KEPT = 24  # frames kept per process (a figure is a few hundred kB)
_FRAMES: OrderedDict[tuple, Frame] = OrderedDict()


class Frame:
    """A built figure and what it held when it was built (what a reset keeps)."""

    def __init__(self, fig: Figure, axes: list):
        self.fig, self.axes = fig, list(axes)
        self.children = {id(ax): {id(a) for a in ax._children} for ax in fig.axes}
        self.texts, self.legends = len(fig.texts), len(fig.legends)
        self.all_axes = list(fig.axes)

    def reset(self) -> None:
        """Back to what `build` made."""
        fig = self.fig
        for ax in list(fig.axes):
            if ax not in self.all_axes:  # made by a drawer (e.g. a colour bar's own)
                ax.remove()
        for ax in self.all_axes:
            keep = self.children[id(ax)]
            for a in [a for a in ax._children if id(a) not in keep]:
                a.remove()
            if ax.legend_ is not None:
                ax.legend_.remove()
            for loc in ("left", "center", "right"):
                ax.set_title("", loc=loc)
            ax.set_xlabel("")
            ax.set_ylabel("")
            if ax.get_xscale() != "linear":
                ax.set_xscale("linear")
            if ax.get_yscale() != "linear":
                ax.set_yscale("linear")
            ax.set_prop_cycle(None)
            ax.dataLim.set_points(Bbox.null().get_points())
            ax.ignore_existing_data_limits = True
            ax.viewLim.set_points(Bbox.unit().get_points())  # a new axes' view, (0, 1)²
            ax.set_autoscale_on(True)
            ax.stale = True
        del fig.texts[self.texts:]
        del fig.legends[self.legends:]
        fig.stale = True


def frame(key: tuple, build: Callable[[], tuple[Figure, list]]) -> tuple[Figure, list]:
    """(figure, axes) for `key`: built by `build()` the first time, then the same, reset."""
    f = _FRAMES.get(key)
    if f is None:
        fig, axes = build()
        f = _FRAMES[key] = Frame(fig, axes)
        while len(_FRAMES) > KEPT:
            _FRAMES.popitem(last=False)
    else:
        _FRAMES.move_to_end(key)
        f.reset()
    return f.fig, f.axes


def clear() -> None:
    """Forget every frame (the next figure of each kind is built afresh)."""
    _FRAMES.clear()
