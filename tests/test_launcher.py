"""`hydra/launcher=batched` (hydra_plugins/apf_batched_launcher) against the basic launcher.

Every sweep runs through the real CLI (`.venv/bin/apf -m ...`) in a fresh directory, so the
plugin is found the way a user's install finds it. The batched launcher must leave exactly
what the basic launcher leaves: the same job directories, .hydra/config.yaml and
overrides.yaml, summary.json (but for the run times) and episodes.npz arrays, bit for bit.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
APF = Path(sys.executable).with_name("apf")
GRID = ["level=1,4", "kappa=5,15", "episodes=30", "seeds=2", "plots=false"]
TIMES = ("wall_time_s", "train_time_s")  # the only time-dependent fields of summary.json

def apf_multirun(tmp_path: Path, name: str, *args: str,
                 env: dict | None = None) -> tuple[Path, subprocess.CompletedProcess]:
    """Run `apf -m args` from tmp_path into tmp_path/name; returns the sweep dir and result."""
    shutil.copy(Path(__file__).with_name("job_end_callbacks.py"), tmp_path)  # each JobReturn
    sweep = tmp_path / name
    cmd = [str(APF), "-m", *args, f"hydra.sweep.dir={sweep}",
           "+hydra.callbacks.record._target_=job_end_callbacks.Record",
           f"+hydra.callbacks.record.path={tmp_path / (name + '.jsonl')}"]
    env = {**os.environ, "PYTHONPATH": str(tmp_path), **(env or {})}
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)
    return sweep, proc


def job_returns(tmp_path: Path, name: str) -> list:
    lines = (tmp_path / f"{name}.jsonl").read_text().splitlines()
    return sorted(json.loads(x) for x in lines)


def job_dirs(sweep: Path) -> list[str]:
    return sorted(p.name for p in sweep.iterdir() if p.is_dir())


def assert_same_jobs(a: Path, b: Path) -> None:
    """The job directories of sweeps a and b hold the same files and results."""
    assert job_dirs(a) == job_dirs(b)
    for job in job_dirs(a):
        ja, jb = a / job, b / job
        for f in ("config.yaml", "overrides.yaml"):
            assert (ja / ".hydra" / f).read_bytes() == (jb / ".hydra" / f).read_bytes(), (job, f)
        files = sorted(str(p.relative_to(ja)) for p in ja.rglob("*") if p.is_file()
                       and p.parent.name != ".hydra")
        assert files == sorted(str(p.relative_to(jb)) for p in jb.rglob("*") if p.is_file()
                               and p.parent.name != ".hydra"), job
        sa, sb = (json.loads((j / "summary.json").read_text()) for j in (ja, jb))
        for s in (sa, sb):
            for k in TIMES:
                assert s.pop(k) >= 0
            s.pop("summary_sha256")  # the summary's own hash: it covers the times
        assert sa == sb, job  # metrics, config, seeds, moves_total, traces, files, ...
        with np.load(ja / "episodes.npz") as ea, np.load(jb / "episodes.npz") as eb:
            assert sorted(ea.files) == sorted(eb.files)
            for k in ea.files:
                assert ea[k].dtype == eb[k].dtype and ea[k].shape == eb[k].shape, (job, k)
                assert ea[k].tobytes() == eb[k].tobytes(), (job, k)


@pytest.fixture(scope="module")
def basic(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweeps")
    sweep, proc = apf_multirun(tmp, "basic", *GRID)
    assert proc.returncode == 0, proc.stderr
    return tmp, sweep


def test_plugin_is_discovered_from_the_install(tmp_path):
    code = ("from hydra.core.plugins import Plugins; from hydra.plugins.launcher import Launcher;"
            "print([c.__name__ for c in Plugins.instance().discover(Launcher)])")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, check=True).stdout
    assert "BatchedLauncher" in out


def test_batched_sweep_equals_basic_sweep(basic):
    tmp, basic_sweep = basic
    sweep, proc = apf_multirun(tmp, "batched", "hydra/launcher=batched", *GRID)
    assert proc.returncode == 0, proc.stderr
    assert job_dirs(sweep) == ["0", "1", "2", "3"]
    assert_same_jobs(basic_sweep, sweep)
    # the same JobReturns (status and return value), each job's once; the writers run one
    # process per core, so their on_job_end callbacks come in the order they finish (as
    # with joblib), while the launcher's returns are in job order
    lines = [json.loads(x) for x in (tmp / "batched.jsonl").read_text().splitlines()]
    assert sorted(x[0] for x in lines) == [0, 1, 2, 3]
    assert job_returns(tmp, "batched") == job_returns(tmp, "basic")
    assert all(status == "COMPLETED" for _, status, _ in lines)
    assert "pool: 8 agents of 4 jobs · 0 trained · 0 written: 0/" in proc.stderr  # one pool
    assert "sweep: 4 job(s), 4 complete" in proc.stdout  # the end-of-sweep table, as basic


def test_small_batches_and_plot_pool_equal_basic(basic):
    """max_agents narrows the pool, two pool processes deal the queue; n_plot_jobs=2
    writes in 2 processes."""
    tmp, basic_sweep = basic
    sweep, proc = apf_multirun(tmp, "pool", "hydra/launcher=batched",
                               "hydra.launcher.max_agents=4", "hydra.launcher.n_jobs=2",
                               "hydra.launcher.n_plot_jobs=2", *GRID)
    assert proc.returncode == 0, proc.stderr
    assert "one pool of 8 agents, 2 process(es), 2 writer(s)" in " ".join(proc.stderr.split())
    assert "not used" not in proc.stderr
    assert_same_jobs(basic_sweep, sweep)
    assert job_returns(tmp, "pool") == job_returns(tmp, "basic")


def test_jobs_of_any_world_and_settings_share_one_pool(tmp_path):
    """Jobs that differ in a shared setting (max_steps) or their world (setup) train in one
    pool, with the basic launcher's outputs."""
    grid = ["setup=1,2", "max_steps=20,50", "level=3b", "tau=5,15", "episodes=20",
            "seeds=1", "plots=false"]
    a, pa = apf_multirun(tmp_path, "basic", *grid)
    b, pb = apf_multirun(tmp_path, "batched", "hydra/launcher=batched", *grid)
    assert pa.returncode == 0 and pb.returncode == 0, pb.stderr
    assert "one pool of 8 agents" in " ".join(pb.stderr.split())
    assert_same_jobs(a, b)


BAD = ["level=3b", "tau=0,5", "episodes=30", "seeds=2", "plots=false"]  # job 0 is bad
NO_PREFLIGHT = {"APF_NO_PREFLIGHT": "1"}  # let the bad job reach the launcher


@pytest.mark.parametrize("launcher", ["basic", "batched"])
def test_bad_job_refused_before_any_job(tmp_path, launcher):
    """`apf` checks every job first (apfcli.run.preflight): one line, exit 2, nothing on disk."""
    sweep, proc = apf_multirun(tmp_path, launcher, f"hydra/launcher={launcher}", *BAD)
    assert proc.returncode == 2
    assert "tau: must be > 0, got 0.0 (sweep job 0: tau=0; nothing was run)" in proc.stderr
    assert not sweep.exists()


@pytest.mark.parametrize("launcher", ["basic", "batched"])
def test_bad_job_fails_alone(tmp_path, launcher):
    """Without the preflight, tau=0 fails in its job: that job fails, the other one
    completes, the sweep exits 1."""
    sweep, proc = apf_multirun(tmp_path, launcher, f"hydra/launcher={launcher}", *BAD,
                               env=NO_PREFLIGHT)
    assert proc.returncode == 1
    assert "tau: must be > 0, got 0.0" in proc.stderr
    assert not (sweep / "0").exists()  # a job that failed validation leaves nothing behind
    assert json.loads((sweep / "1" / "summary.json").read_text())["complete"] is True
    rets = job_returns(tmp_path, launcher)
    assert [(n, s) for n, s, _ in rets] == [(0, "FAILED"), (1, "COMPLETED")]
    assert "ConfigError" in rets[0][2]


def test_bad_job_same_outputs_with_both_launchers(tmp_path):
    a, _ = apf_multirun(tmp_path, "basic", *BAD, env=NO_PREFLIGHT)
    b, _ = apf_multirun(tmp_path, "batched", "hydra/launcher=batched", *BAD, env=NO_PREFLIGHT)
    assert_same_jobs(a, b)
    assert job_returns(tmp_path, "basic") == job_returns(tmp_path, "batched")


def test_a_trained_run_is_handed_to_its_job_not_retrained(tmp_path, monkeypatch):
    """The batched launcher hands each job its Run: run_job(cfg, trained=run) validates the
    config and writes that Run's results; nothing trains again."""
    import dataclasses

    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    from apfcli.run import cli
    from apfcli.run import training as apfrun
    from apfcli.run.config import register_configs
    from apfcli.run.rundir import read_summary

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="apfcli.conf", version_base="1.3"):
        cfg = compose("config", overrides=["level='4'", "episodes=20", "plots=false",
                                           "progress=false"], return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.runtime.output_dir = str(tmp_path / "job")
    HydraConfig.instance().set_config(cfg)
    task = cfg.copy()
    with open_dict(task):
        del task["hydra"]
    fresh = apfrun.train_config(task)
    marker = dataclasses.replace(fresh, train_time_s=-1.0)
    monkeypatch.setattr(apfrun, "train_config", lambda *a, **k: pytest.fail("trained again"))
    r_avg, safmet = cli.run_job(task, trained=marker)
    summary = read_summary(tmp_path / "job")
    assert summary["train_time_s"] == -1.0
    assert r_avg == fresh.metrics["r_avg"]["mean"] and safmet == fresh.metrics["safmet"]["mean"]


def test_resume_skips_complete_jobs(basic):
    """resume=true: jobs whose directory holds a complete run of their config are not
    trained again (the launcher leaves them to the task function, which skips them)."""
    tmp, _ = basic
    sweep, proc = apf_multirun(tmp, "resumed", "hydra/launcher=batched", *GRID)
    assert proc.returncode == 0, proc.stderr
    before = {j: (sweep / j / "summary.json").read_bytes() for j in job_dirs(sweep)}
    (tmp / "resumed.jsonl").unlink()
    sweep, proc = apf_multirun(tmp, "resumed", "hydra/launcher=batched", *GRID, "resume=true")
    assert proc.returncode == 0, proc.stderr
    assert "4 jobs, one pool of 0 agents" in " ".join(proc.stderr.split())
    assert {j: (sweep / j / "summary.json").read_bytes() for j in job_dirs(sweep)} == before
    assert [s for _, s, _ in job_returns(tmp, "resumed")] == ["COMPLETED"] * 4


@pytest.mark.parametrize("override", ["kappa=7", "q=3", "tau=2", "alpha=0.2", "gamma=0.8",
                                      "episodes=10", "seed=5", "seeds=2", "level=4",
                                      "epsilon=constant", "q_init=potential"])
def test_agent_keys_are_per_agent(override):
    """Every key the launcher lets differ inside a batch (AGENT_KEYS) changes only the
    AgentSpecs of a config, never its world or Shared settings."""
    from apfcli.run import training as apfrun
    from apfcli.run.config import from_dict
    from hydra_plugins.apf_batched_launcher._core import AGENT_KEYS

    key, value = override.split("=")
    assert key in AGENT_KEYS
    base, changed = from_dict(), from_dict({key: value})
    assert apfrun.agent_specs(base) != apfrun.agent_specs(changed)
    assert apfrun.shared_of(base) == apfrun.shared_of(changed)
    world_keys = ("setup", "potential", "reward", "goal", "vmax")
    assert all(base[k] == changed[k] for k in world_keys)
