"""Hydra callbacks the launcher tests add to an `apf -m` sweep: after each job, one JSON line
into `path`. A test copies this file beside its sweep, puts that directory on PYTHONPATH and
adds `+hydra.callbacks.X._target_=job_end_callbacks.Record` (or `.Modules`) and `.path=...`."""
from __future__ import annotations

import json
import sys

from hydra.experimental.callback import Callback

HEAVY = ("mlflow", "tensorboard", "wandb", "pyarrow", "pandas")  # packages a logger may load


class _JsonLines(Callback):
    def __init__(self, path):
        self.path = path

    def on_job_end(self, config, job_return, **kwargs):
        with open(self.path, "a") as f:
            f.write(json.dumps(self.record(config, job_return)) + "\n")


class Record(_JsonLines):
    """Every job's JobReturn: its number, status and return value."""

    def record(self, config, job_return):
        return [int(config.hydra.job.num), job_return.status.name, repr(job_return._return_value)]


class Modules(_JsonLines):
    """Which of the HEAVY packages the job's process has loaded."""

    def record(self, config, job_return):
        return sorted(m for m in HEAVY if m in sys.modules)
