"""logger=mlflow: one MLflow run per job, one experiment per sweep, through MLflow's client API.

The tracking store is `tracking_uri`, else $MLFLOW_TRACKING_URI, else the sqlite file
`outputs/mlflow.db` (MLflow's SQL store, as a lab runs it; `mlflow ui --backend-store-uri
sqlite:///outputs/mlflow.db` browses it). An experiment that apf creates keeps its
artifacts beside a sqlite file, in `mlartifacts/`, unless `artifact_location` says where.
A rerun of a job (resume, or the same hydra.sweep.dir again) deletes the job's earlier run,
found by its `apf.job_dir` tag, so an experiment holds one run per job.

MLflow's SQL store takes about half a millisecond per metric point, so `every` defaults to
10 here (250 points per series for 2500 episodes; docs/tracking.md gives the times).
"""
from __future__ import annotations

import os
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from .registry import backend

DEFAULT_DB = Path("outputs") / "mlflow.db"


@dataclass
class MlflowOptions:
    """conf/logger/mlflow.yaml."""

    tracking_uri: Optional[str] = None  # None: $MLFLOW_TRACKING_URI, else sqlite:///outputs/mlflow.db
    experiment: Optional[str] = None  # None: the sweep directory ("apf" for a single run)
    artifact_location: Optional[str] = None  # for an experiment apf creates; None: see above
    every: int = 10  # log the mean of each block of `every` episodes
    per_seed: bool = True  # also each seed's series (jobs of several seeds)
    figures: bool = True  # the run's figures as artifacts


def tracking_uri(opts: MlflowOptions) -> str:
    """The store to log to (module docstring)."""
    uri = opts.tracking_uri or os.environ.get("MLFLOW_TRACKING_URI")
    if uri:
        return uri
    DEFAULT_DB.parent.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{DEFAULT_DB.resolve()}"


def _artifact_root(opts: MlflowOptions, uri: str, experiment: str) -> Optional[str]:
    if opts.artifact_location:
        return opts.artifact_location
    if uri.startswith("sqlite:///"):
        db = Path(uri[len("sqlite:///"):]).resolve()
        return (db.parent / "mlartifacts" / re.sub(r"[^\w.-]+", "_", experiment)).as_uri()
    return None  # a tracking server chooses


def _experiment_id(client, name: str, artifact_location: Optional[str]) -> str:
    from mlflow.exceptions import MlflowException

    exp = client.get_experiment_by_name(name)
    if exp is None:
        try:
            return client.create_experiment(name, artifact_location=artifact_location)
        except MlflowException:  # another job of the sweep created it meanwhile
            exp = client.get_experiment_by_name(name)
            if exp is None:
                raise
    if exp.lifecycle_stage == "deleted":
        client.restore_experiment(exp.experiment_id)
    return exp.experiment_id


@backend("mlflow", MlflowOptions, requires=("mlflow",), extra="mlflow")
def write_mlflow(rec, opts: MlflowOptions) -> str:
    """Create the job's run: params, tags, step and final metrics, figures, summary.json."""
    from mlflow.entities import Metric, Param
    from mlflow.tracking import MlflowClient
    from mlflow.utils.validation import (MAX_METRICS_PER_BATCH, MAX_PARAM_VAL_LENGTH,
                                         MAX_PARAMS_TAGS_PER_BATCH)

    uri = tracking_uri(opts)
    client = MlflowClient(tracking_uri=uri)
    name = opts.experiment or rec.context.experiment
    exp = _experiment_id(client, name, _artifact_root(opts, uri, name))
    tags = rec.tags()
    job_dir = tags["apf.job_dir"]
    if "'" not in job_dir:
        for old in client.search_runs([exp], f"tags.`apf.job_dir` = '{job_dir}'"):
            client.delete_run(old.info.run_id)
    run = client.create_run(exp, run_name=rec.context.run_name, tags=tags)
    rid = run.info.run_id
    try:
        params = [Param(k, str(v)[:MAX_PARAM_VAL_LENGTH]) for k, v in rec.params().items()]
        for i in range(0, len(params), MAX_PARAMS_TAGS_PER_BATCH):
            client.log_batch(rid, params=params[i:i + MAX_PARAMS_TAGS_PER_BATCH])
        ts = int(time.time() * 1000)
        metrics = [Metric(s.name, v, ts, step) for s in rec.series(opts.every, opts.per_seed)
                   for step, v in zip(s.steps.tolist(), s.values.tolist())]
        metrics += [Metric(k, v, ts, rec.episodes) for k, v in rec.finals(opts.per_seed).items()]
        for i in range(0, len(metrics), MAX_METRICS_PER_BATCH):
            client.log_batch(rid, metrics=metrics[i:i + MAX_METRICS_PER_BATCH])
        if opts.figures:
            for p in rec.figures:
                client.log_artifact(rid, str(p), "figures")
        client.log_artifact(rid, str(rec.summary_path))
    except BaseException:
        client.set_terminated(rid, "FAILED")
        raise
    client.set_terminated(rid, "FINISHED")
    return f"{uri}, experiment {name!r}, run {rid}"
