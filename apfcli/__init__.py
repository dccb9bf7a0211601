"""apf: safe reinforcement learning with artificial potential fields (Bhowal 2017).

    from apfcli import train
    run = train(level="1", kappa=15, setup="1", seeds=2)
    run.metrics["r_avg"]            # {"mean", "ci95", "per_seed", "n"}
    run.results[0].records["reward"]  # seed 0's reward per episode
    run.save("outputs/my_run")      # the run directory apf writes

The model is docs/model.md; the code cites its sections. The package follows the data:
world (world/) -> agent (agent/) -> learning (learn/) -> metrics (measure/) -> loggers
and figures; the run machinery (run/: the `apf` command, the config, its checks, the run
directory) ties them into runs, and reports (report/), studies (robustness/) and the
Gymnasium env (gym/) build on it. docs/contributing.md has the map.
"""
from __future__ import annotations as _annotations

# `gym.make("apf/Grid-v0")` after `import apfcli`, without importing Gymnasium here
from . import gym_registration as _gym_registration  # noqa: E402
from .errors import ConfigError

_gym_registration.install()

__version__ = "0.1.0"
__all__ = ["train", "Run", "from_dict", "ConfigError", "__version__"]

# imported on first use, so that `apf --help` and the command line's start-up do not pay
# for the trainer: name -> module
_LAZY = {"train": "api", "Run": "api", "from_dict": "run.config"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)  # the public API only (tab completion, help())
