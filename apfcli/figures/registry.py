"""The registry of run figures (`RUN_FIGURES`, `@run_figure`) and what every drawer gets.

A run figure is one function `(FigureData) -> Figure` registered with
`@run_figure("name.png", order=N)` in a module of this package; the modules are found by
`load()`, so adding a figure is one function in one module (docs/contributing.md).
`map_only=True` says the figure depends on the map alone (the world and the map caption,
never the seeds): it is drawn once per map and process and its PNG reused by every job on
that map. `when` (optional) says for which runs the figure exists at all; without it, every
run has it. Nothing here imports matplotlib.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..learn.records import AgentResult
from ..registry import Registry, first_line


@dataclass
class FigureData:
    """What a run figure is drawn from: the world, every seed's result, the captions."""

    world: Any  # apfcli.world.World
    results: Sequence[AgentResult]
    caption: str = ""  # the run, one line under every figure's title
    map_caption: str = ""  # the map alone, under the map-only figures' titles
    # the run's settings (figure_data reads them from its config)
    eval_every: int = field(kw_only=True)  # the k-th d1 value compares evaluations (k+1)·e, (k+2)·e
    random_episodes: int = field(kw_only=True)  # the first episodes started off S (docs/model.md §2.5)
    outside: str = field(kw_only=True)  # how Pnet reads beyond the grid (docs/model.md §4.2)
    _memo: dict = field(default_factory=dict, repr=False)

    @property
    def k(self) -> int:
        """The number of seeds."""
        return len(self.results)

    def yardsticks(self) -> dict | None:
        """The optimal and safest episode from S (docs/model.md §11), or None if the
        seeds differ in γ or max_steps (then no one optimum applies)."""
        if "yardsticks" not in self._memo:
            from ..world import optimal

            keys = {(float(r.spec.gamma), int(r.max_steps)) for r in self.results}
            self._memo["yardsticks"] = (optimal.yardsticks(self.world, *keys.pop())
                                        if len(keys) == 1 else None)
        return self._memo["yardsticks"]


@dataclass(frozen=True)
class RunFigure:
    """A registered run figure."""

    name: str  # the file in figures/
    order: int  # place in FIGURES, smallest first
    draw: Callable[[FigureData], Any]
    map_only: bool = False
    when: Callable[[FigureData], bool] | None = None
    cost: float = 1.0  # relative drawing time, to share a run's figures between processes


# the drawing modules of this package register their figures (not the helpers named here)
RUN_FIGURES: Registry[RunFigure] = Registry(
    "figure", columns=("order", "map_only", ("drawn by", lambda f: f.draw.__module__),
                       ("summary", lambda f: first_line(f.draw))),
    package=__package__, skip=("canvas", "registry", "grid", "run_figures", "style"))


def run_figure(name: str, order: int, *, map_only: bool = False,
               when: Callable[[FigureData], bool] | None = None, cost: float = 1.0):
    """Register the decorated `(FigureData) -> Figure` as the run figure `name`."""
    def register(fn):
        from .style import styled

        fn = styled(fn)  # every run figure draws in the one style (apfcli/figures/style.py)
        RUN_FIGURES.add(name, RunFigure(name, order, fn, map_only, when, cost))
        return fn
    return register


def load() -> list[RunFigure]:
    """Every registered run figure, in order (imports the drawing modules once)."""
    return sorted(RUN_FIGURES.discover().values(), key=lambda f: (f.order, f.name))


def names() -> tuple[str, ...]:
    """The registered figures' file names, in order."""
    return tuple(f.name for f in load())


# --------------------------------------------------------------------------- captions

def _num(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def run_caption(config: dict) -> str:
    """The caption line of a run's figures: setup, level and the settings that tell its
    variants apart (the level registry's params), seeds and episodes."""
    from ..agent.levels import LEVELS

    name = str(config["level"]["name"])
    parts = [f"setup {config['setup']['name']}", f"level {name}"]
    greek = {"kappa": "κ", "tau": "τ"}
    lvl = LEVELS.get(name)
    for p in (lvl.params if lvl else ()):
        v = config
        for k in p.split("."):
            v = v.get(k) if isinstance(v, dict) else None
        if v is not None:
            parts.append(f"{greek.get(p, p.split('.')[-1])} = {_num(v)}")
    if config.get("q_init") not in (None, "uniform"):
        parts.append(f"q_init = {config['q_init']}")
    prior = (config.get("potential") or {}).get("prior")
    if prior not in (None, "sensed"):
        parts.append(f"prior = {prior}")
    n = int(config.get("seeds", 1))
    parts.append(f"{n} seed{'s' if n != 1 else ''} from {config.get('seed', 0)}")
    parts.append(f"{config.get('episodes')} episodes")
    return " · ".join(parts)


def map_caption(config: dict) -> str:
    """The caption line of the map-only figures: the setup and its potential table."""
    pot = config.get("potential") or {}
    return f"setup {config['setup']['name']} · potential {pot.get('name', '?')}"
