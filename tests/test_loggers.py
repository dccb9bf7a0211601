"""The `logger` group against real stores, and apf-report's tidy tables (docs/tracking.md).

One κ sweep (`apf -m level=1 kappa=0,10,20 seeds=2 logger=[csv,tensorboard,mlflow,...]`,
few episodes) runs through the real command line; each store is then read back with its
own reader: MLflow's client on the sqlite store, TensorBoard's EventAccumulator, the CSV
files, W&B's offline run file. A backend whose package is missing is left out of the sweep
and its test skips. The values read back are checked against the job's episodes.npz and
summary.json, which are checked against training without any logger.
"""
from __future__ import annotations

import csv
import importlib.util
import io
import json
import os
import re
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from apfcli.learn import FIELDS
from apfcli.loggers import BACKENDS
from apfcli.run.config import ConfigError

ROOT = Path(__file__).resolve().parents[1]
APF = str(Path(sys.executable).with_name("apf"))
EPISODES, EVAL_EVERY, KAPPAS = 60, 20, (0, 10, 20)
SWEEP = ["level=1", "kappa=0,10,20", "seeds=2", f"episodes={EPISODES}",
         f"eval_every={EVAL_EVERY}", "plots=false", "progress=false"]
FIGURES = {"reward", "goal", "collisions", "convergence", "ptable", "trace", "map", "potential"}
HAVE = {n: importlib.util.find_spec(n) is not None
        for n in ("tensorboard", "mlflow", "wandb", "pyarrow", "pandas")}
os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")  # no traffic off this machine


def _apf(args, cwd, env=None):
    env = {**os.environ, "WANDB_SILENT": "true", "MLFLOW_TRACKING_URI": "",
           "MLFLOW_DISABLE_TELEMETRY": "true", **(env or {})}
    return subprocess.run([APF, *args], cwd=cwd, capture_output=True, text=True, timeout=600,
                          env=env)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """The κ sweep with every installed logger; returns (sweep dir, tmp dir, loggers)."""
    tmp = tmp_path_factory.mktemp("tracked")
    loggers = ["csv"] + [n for n in ("tensorboard", "mlflow", "wandb") if HAVE[n]]
    p = _apf(["-m", *SWEEP, f"logger=[{','.join(loggers)}]", f"hydra.sweep.dir={tmp / 'sw'}",
              *([f"logger.mlflow.tracking_uri=sqlite:///{tmp / 'mlflow.db'}"]
                if "mlflow" in loggers else [])], cwd=tmp)
    assert p.returncode == 0, p.stderr
    for name in loggers:
        assert len(re.findall(rf"logged to {name} in", p.stdout)) == 3, (name, p.stdout, p.stderr)
    return tmp / "sw", tmp, loggers


def _job(sw: Path, i: int):
    s = json.loads((sw / str(i) / "summary.json").read_text())
    return s, np.load(sw / str(i) / "episodes.npz")


def _blocks(x: np.ndarray, every: int) -> np.ndarray:
    return x.reshape(x.shape[0], -1, every).mean(axis=2)


@pytest.fixture(scope="module")
def drawn(sweep):
    """Job 1 of the sweep trained again in this process and logged with every installed
    logger, with a figure of each name listed in its summary.json: small images of their
    own (drawing the real eight costs ~7 s of CPU; tests/test_figures.py checks those)."""
    import matplotlib.image

    import apfcli
    from apfcli.loggers import log_job
    from apfcli.run.rundir import add_files, write_run

    _, tmp, loggers = sweep
    run = apfcli.train(level="1", kappa=10, seeds=2, episodes=EPISODES, eval_every=EVAL_EVERY)
    out = tmp / "drawn"
    write_run(out, run, plots=False)
    (out / "figures").mkdir()
    for i, name in enumerate(sorted(FIGURES)):  # each image different, so bytes tell them apart
        matplotlib.image.imsave(out / "figures" / f"{name}.png", np.eye(8)[:, ::-1] * i + np.eye(8))
    add_files(out, [f"figures/{n}.png" for n in sorted(FIGURES)])
    chosen = {n: ({"tracking_uri": f"sqlite:///{tmp / 'mlflow.db'}"} if n == "mlflow" else {})
              for n in loggers}
    assert log_job({"logger": chosen}, run, out) == loggers
    return out, run


def test_logging_does_not_change_learning(sweep, drawn):
    sw, _, _ = sweep
    s, ep = _job(sw, 1)
    _, run = drawn  # trained without any logger running alongside
    for f in FIELDS:
        assert np.array_equal(ep[f], np.stack([r.records[:, FIELDS.index(f)] for r in run.results])), f
    assert s["metrics"]["r_avg"] == run.metrics["r_avg"]


def test_mlflow_store_holds_one_run_per_job_with_params_histories_and_figures(sweep):
    pytest.importorskip("mlflow")
    from mlflow.tracking import MlflowClient

    sw, tmp, _ = sweep
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp / 'mlflow.db'}")
    exp = client.get_experiment_by_name(str(sw))
    runs = client.search_runs([exp.experiment_id])
    assert sorted(float(r.data.params["kappa"]) for r in runs) == list(KAPPAS)
    for r in runs:
        i = int(r.data.tags["apf.job_num"])
        s, ep = _job(sw, i)
        assert r.info.status == "FINISHED"
        assert r.info.run_name == f"{i}: kappa={KAPPAS[i]}"
        assert r.data.tags["apf.job_dir"] == str((sw / str(i)).resolve())
        assert (r.data.params["level"], r.data.params["seeds"], r.data.params["setup"]) == ("1", "2", "1")
        assert "logger" not in r.data.params and "logger.mlflow.every" not in r.data.params
        hist = client.get_metric_history(r.info.run_id, "episode/reward")  # every = 10
        assert [h.step for h in sorted(hist, key=lambda h: h.step)] == list(range(10, EPISODES + 1, 10))
        want = _blocks(ep["reward"], 10)
        got = {h.step: h.value for h in hist}
        assert np.allclose([got[st] for st in range(10, EPISODES + 1, 10)], want.mean(0))
        seed1 = {h.step: h.value for h in client.get_metric_history(r.info.run_id, "episode/goal/seed_1")}
        assert np.allclose([seed1[st] for st in sorted(seed1)], _blocks(ep["goal"], 10)[1])
        d1 = client.get_metric_history(r.info.run_id, "eval/d1")
        assert sorted(h.step for h in d1) == [40, 60]
        m = s["metrics"]["safmet"]
        assert r.data.metrics["final/safmet"] == pytest.approx(m["mean"])
        assert m["ci95"] == [None, None]  # two seeds: no interval, none logged
        assert "final/safmet/ci95_hi" not in r.data.metrics
        assert r.data.metrics["final/safmet/seed_0"] == pytest.approx(m["per_seed"][0])
        assert [a.path for a in client.list_artifacts(r.info.run_id)] == ["summary.json"]  # plots=false


def test_mlflow_rerun_of_a_job_replaces_its_run(sweep):
    pytest.importorskip("mlflow")
    from mlflow.tracking import MlflowClient

    from apfcli.loggers import BACKENDS, JobContext, record_of
    from apfcli.loggers.to_mlflow import MlflowOptions
    from apfcli.run.rundir import load_results

    sw, tmp, _ = sweep
    uri = f"sqlite:///{tmp / 'mlflow.db'}"
    _, _, results = load_results(sw / "2")
    rec = record_of(type("R", (), {"results": results}), sw / "2",
                    JobContext(sw / "2", str(sw), "2: again", job_num=2, sweep_dir=str(sw)))
    BACKENDS["mlflow"].write(rec, MlflowOptions(tracking_uri=uri, figures=False))
    client = MlflowClient(tracking_uri=uri)
    runs = client.search_runs([client.get_experiment_by_name(str(sw)).experiment_id])
    assert len(runs) == 3
    assert [r.info.run_name for r in runs if r.data.tags["apf.job_num"] == "2"] == ["2: again"]


def test_tensorboard_event_files_read_back(sweep):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    from tensorboard.plugins.hparams import plugin_data_pb2

    sw, _, _ = sweep
    for i, kappa in enumerate(KAPPAS):
        s, ep = _job(sw, i)
        ea = EventAccumulator(str(sw / str(i) / "tensorboard"),
                              size_guidance={"scalars": 0, "images": 0})
        ea.Reload()
        rew = ea.Scalars("episode/reward")
        assert [e.step for e in rew] == list(range(1, EPISODES + 1))
        assert np.allclose([e.value for e in rew], ep["reward"].mean(0), rtol=1e-6)
        wall = ea.Scalars("episode/wall_speed/seed_1")
        assert np.allclose([e.value for e in wall], ep["wall_speed"][1], rtol=1e-6)
        assert ea.Scalars("final/r_avg")[0].value == pytest.approx(s["metrics"]["r_avg"]["mean"])
        assert ea.Scalars("final/r_avg")[0].step == EPISODES
        assert [e.step for e in ea.Scalars("eval/d_qstar")] == [20, 40, 60]
        assert ea.Tags()["images"] == []  # plots=false
        hp = plugin_data_pb2.HParamsPluginData.FromString(
            ea.PluginTagToContent("hparams")["_hparams_/session_start_info"])
        assert hp.session_start_info.hparams["kappa"].number_value == kappa
        assert hp.session_start_info.hparams["level"].string_value == "1"


def _read_csv(path: Path) -> list[dict]:
    return list(csv.DictReader(io.StringIO(path.read_text())))


def test_csv_files_hold_series_finals_and_params(sweep):
    sw, _, _ = sweep
    s, ep = _job(sw, 0)
    d = sw / "0" / "csv"
    rows = _read_csv(d / "metrics.csv")
    assert [int(r["step"]) for r in rows] == list(range(1, EPISODES + 1))
    for f in FIELDS:
        assert [float(r[f"episode/{f}"]) for r in rows] == list(ep[f].mean(0)), f
        assert [float(r[f"episode/{f}/seed_0"]) for r in rows] == list(ep[f][0]), f
    d1 = {int(r["step"]): r["eval/d1"] for r in rows}
    assert [st for st, v in d1.items() if v] == [40, 60]
    assert float(d1[40]) == ep["d1"][:, 0].mean()
    final = {r["metric"]: r for r in _read_csv(d / "final.csv")}
    m = s["metrics"]["goal_rate"]
    assert float(final["goal_rate"]["mean"]) == m["mean"]
    assert [float(final["goal_rate"][f"seed_{sd}"]) for sd in (0, 1)] == m["per_seed"]
    assert final["goal_rate"]["ci95_lo"] == "" and m["ci95"][0] is None  # two seeds: none
    params = {r["key"]: r["value"] for r in _read_csv(d / "params.csv")}
    assert (params["kappa"], params["level"], params["setup"], params["seeds"]) == ("0.0", "1", "1", "2")
    assert json.loads(params["setup.map"]) == s["config"]["setup"]["map"]


def test_batched_launcher_logs_what_the_basic_one_logs_and_loads_no_other_backend(sweep):
    sw, tmp, _ = sweep
    shutil.copy(Path(__file__).with_name("job_end_callbacks.py"), tmp)  # the packages loaded
    env = {"PYTHONPATH": str(tmp)}
    p = _apf(["-m", *SWEEP, "logger=csv", "hydra/launcher=batched", "plots=false",
              f"hydra.sweep.dir={tmp / 'batched'}", "+hydra.callbacks.m._target_=job_end_callbacks.Modules",
              f"+hydra.callbacks.m.path={tmp / 'modules.jsonl'}"], cwd=tmp, env=env)
    assert p.returncode == 0, p.stderr
    for i in range(3):
        for name in ("metrics.csv", "final.csv"):
            assert (tmp / "batched" / str(i) / "csv" / name).read_bytes() == \
                (sw / str(i) / "csv" / name).read_bytes(), (i, name)
        params = lambda d: [r for r in _read_csv(d / "csv" / "params.csv") if r["key"] != "plots"]  # noqa: E731
        assert params(tmp / "batched" / str(i)) == params(sw / str(i))
        assert not (tmp / "batched" / str(i) / "tensorboard").exists()
    # logger=csv imports none of the other backends' packages, nor pandas or pyarrow
    assert (tmp / "modules.jsonl").read_text().splitlines() == ["[]"] * 3


def _wandb_records(path: Path) -> list:
    """Every record of a W&B run file (its LevelDB-style log: a 7-byte header, then 32 KiB
    blocks of chunks, each with a 7-byte header: crc, length, type full/first/middle/last)."""
    from wandb.proto import wandb_internal_pb2 as pb

    data = path.read_bytes()
    assert data[:4] == b":W&B"
    pos, buf, out = 7, b"", []
    while pos + 7 <= len(data):
        left = 32768 - pos % 32768
        if left < 7:
            pos += left
            continue
        _, length, kind = struct.unpack("<IHB", data[pos:pos + 7])
        if kind == 0:
            pos += left
            continue
        chunk, pos = data[pos + 7:pos + 7 + length], pos + 7 + length
        buf = chunk if kind in (1, 2) else buf + chunk
        if kind in (1, 4):
            r = pb.Record()
            r.ParseFromString(buf)
            out.append(r)
    return out


def test_wandb_offline_run_files(sweep):
    pytest.importorskip("wandb")
    sw, _, _ = sweep
    s, ep = _job(sw, 2)
    (run_file,) = (sw / "2" / "wandb").glob("offline-run-*/run-*.wandb")
    recs = _wandb_records(run_file)
    run = next(r.run for r in recs if r.WhichOneof("record_type") == "run")
    assert (run.display_name, run.run_group, run.project) == ("2: kappa=20", str(sw), "apf")
    config = {u.key: json.loads(u.value_json) for u in run.config.update}
    assert config["kappa"] == 20 and config["level"]["name"] == "1"
    history = [{(i.key or "/".join(i.nested_key)): i.value_json for i in r.history.item}
               for r in recs if r.WhichOneof("record_type") == "history"]
    reward = [float(h["episode/reward"]) for h in history if "episode/reward" in h]
    assert np.allclose(reward, _blocks(ep["reward"], 10).mean(0))
    summary = {}
    for r in recs:
        if r.WhichOneof("record_type") == "summary":
            summary.update({(u.key or "/".join(u.nested_key)): u.value_json for u in r.summary.update})
    assert float(summary["final/r_avg"]) == pytest.approx(s["metrics"]["r_avg"]["mean"])


def test_figures_reach_every_backend(sweep, drawn):
    out, _ = drawn
    _, tmp, loggers = sweep
    pngs = {p.stem: p.read_bytes() for p in (out / "figures").glob("*.png")}
    assert set(pngs) == FIGURES
    if "mlflow" in loggers:
        from mlflow.tracking import MlflowClient

        client = MlflowClient(tracking_uri=f"sqlite:///{tmp / 'mlflow.db'}")
        (r,) = client.search_runs([client.get_experiment_by_name("apf").experiment_id])
        assert (r.info.run_name, r.data.tags["apf.job_dir"]) == ("drawn", str(out.resolve()))
        figs = {Path(a.path).stem for a in client.list_artifacts(r.info.run_id, "figures")}
        assert figs == FIGURES
        local = client.download_artifacts(r.info.run_id, "figures/reward.png", str(tmp / "dl"))
        assert Path(local).read_bytes() == pngs["reward"]
    if "tensorboard" in loggers:
        from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

        ea = EventAccumulator(str(out / "tensorboard"), size_guidance={"images": 0})
        ea.Reload()
        assert {t.split("/")[1] for t in ea.Tags()["images"]} == FIGURES
        img = ea.Images("figures/trace")[0]
        assert (img.step, img.encoded_image_string) == (EPISODES, pngs["trace"])
    if "wandb" in loggers:
        media = {p.name.split("_")[0] for p in out.glob("wandb/offline-run-*/files/media/images/figures/*.png")}
        assert media == FIGURES


# --------------------------------------------------------------------------- tidy tables

def test_report_writes_tidy_tables_that_pandas_reads(sweep):
    pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    import pandas as pd

    from apfcli.measure.metrics import RUN_METRICS
    from apfcli.report.jobs import load_jobs, swept_keys
    from apfcli.report.tidy import write_tidy

    sw, _, _ = sweep
    jobs = load_jobs([sw], quiet=True)
    assert [p.name for p in write_tidy(jobs, swept_keys(jobs), sw)] == ["results.parquet",
                                                                        "episodes.parquet"]
    r = pd.read_parquet(sw / "results.parquet")
    assert list(r.columns) == ["job", "setup", "level", "kappa", "seed", "metric", "value"]
    assert len(r) == 3 * 2 * len(RUN_METRICS)
    s, ep = _job(sw, 1)
    row = r[(r.kappa == 10) & (r.seed == 1) & (r.metric == "r_avg")]
    assert row.value.tolist() == [s["metrics"]["r_avg"]["per_seed"][1]]
    e = pd.read_parquet(sw / "episodes.parquet")
    assert list(e.columns) == ["job", "setup", "level", "kappa", "seed", "episode", *FIELDS,
                               "d1", "d_qstar"]
    assert len(e) == 3 * 2 * EPISODES
    one = e[(e.kappa == 10) & (e.seed == 0)].sort_values("episode")
    assert one.reward.tolist() == ep["reward"][0].tolist()
    assert one.dropna(subset=["d_qstar"]).episode.tolist() == [20, 40, 60]
    # the documented examples run as written, against this sweep
    page = (ROOT / "docs" / "tracking.md").read_text()
    codes = re.findall(r"```python\n(import pandas as pd\n.*?)```", page, re.S)
    assert len(codes) == 2 and all(len(c.strip().splitlines()) == 3 for c in codes)
    out = _run_doc_example(codes[0], sw)
    assert list(out.index) == [0.0, 10.0, 20.0]
    assert out["mean"][20.0] == pytest.approx(_job(sw, 2)[0]["metrics"]["safmet"]["mean"])
    rate = _run_doc_example(codes[1], sw)
    assert list(rate.columns) == [0.0, 10.0, 20.0] and len(rate) == 1  # one block of 100


def _run_doc_example(code: str, sw: Path):
    """The page's three lines with its sweep directory replaced; the last line's value."""
    lines = code.replace("outputs/kappa", str(sw)).strip().splitlines()
    env: dict = {}
    exec("\n".join(lines[:-1]), env)
    return eval(lines[-1], env)


def test_tidy_tables_fall_back_to_csv_without_pyarrow(sweep, tmp_path, monkeypatch):
    pytest.importorskip("pandas")
    import pandas as pd

    from apfcli.report import tidy
    from apfcli.report.jobs import load_jobs, swept_keys

    sw, _, _ = sweep
    jobs = load_jobs([sw], quiet=True)
    monkeypatch.setattr(tidy, "have_pyarrow", lambda: False)
    paths = tidy.write_tidy(jobs, swept_keys(jobs), tmp_path)
    assert [p.name for p in paths] == ["results.csv", "episodes.csv"]
    r = pd.read_csv(tmp_path / "results.csv")
    assert list(r.columns) == ["job", "setup", "level", "kappa", "seed", "metric", "value"]
    s, ep = _job(sw, 0)
    got = r[(r.job == 0) & (r.metric == "safmet")].value.tolist()
    assert got == s["metrics"]["safmet"]["per_seed"]
    e = pd.read_csv(tmp_path / "episodes.csv")
    assert e[(e.job == 2) & (e.seed == 1)].epsilon.tolist() == _job(sw, 2)[1]["epsilon"][1].tolist()


# --------------------------------------------------------------------------- config and failures

def _check(*overrides):
    from apfcli.run.preflight import check_command_line

    return check_command_line(list(overrides))


def test_logger_group_composes_one_or_several_backends():
    from apfcli import from_dict

    several = ["csv", "tensorboard"] if HAVE["tensorboard"] else ["csv"]
    cfg = from_dict(logger=several, **{"logger.csv.every": 5})
    assert list(cfg.logger) == several and cfg.logger.csv.every == 5


@pytest.mark.parametrize("overrides,message", [
    (["logger=csv", "logger.csv.every=0"], "logger.csv.every: must be >= 1, got 0"),
    (["logger=csv", "logger.csv.every=often"], "logger.csv.every: must be an integer, got 'often'"),
    (["logger=csv", "+logger.csv.evry=2"], "logger.csv.evry: unknown key (known: every, per_seed)"),
    # the choices are the registry's: a new logger is its module and YAML file alone
    (["logger=nope"], "logger: unknown option 'nope' (choose from "
                      + ", ".join(sorted([*BACKENDS, "none"])) + ")"),
    (["+logger.nope.every=1"], "logger.nope: unknown logger (choose from "
                               + ", ".join(sorted(BACKENDS)) + ")"),
])
def test_bad_logger_settings_are_one_line(overrides, message):
    with pytest.raises(ConfigError) as e:
        _check(*overrides)
    assert str(e.value) == message


def test_bad_wandb_mode_and_a_missing_extra_are_one_line(monkeypatch):
    from apfcli.loggers import check_config

    with pytest.raises(ConfigError, match=r"^logger.wandb.mode: must be one of offline, online, "
                                          r"disabled, got 'cloud'$"):
        check_config({"wandb": {"mode": "cloud"}})
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "mlflow" else real(name, *a))
    with pytest.raises(ConfigError, match=r"^logger=mlflow: mlflow is not installed; "
                                          r"pip install 'apf\[mlflow\]'$"):
        check_config({"mlflow": {}})


def test_bad_logger_setting_on_the_command_line_exits_2_and_writes_nothing(tmp_path):
    p = _apf(["logger=csv", "logger.csv.every=0", f"hydra.run.dir={tmp_path / 'run'}"], tmp_path)
    assert p.returncode == 2
    assert p.stderr.strip() == "apf: error: logger.csv.every: must be >= 1, got 0"
    assert not (tmp_path / "run").exists()


def test_a_failing_backend_warns_and_keeps_the_run(sweep, monkeypatch):
    from rich.console import Console

    from apfcli import loggers
    from apfcli.run.rundir import load_results

    sw, _, _ = sweep
    _, _, results = load_results(sw / "0")
    before = (sw / "0" / "summary.json").read_bytes()
    broken = loggers.registry.Backend("csv", loggers.to_csv.CsvOptions, lambda rec, opts: 1 / 0)
    monkeypatch.setitem(loggers.BACKENDS, "csv", broken)
    err, out = io.StringIO(), io.StringIO()
    done = loggers.log_job({"logger": {"csv": {}}}, type("R", (), {"results": results}), sw / "0",
                           console=Console(file=out), err_console=Console(file=err, width=300))
    assert done == [] and out.getvalue() == ""
    assert err.getvalue().strip() == ("apf: warning: logger csv failed (ZeroDivisionError: "
                                      f"division by zero); the run itself is complete in {sw / '0'}")
    assert (sw / "0" / "summary.json").read_bytes() == before


# --------------------------------------------------------------------------- the record

def test_series_are_block_means_and_finals_skip_what_is_missing(tmp_path):
    from apfcli.loggers import JobContext, JobRecord

    x = np.arange(14, dtype=float).reshape(2, 7)
    rec = JobRecord(JobContext(tmp_path, "e", "r"), {}, [3, 4], {f: x for f in FIELDS},
                    np.array([[1.0], [3.0]]), np.zeros((2, 0)), 5,
                    {"r_avg": {"mean": 1.5, "ci95": [None, None], "per_seed": [1.0, 2.0], "n": 2}},
                    [], tmp_path / "summary.json")
    by = {s.name: s for s in rec.series(every=3)}
    assert by["episode/reward"].steps.tolist() == [3, 6, 7]
    assert by["episode/reward"].values.tolist() == [4.5, 7.5, 9.5]  # (0+1+2+7+8+9)/6, ..., (6+13)/2
    assert by["episode/reward/seed_4"].values.tolist() == [8.0, 11.0, 13.0]
    assert by["eval/d1"].steps.tolist() == [10] and by["eval/d1"].values.tolist() == [2.0]
    assert "eval/d_qstar" not in by
    assert rec.finals() == {"final/r_avg": 1.5, "final/r_avg/seed_3": 1.0, "final/r_avg/seed_4": 2.0}
    assert "episode/reward/seed_3" not in {s.name for s in rec.series(per_seed=False)}


def test_run_names_show_what_sets_a_job_apart():
    from apfcli.loggers.context import run_name

    sweep = ["level='1'", "kappa=0,10,20", "seeds=2", "logger=mlflow"]
    job = ["level='1'", "kappa=20", "seeds=2", "logger=mlflow"]
    assert run_name(2, job, sweep) == "2: kappa=20"
    assert run_name(0, ["level=2", "progress=false"], []) == "0: level=2"
    assert run_name(5, [], []) == "5"


def test_the_summary_file_name_is_the_run_directory_s():
    from apfcli.loggers.record import SUMMARY
    from apfcli.run.rundir import SUMMARY as RUNDIR_SUMMARY

    assert SUMMARY == RUNDIR_SUMMARY


def test_the_docs_table_of_names_is_generated_from_the_code():
    from apfcli.loggers import describe

    page = (ROOT / "docs" / "tracking.md").read_text()
    block = re.search(r"<!-- begin generated: python -m tools.tracking_page --names "
                      r"[^\n]*-->\n(.*?)<!-- end generated -->", page, re.S)
    assert block and block.group(1).strip() == describe().strip()
