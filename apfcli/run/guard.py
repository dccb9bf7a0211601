"""A Hydra callback that guards the output location before Hydra writes in it (docs/model.md §8, §9).

conf/config.yaml lists it under `hydra.callbacks`. Hydra saves `.hydra/` into a job's
directory before any task function runs, so a run that is to be refused must be refused
here, earlier:

- a single run: its `hydra.run.dir` is made and its lock taken (apfcli/run/lock.py) before
  Hydra writes anything; a directory another apf holds, or one that cannot be made or
  written (read-only, inside a file), ends apf with one line and exit status 2;
- a sweep: its `hydra.sweep.dir` is made and written to once, with the same errors; each
  job then takes its own directory's lock when it starts (apfcli/run/cli.py);
- both: a chosen logger's store is probed (a tracking server that cannot be reached, a
  store that cannot be written: one line, exit status 2, before anything is written).

The lock is let go when the job ends. The sweep directory is kept (apfcli/run/signals.py) for
the notes of jobs whose workers were stopped by an interrupt.
"""
from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from . import lock
from .lock import location_error
from .signals import Stop


def writable(path: Path) -> None:
    """Make `path` and write to it once; raises OSError if it cannot be used."""
    path.mkdir(parents=True, exist_ok=True)
    probe = path / f".apf-probe.{os.getpid()}"
    probe.write_bytes(b"")
    probe.unlink()


def _fail(msg: str) -> None:
    from .cli import fail

    fail(msg)


def _probe_loggers(config: DictConfig) -> None:
    """A chosen logger whose store cannot be used ends apf here, before anything is
    written, in seconds (apfcli/loggers/registry.py), not after training."""
    from ..loggers import probe_config
    from .config import ConfigError

    try:
        probe_config(OmegaConf.select(config, "logger"))
    except ConfigError as e:
        _fail(str(e))


class RunDirGuard(Callback):
    """hydra.callbacks.apf_guard: lock and check the run or sweep directory first."""

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        """A single run: take its directory's lock before Hydra writes there."""
        _probe_loggers(config)
        outdir = Path(os.path.abspath(str(OmegaConf.select(config, "hydra.run.dir"))))
        new = not outdir.exists()
        try:
            lock.acquire(outdir)
        except lock.Busy as e:
            _fail(f"hydra.run.dir: {outdir} is in use by {lock.describe(e.holder)}; wait for "
                  "it to end or choose another hydra.run.dir")
        except OSError as e:
            if new:  # made for the lock file it could not write (a full disk): nothing left
                with contextlib.suppress(OSError):
                    outdir.rmdir()
            _fail(location_error("hydra.run.dir", outdir, e))

    def on_run_end(self, config: DictConfig, **kwargs: Any) -> None:
        """Let go of the run directory."""
        lock.release(Path(os.path.abspath(str(OmegaConf.select(config, "hydra.run.dir")))))

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        """A sweep: its directory can be made and written to."""
        _probe_loggers(config)
        sweep = Path(os.path.abspath(str(OmegaConf.select(config, "hydra.sweep.dir"))))
        try:
            writable(sweep)
        except OSError as e:
            _fail(location_error("hydra.sweep.dir", sweep, e))
        Stop.sweep_dir = sweep

    def on_job_end(self, config: DictConfig, job_return: Any, **kwargs: Any) -> None:
        """Let go of the job's directory (a sweep job's, or a single run's)."""
        outdir = OmegaConf.select(config, "hydra.runtime.output_dir")
        if outdir:
            lock.release(Path(str(outdir)))
