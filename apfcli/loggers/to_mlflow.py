"""logger=mlflow: one MLflow run per job, one experiment per sweep, through MLflow's client API.

The tracking store is `tracking_uri`, else $MLFLOW_TRACKING_URI, else the sqlite file
`outputs/mlflow.db` (MLflow's SQL store, as a lab runs it; `mlflow ui --backend-store-uri
sqlite:///outputs/mlflow.db` browses it). An experiment that apf creates keeps its
artifacts beside a sqlite file, in `mlartifacts/`, unless `artifact_location` says where.
A rerun of a job (resume, or the same hydra.sweep.dir again) deletes the job's earlier run,
found by its `apf.job_dir` tag, so an experiment holds one run per job.

MLflow's SQL store takes about half a millisecond per metric point, so `every` defaults to
10 here (250 points per series for 2500 episodes; docs/tracking.md gives the times).

`probe` checks the store before anything runs, in a second or two: a tracking server that
cannot be reached, a sqlite file (or the folder it would be made in) that cannot be
written. MLflow itself retries such a store for minutes (7 HTTP retries with exponential
back-off, ten attempts at a sqlite engine), per job. While logging, apf gives MLflow's HTTP
client 2 retries and a 20 s timeout unless $MLFLOW_HTTP_REQUEST_MAX_RETRIES or
$MLFLOW_HTTP_REQUEST_TIMEOUT say otherwise, so a server that goes away during a sweep
costs each job seconds, not minutes, before its warning.
"""
from __future__ import annotations

import contextlib
import os
import re
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Optional
from urllib.parse import urlsplit

from .registry import backend

DEFAULT_DB = Path("outputs") / "mlflow.db"
PROBE_TIMEOUT = 3.0  # seconds: connecting to a tracking server, waiting for a sqlite lock
HTTP_DEFAULTS = {"MLFLOW_HTTP_REQUEST_MAX_RETRIES": "2", "MLFLOW_HTTP_REQUEST_TIMEOUT": "20"}


@dataclass
class MlflowOptions:
    """conf/logger/mlflow.yaml."""

    tracking_uri: Optional[str] = None  # None: $MLFLOW_TRACKING_URI, else sqlite:///outputs/mlflow.db
    experiment: Optional[str] = None  # None: the sweep directory ("apf" for a single run)
    artifact_location: Optional[str] = None  # for an experiment apf creates; None: see above
    every: int = 10  # log the mean of each block of `every` episodes
    per_seed: bool = True  # also each seed's series (jobs of several seeds)
    figures: bool = True  # the run's figures as artifacts


def tracking_uri(opts: MlflowOptions, make: bool = True) -> str:
    """The store to log to (module docstring); `make`: the default store's folder too."""
    uri = opts.tracking_uri or os.environ.get("MLFLOW_TRACKING_URI")
    if uri:
        return uri
    if make:
        DEFAULT_DB.parent.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{DEFAULT_DB.resolve()}"


def probe(opts: MlflowOptions) -> Optional[str]:
    """What is wrong with the store, as "<key>: <what>", or None (module docstring)."""
    uri = tracking_uri(opts, make=False)
    key = ("logger.mlflow.tracking_uri" if opts.tracking_uri else "MLFLOW_TRACKING_URI"
           if os.environ.get("MLFLOW_TRACKING_URI") else "logger.mlflow (its default store)")
    parts = urlsplit(uri)
    if parts.scheme in ("http", "https"):
        port = parts.port or (443 if parts.scheme == "https" else 80)
        try:
            socket.create_connection((parts.hostname or "localhost", port),
                                     timeout=PROBE_TIMEOUT).close()
        except OSError as e:
            why = e.strerror or str(e) or type(e).__name__
            return (f"{key}: the tracking server {uri} cannot be reached ({why}); start it, "
                    "or choose another store")
        return None
    if parts.scheme == "sqlite":
        path = uri[len("sqlite://"):].split("?", 1)[0]
        path = path[1:] if path.startswith("/") else path  # sqlite:///rel, sqlite:////abs
        problem = _sqlite_problem(Path(path)) if path not in ("", ":memory:") else None
        return f"{key}: {uri}: {problem}" if problem else None
    if parts.scheme in ("", "file"):  # a local folder store
        problem = _folder_problem(Path(parts.path if parts.scheme else uri))
        return f"{key}: {uri}: {problem}" if problem else None
    return None  # databricks, a database server, ...: MLflow's own errors


def _sqlite_problem(db: Path) -> Optional[str]:
    """Why the sqlite file cannot be written, or None."""
    import sqlite3

    if not db.exists():
        return _folder_problem(db.parent)
    if not db.is_file():
        return "not a file"
    try:
        con = sqlite3.connect(f"file:{db.absolute()}?mode=rw", uri=True, timeout=PROBE_TIMEOUT)
        try:  # a write that is rolled back: a read-only file (or folder) refuses it
            con.execute("BEGIN IMMEDIATE")
            con.execute("CREATE TABLE apf_write_probe (x)")
            con.rollback()
        finally:
            con.close()
    except sqlite3.Error as e:
        return f"cannot be written ({e})"
    return None


def _folder_problem(d: Path) -> Optional[str]:
    """Why files cannot be made in folder d (or where it would be made), or None."""
    d = Path(os.path.abspath(d))
    while not os.path.exists(d) and d != d.parent:
        d = d.parent
    if not os.path.isdir(d):
        return f"{d} is a file, not a folder"
    if not os.access(d, os.W_OK | os.X_OK):  # EROFS too, also for root
        return f"{d} cannot be written"
    return None


@contextlib.contextmanager
def _http_defaults() -> Iterator[None]:
    """HTTP_DEFAULTS in the environment while logging, where not set already."""
    added = [k for k in HTTP_DEFAULTS if k not in os.environ]
    os.environ.update({k: HTTP_DEFAULTS[k] for k in added})
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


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


@backend("mlflow", MlflowOptions, requires=("mlflow",), extra="mlflow", probe=probe)
def write_mlflow(rec, opts: MlflowOptions) -> str:
    """Create the job's run: params, tags, step and final metrics, figures, summary.json."""
    with _http_defaults():
        return _write(rec, opts)


def _write(rec, opts: MlflowOptions) -> str:
    from mlflow.entities import Metric, Param
    from mlflow.tracking import MlflowClient
    from mlflow.utils.validation import MAX_METRICS_PER_BATCH, MAX_PARAM_VAL_LENGTH, MAX_PARAMS_TAGS_PER_BATCH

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
