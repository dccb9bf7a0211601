"""The Python API of `import apfcli`: `train` and its `Run` (with `save`).

    from apfcli import train
    run = train(level="3b", tau=5, q=40, setup="2", seeds=4)
    run.results[0].records["reward"]     # seed 0's reward per episode
    run.to_pandas()                      # every seed and episode (with pandas)
    run.save("outputs/my_run")           # the run directory `apf` writes

It sits above the run directory (apfcli/run/rundir.py) so that a Run can write one: the
library's run (apfcli/run/training.py) stays below the output side. Bad input of any kind is
`ConfigError` with the line `apf` prints for it (docs/model.md §9).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from .errors import ConfigError
from .run import training as _run


class Run(_run.Run):
    """A trained config: its world, one AgentResult and the metrics per seed; `save`
    writes it as a run directory."""

    def save(self, directory: str | Path, *, plots: bool = True) -> Path:
        """Write the run directory `apf` writes (docs/model.md §8): episodes.npz, figures/
        (unless plots=False), .hydra/config.yaml and summary.json last, which
        apfcli/run/verify.py, `apf-report` and `resume=true` read. An earlier run there is
        replaced; one writer at a time (.apf.lock). Returns the directory; ConfigError
        if it cannot be written."""
        from .atomic import atomic_write_bytes
        from .run import lock
        from .run.rundir import clean_temp, clear_run, write_run

        outdir = Path(directory)
        try:
            lock.acquire(outdir)
        except lock.Busy as e:
            raise ConfigError(f"{outdir}: in use by {lock.describe(e.holder)}") from None
        except OSError as e:
            raise ConfigError(lock.location_error("directory", outdir, e)) from None
        try:
            import yaml

            clean_temp(outdir)
            clear_run(outdir)
            (outdir / ".hydra").mkdir(exist_ok=True)
            atomic_write_bytes(outdir / ".hydra" / "config.yaml",
                               yaml.safe_dump(self.config, sort_keys=False).encode())
            write_run(outdir, self, plots=plots)
        except OSError as e:
            raise ConfigError(lock.location_error("directory", outdir, e)) from None
        finally:
            lock.release(outdir)
        return outdir


def train(cfg: Any | None = None, **kw: Any) -> Run:
    """Train every seed of a config: keyword overrides of the shipped defaults (the command
    line's keys: group choices by name, dotted keys inside groups), a dict of them, or a
    config from `from_dict`. Callbacks: progress(done, total), should_stop(),
    on_stage(name). Raises ConfigError before any training on bad input."""
    r = _run.train_config(cfg, **kw)
    return Run(**{f: getattr(r, f) for f in r.__dataclass_fields__})


__all__ = ["train", "Run", "ConfigError"]
