"""apf on a live Slurm cluster: each test runs work through Slurm and compares it with the
same work run here, bit for bit (docs/integrations.md, "On a Slurm cluster").

Marked `slurm`: skipped without a cluster that takes jobs (tests/conftest.py says why);
`make slurm-up` starts a one-node one on this machine, `.ci/run` runs these against it.
Everything stays on this machine: the cluster's daemons listen on 127.0.0.1 only.
The timed-out job needs a minute (Slurm's shortest time limit): it is submitted first and
checked last, so the other tests run beside it.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sweep_outputs import complete_jobs, untimed

from apfcli.run.rundir import INTERRUPTED, SUMMARY, read_summary

pytestmark = pytest.mark.slurm

_BIN = Path(sys.executable).parent
APF = [str(_BIN / "apf")] if (_BIN / "apf").exists() else [sys.executable, "-m", "apfcli.run.cli"]
ROBUST = ([str(_BIN / "apf-robustness")] if (_BIN / "apf-robustness").exists()
          else [sys.executable, "-m", "apfcli.robustness.cli"])
SMALL = ["episodes=100", "plots=false", "progress=false"]
SLURM = ["hydra/launcher=apf_slurm"]
ENV = {**os.environ, "HYDRA_FULL_ERROR": "0", "COLUMNS": "200"}


def run(cmd: list[str], cwd: Path, check: bool = True, timeout: float = 300) -> subprocess.CompletedProcess:
    out = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=ENV, timeout=timeout)
    if check:
        assert out.returncode == 0, f"{' '.join(cmd)}\n{out.stdout[-2000:]}\n{out.stderr[-3000:]}"
    return out


def jobs_of(sweep: Path) -> dict[str, dict]:
    """The sweep's job directories by their overrides: summary (untimed) and episodes.npz."""
    return {" ".join(over): {"summary": untimed({k: v for k, v in s.items() if k != "versions"}),
                             "npz": (d / "episodes.npz").read_bytes()}
            for d, s, over in complete_jobs(sweep)}


def same_jobs(got: dict, want: dict) -> None:
    assert sorted(got) == sorted(want)
    for k in want:  # per-seed metrics, the config, the files' digests, the episodes' bytes
        assert got[k]["summary"] == want[k]["summary"], k
        assert got[k]["npz"] == want[k]["npz"], k


def arrays_of(sweep: Path) -> set[str]:
    """The Slurm job ids of the arrays submitit submitted for a sweep."""
    return {p.name.split("_")[0] for p in (sweep / ".submitit").iterdir()
            if p.is_dir() and p.name[0].isdigit()}


def sacct(job: str) -> dict[str, str]:
    """Array task id -> Slurm state, from the cluster's accounting."""
    for _ in range(20):  # accounting learns of a job's end a moment after it ends
        out = subprocess.run(["sacct", "-n", "-P", "-X", "-o", "JobID,State", "-j", job],
                             capture_output=True, text=True, timeout=30)
        got = dict(line.split("|", 1) for line in out.stdout.split())
        if got and not any(s in ("PENDING", "RUNNING", "COMPLETING") for s in got.values()):
            return got
        time.sleep(1)
    return got


# --------------------------------------------------------------------------- timeout
# Submitted when the module starts (the first test), checked by the last.

_TIMEOUT: dict = {}


@pytest.fixture(scope="module")
def timed_out_sweep(tmp_path_factory):
    """A one-job sweep whose job cannot finish in its time limit (timeout_min=1)."""
    if not _TIMEOUT:
        root = tmp_path_factory.mktemp("timeout")
        sweep = root / "sweep"
        cmd = [*APF, "-m", *SLURM, "hydra.launcher.timeout_min=1", "kappa=5", "seeds=1",
               "episodes=10000000", "plots=false", "progress=false", f"hydra.sweep.dir={sweep}"]
        _TIMEOUT.update(sweep=sweep, t0=time.time(), proc=subprocess.Popen(
            cmd, cwd=root, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV))
    yield _TIMEOUT
    if _TIMEOUT["proc"].poll() is None:  # not checked (-k): stop it, here and on Slurm
        _TIMEOUT["proc"].kill()
        _TIMEOUT["proc"].wait()
        if (_TIMEOUT["sweep"] / ".submitit").is_dir():
            subprocess.run(["scancel", *arrays_of(_TIMEOUT["sweep"])], timeout=30)


@pytest.fixture(autouse=True)
def _start_timeout_first(timed_out_sweep):
    """Every test of the module starts the timed-out sweep if it is not running yet."""


# --------------------------------------------------------------------------- tests

def test_kappa_sweep_on_slurm_equals_the_local_sweep(tmp_path):
    sweep = ["-m", "kappa=5,15", "seeds=2", *SMALL]
    run([*APF, *sweep, f"hydra.sweep.dir={tmp_path / 'local'}"], tmp_path)
    out = run([*APF, *sweep, *SLURM, f"hydra.sweep.dir={tmp_path / 'slurm'}"], tmp_path)
    same_jobs(jobs_of(tmp_path / "slurm"), jobs_of(tmp_path / "local"))
    (array,) = arrays_of(tmp_path / "slurm")  # one job array of two tasks, both complete
    assert f"2 job(s) submitted as Slurm array {array}" in out.stderr
    assert sacct(array) == {f"{array}_0": "COMPLETED", f"{array}_1": "COMPLETED"}


def _robust(tmp_path: Path, out: str, *extra: str) -> list[str]:
    return [*ROBUST, *extra, "family=setup1", "maps=4", "seeds=4", "episodes=100", "workers=1",
            "claims=[kappa_reward_rises_safety_falls,kappa15_goal_rate_between]", "plots=false",
            "progress=false", f"out={tmp_path / out}"]


def test_robustness_sharded_over_slurm_then_merged_equals_the_local_study(tmp_path):
    run(_robust(tmp_path, "local"), tmp_path)
    run(_robust(tmp_path, "slurm", "-m", "shards=4", *SLURM), tmp_path)
    want = untimed(json.loads((tmp_path / "local" / "robustness.json").read_text()))
    got = untimed(json.loads((tmp_path / "slurm" / "robustness.json").read_text()))
    assert got == want  # the four shards' maps, aggregated when the last ended
    (array,) = arrays_of(tmp_path / "slurm" / "shards")
    assert sorted(sacct(array).values()) == ["COMPLETED"] * 4
    # the shards' maps in two directories (as two clusters, or two sweeps, would leave them),
    # merged by one command into the first
    for part, keep in (("a", {0, 1}), ("b", {2, 3})):
        d = tmp_path / part
        shutil.copytree(tmp_path / "slurm", d, ignore=shutil.ignore_patterns("shards", "robustness.json",
                                                                            "ROBUSTNESS.md"))
        for p in (d / "maps").glob("*.json"):
            if int(p.stem) not in keep:
                p.unlink()
    out = run([*ROBUST, "merge", str(tmp_path / "a"), str(tmp_path / "b"), "--no-plots"], tmp_path)
    assert "2 map(s) from 1 other DIR(s)" in out.stderr and "4/4 maps" in out.stderr
    assert untimed(json.loads((tmp_path / "a" / "robustness.json").read_text())) == want


def test_batched_launcher_in_each_array_task_equals_the_local_sweep(tmp_path):
    # the recipe of docs/integrations.md: an sbatch array, each task one batched pool over
    # its share of the sweep (seeds 2i, 2i+1 of every kappa) into its own directory
    script = tmp_path / "array.sh"
    script.write_text(
        "#!/bin/bash\n#SBATCH --array=0-1\n#SBATCH --cpus-per-task=1\n#SBATCH --mem=1G\n"
        f"#SBATCH --output={tmp_path}/slurm-%A_%a.out\n#SBATCH --job-name=apf-batched\n"
        f"{APF[0] if len(APF) == 1 else ' '.join(APF)} -m hydra/launcher=batched "
        "hydra.launcher.n_jobs=1 hydra.launcher.n_plot_jobs=1 kappa=5,15 "
        "seed=$((SLURM_ARRAY_TASK_ID * 2)) seeds=2 episodes=100 plots=false progress=false "
        f"hydra.sweep.dir={tmp_path}/part_$SLURM_ARRAY_TASK_ID\n")
    sub = run(["sbatch", "--parsable", "--wait", str(script)], tmp_path, timeout=600)
    array = sub.stdout.strip().split(";")[0]
    assert sacct(array) == {f"{array}_0": "COMPLETED", f"{array}_1": "COMPLETED"}
    for i in (0, 1):
        run([*APF, "-m", "kappa=5,15", f"seed={2 * i}", "seeds=2", *SMALL,
             f"hydra.sweep.dir={tmp_path / f'local_{i}'}"], tmp_path)
        same_jobs(jobs_of(tmp_path / f"part_{i}"), jobs_of(tmp_path / f"local_{i}"))
        assert "batched launcher: 2 jobs" in (tmp_path / f"slurm-{array}_{i}.out").read_text()


def test_a_preempted_task_leaves_its_note_and_resume_resubmits_it_alone(tmp_path):
    sweep = tmp_path / "sweep"
    # job 1 trains long enough to be caught; jobs 0 and 2 are short
    cmd = [*APF, "-m", "kappa=15", "episodes=100,150000,150", "seeds=1", "plots=false",
           "progress=false", *SLURM, f"hydra.sweep.dir={sweep}"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=ENV)
    try:
        deadline = time.time() + 240
        while not (sweep / "1" / ".hydra" / "overrides.yaml").exists():  # job 1 has begun
            assert time.time() < deadline and proc.poll() is None, proc.communicate()
            time.sleep(0.2)
        time.sleep(1.0)  # into its training
        (array,) = arrays_of(sweep)
        subprocess.run(["scancel", "--signal=TERM", f"{array}_1"], check=True, timeout=30)
        out, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    note = json.loads((sweep / "1" / INTERRUPTED).read_text())
    assert note["reason"] == "SIGTERM" and note["stage"] == "training" and note["complete"] is False
    assert note["slurm"]["job_id"] == f"{array}_1"
    assert not (sweep / "1" / SUMMARY).exists()
    assert read_summary(sweep / "0") is not None and read_summary(sweep / "2") is not None
    assert re.search(r"sweep job 1 \(.*episodes=150000.*\): interrupted \(SIGTERM\) on Slurm", err), err
    assert "1 of 3 job(s) did not complete on Slurm (1 interrupted (SIGTERM))" in err
    kept = {n: (sweep / n / "episodes.npz").read_bytes() for n in ("0", "2")}

    again = run([*cmd, "resume=true"], tmp_path)
    assert "2 of 3 job(s) complete" in again.stderr and "1 job(s) submitted" in again.stderr
    new = arrays_of(sweep) - {array}
    assert len(new) == 1 and len(list((sweep / ".submitit").glob(f"{new.pop()}*"))) == 1
    assert read_summary(sweep / "1") is not None and not (sweep / "1" / INTERRUPTED).exists()
    for n, b in kept.items():  # the complete jobs were not run again
        assert (sweep / n / "episodes.npz").read_bytes() == b
    # and the resumed job is the one a local run gives
    run([*APF, "-m", "kappa=15", "episodes=150000", "seeds=1", "plots=false", "progress=false",
         f"hydra.sweep.dir={tmp_path / 'local'}"], tmp_path)
    assert (sweep / "1" / "episodes.npz").read_bytes() == (tmp_path / "local" / "0" / "episodes.npz").read_bytes()


def test_a_job_past_its_time_limit_is_reported_as_timed_out(timed_out_sweep):
    proc, sweep = timed_out_sweep["proc"], timed_out_sweep["sweep"]
    out, err = proc.communicate(timeout=max(30.0, 300 - (time.time() - timed_out_sweep["t0"])))
    assert proc.returncode == 1, err
    (array,) = arrays_of(sweep)
    assert set(sacct(array).values()) == {"TIMEOUT"}
    assert re.search(r"sweep job 0 \(.*\): timed out \(timeout_min=1\) on Slurm \(array task "
                     rf"{array}\S*, state TIMEOUT\)", err), err
    assert "1 of 1 job(s) did not complete on Slurm (1 timed out)" in err
    assert not (sweep / "0" / SUMMARY).exists()
    note = json.loads((sweep / "0" / INTERRUPTED).read_text())
    assert note["slurm"]["state"] == "TIMEOUT" and note["complete"] is False
