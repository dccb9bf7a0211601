"""The Python API as a user meets it (README "From Python"): records by name, pandas, a Run
saved as the run directory `apf` writes, a clean `apfcli` namespace, and every bad argument
of `train` a ConfigError (docs/model.md §9).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import apfcli
from apfcli.learn import COLUMN, FIELDS
from apfcli.run.verify import verify_run

SMALL = {"episodes": 30, "seeds": 2, "eval_every": 10}


@pytest.fixture(scope="module")
def run():
    return apfcli.train(**SMALL)


def test_records_read_by_name(run):
    r = run.results[0]
    for name in FIELDS:
        assert np.array_equal(r.records[name], np.asarray(r.records)[:, COLUMN[name]])
    assert r.records["reward"].shape == (30,)
    assert type(r.records[:, 0]) is np.ndarray  # numpy's indexing, a plain array
    with pytest.raises(KeyError, match="not a record column.*reward"):
        r.records["rewards"]


def test_series_and_to_pandas(run):
    pd = pytest.importorskip("pandas")
    one = run.results[1].to_pandas()
    assert list(one.columns) == list(FIELDS) and list(one.index[:2]) == [1, 2]
    assert np.array_equal(one["goal"].to_numpy(), run.results[1].records["goal"])
    both = run.to_pandas()
    assert list(both.columns[:2]) == ["seed", "episode"] and len(both) == 60
    assert isinstance(both, pd.DataFrame)
    assert both.groupby("seed").reward.mean().tolist() == pytest.approx(
        run.metrics["r_avg"]["per_seed"])


def test_save_writes_the_run_directory_apf_writes(tmp_path, run):
    """The same config run by `apf` and saved from Python: the same episodes.npz to the
    bit, the same metrics, and both verify (apfcli/run/verify.py)."""
    env = {**os.environ, "COLUMNS": "100"}
    overrides = [f"{k}={v}" for k, v in SMALL.items()]
    subprocess.run([sys.executable, "-m", "apfcli.run.cli", *overrides, "plots=false", "progress=false",
                    f"hydra.run.dir={tmp_path / 'cli'}"], check=True, env=env,
                   capture_output=True, cwd=tmp_path)
    saved = run.save(tmp_path / "api", plots=False)
    a, b = verify_run(tmp_path / "cli", files="all"), verify_run(saved, files="all")
    assert a["file_digests"]["episodes.npz"] == b["file_digests"]["episodes.npz"]
    assert a["metrics"] == b["metrics"] and a["files"] == b["files"] == ["episodes.npz"]
    assert (saved / ".hydra" / "config.yaml").is_file() and not (saved / ".apf.lock").exists()


def test_save_with_figures_and_report(tmp_path):
    run = apfcli.train(episodes=5)
    saved = run.save(tmp_path / "r")
    s = verify_run(saved, files="all")
    assert "figures/reward.png" in s["files"] and (saved / "figures" / "reward.png").is_file()
    from apfcli.report.jobs import load_jobs

    assert len(load_jobs([saved], quiet=True)) == 1  # apf-report reads it as a run


def test_save_refuses_an_unwritable_place(tmp_path, run):
    (tmp_path / "file").write_text("x")
    with pytest.raises(apfcli.ConfigError, match="cannot write"):
        run.save(tmp_path / "file" / "run")


def test_the_namespace_is_the_api():
    assert apfcli.__all__ == ["train", "Run", "from_dict", "ConfigError", "__version__"]
    assert dir(apfcli) == sorted(apfcli.__all__)
    out = subprocess.run([sys.executable, "-c", "from apfcli import *; print(sorted(k for k in "
                          "globals() if not k.startswith('__')))"], capture_output=True,
                         text=True, check=True).stdout
    assert json.loads(out.replace("'", '"')) == ["ConfigError", "Run", "from_dict", "train"]


@pytest.mark.parametrize("args, kwargs, line", [
    (("3b",), {}, "cfg: must be a dict of overrides"),
    ((), {"progress": "yes"}, "progress: must be a function or true/false"),
    ((), {"should_stop": 3}, "should_stop: must be a function"),
    ((), {"on_stage": 3}, "on_stage: must be a function"),
    ((), {"world": 3}, "world: must be the config's World"),
    ((), {"hydra.run.dir": "x"}, "hydra.run.dir: the Python API writes no run directory"),
    ((), {"experiment": "beyond"}, "experiment: a sweep preset"),
    ((), {"a b": 1}, "'a b': not a config key"),
])
def test_every_bad_argument_is_a_config_error(monkeypatch, args, kwargs, line):
    from apfcli.run import training as run_module

    monkeypatch.setattr(run_module, "train_agents", lambda *a, **k: pytest.fail("trained"))
    with pytest.raises(apfcli.ConfigError) as e:
        apfcli.train(*args, **kwargs)
    assert type(e.value) is apfcli.ConfigError and str(e.value).startswith(line)


def test_a_variant_is_chosen_by_name():
    cfg = apfcli.from_dict(variant="L2")
    assert str(cfg.level.name) == "2"

