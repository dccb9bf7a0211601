"""Faults of the output location, the tracking store, signals and the Gymnasium layers
(docs/troubleshooting.md, docs/model.md §9): each is one line and exit status 2 with nothing
half-written and no lock left, in seconds — never a traceback, never minutes.

A full disk (ENOSPC), a quota (EDQUOT) or a read-only file system (EROFS) is injected into
the real command (tests/inject_faults.py): no test can fill a disk portably.
"""
from __future__ import annotations

import errno
import math
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from apfcli.run import lock
from apfcli.run.rundir import SUMMARY, read_summary

HERE = Path(__file__).resolve().parent
APF = str(Path(sys.executable).with_name("apf"))
REPORT = str(Path(sys.executable).with_name("apf-report"))
ENV = {k: v for k, v in os.environ.items()
       if k not in ("HYDRA_FULL_ERROR", "APF_NO_PREFLIGHT", "MLFLOW_TRACKING_URI")}
QUIET = ["episodes=5", "plots=false", "progress=false"]


def apf(args, cwd, inject=None, command="apf", timeout=240):
    """Run `command` (apf or apf-report) in cwd; inject=(MATCH, ERRNO) makes writes fail."""
    cmd = ([sys.executable, str(HERE / "inject_faults.py"), *inject, command] if inject
           else [APF if command == "apf" else REPORT])
    return subprocess.run([*cmd, *args], cwd=cwd, env=ENV, capture_output=True, text=True,
                          timeout=timeout)


def one_line(p, prefix: str) -> str:
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert "Traceback" not in p.stderr and len(lines) == 1, p.stderr
    assert lines[0].startswith(prefix), lines[0]
    return lines[0]


def files(d: Path) -> list[str]:
    return sorted(str(p.relative_to(d)) for p in d.rglob("*")) if d.exists() else []


def no_debris(d: Path) -> None:
    """No temporary file, no lock file anywhere under d."""
    left = [p for p in files(d) if p.endswith(".tmp") or p.endswith(lock.LOCK)]
    assert left == [], left


# --------------------------------------------------------------------------- job folder

@pytest.mark.parametrize("where", ["run dir", "under a file", "sweep job"])
def test_a_job_folder_that_is_a_file_is_one_line_and_nothing_runs(tmp_path, where):
    (tmp_path / "afile").write_text("x")
    (tmp_path / "sw").mkdir()
    (tmp_path / "sw" / "1").write_text("x")  # job 1's folder
    args = {"run dir": ["hydra.run.dir=afile"], "under a file": ["hydra.run.dir=afile/run"],
            "sweep job": ["-m", "kappa=0,5", "hydra.sweep.dir=sw"]}[where]
    before = files(tmp_path)
    p = apf([*args, *QUIET], tmp_path)
    assert p.returncode == 2, p.stderr
    key = "hydra.sweep.dir" if where == "sweep job" else "hydra.run.dir"
    line = one_line(p, f"apf: error: {key}: cannot write to ")
    want = {"run dir": "afile: it is a file, not a directory",
            "under a file": f"afile/run: {tmp_path / 'afile'} is a file",
            "sweep job": "sw/1: it is a file, not a directory (sweep job 1: kappa=5; nothing "
                         "was run)"}[where]
    assert line.endswith(want), line
    assert files(tmp_path) == before  # not even job 0 ran


def test_a_folder_name_too_long_is_one_line(tmp_path):
    p = apf([f"hydra.run.dir={'a' * 300}", *QUIET], tmp_path)
    assert p.returncode == 2, p.stderr
    assert "File name too long" in one_line(p, "apf: error: hydra.run.dir: cannot write to ")
    assert files(tmp_path) == []


# --------------------------------------------------------------------------- a full disk

@pytest.mark.parametrize("match,code,why", [
    ("sw/1/.episodes", "ENOSPC", "no space left on the device (*/sw/1/episodes.npz) (sweep job 1)"),
    ("sw/1/.summary", "EDQUOT", "no space left (disk quota exceeded) (*/sw/1/summary.json) "
                                "(sweep job 1)"),
    ("sw/1/.apf.lock", "ENOSPC", "no space left on the device (sweep job 1)"),
])
def test_a_full_disk_while_a_sweep_job_writes_fails_that_job(tmp_path, match, code, why):
    """The job's one line names its directory and the file by its real name; its files are
    whole or absent, its lock is gone; the other jobs run and are complete."""
    p = apf(["-m", "kappa=0,5,10", *QUIET, "hydra.sweep.dir=sw"], tmp_path, (match, code))
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr
    (line,) = [ln for ln in p.stderr.splitlines() if ln.startswith("apf: error:")]
    head = f"apf: error: hydra.sweep.dir: cannot write to {tmp_path / 'sw' / '1'}: "
    assert line.startswith(head), line
    rest = line[len(head):]
    lo, _, hi = why.partition("*")
    assert rest.startswith(lo) and rest.endswith(hi), line
    sw = tmp_path / "sw"
    no_debris(sw)
    assert read_summary(sw / "1") is None
    assert read_summary(sw / "0") is not None and read_summary(sw / "2") is not None


@pytest.mark.parametrize("match,code", [("sw/1/.hydra", "ENOSPC"), ("sw/multirun.yaml", "EROFS")])
def test_a_full_disk_while_hydra_writes_is_one_line_and_exit_2(tmp_path, match, code):
    """Hydra writes .hydra/ and multirun.yaml itself, in place, outside any job: one line,
    exit 2, the torn file (and a job folder holding nothing else) removed."""
    p = apf(["-m", "kappa=0,5,10", *QUIET, "hydra.sweep.dir=sw"], tmp_path, (match, code))
    assert p.returncode == 2, p.stderr
    line = one_line(p, "apf: error: hydra.sweep.dir: cannot write to ")
    assert os.strerror(getattr(errno, code)).lower().split()[0] in line.lower()
    sw = tmp_path / "sw"
    no_debris(sw)
    torn = sw / ("1" if "/1/" in match else "multirun.yaml")
    assert not torn.exists(), files(sw)
    assert read_summary(sw / "2") is None  # the sweep stopped there


@pytest.mark.parametrize("match", ["run/.hydra", "run/.apf.lock", "run/.summary"])
def test_a_full_disk_in_a_single_run_is_one_line_and_exit_2(tmp_path, match):
    p = apf([*QUIET, "hydra.run.dir=run"], tmp_path, (match, "ENOSPC"))
    assert p.returncode == 2, p.stderr
    line = one_line(p, f"apf: error: hydra.run.dir: cannot write to {tmp_path / 'run'}: ")
    assert "no space left" in line
    no_debris(tmp_path)
    assert not (tmp_path / "run" / SUMMARY).exists()
    if match != "run/.summary":  # before the run: nothing is left at all
        assert files(tmp_path) == [], files(tmp_path)


def test_a_lock_file_that_cannot_be_written_is_not_left(tmp_path, monkeypatch):
    def full(*a):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    monkeypatch.setattr(os, "pwrite", full)
    with pytest.raises(OSError):
        lock.acquire(tmp_path / "job")
    assert not (tmp_path / "job" / lock.LOCK).exists() and not lock.held(tmp_path / "job")


# --------------------------------------------------------------------------- apf-report --out

@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    p = apf(["-m", "kappa=0,5", *QUIET, f"hydra.sweep.dir={d / 'sw'}"], d)
    assert p.returncode == 0, p.stderr
    return d / "sw"


@pytest.mark.parametrize("out,inject,why", [
    ("afile/out", None, "afile is a file"),
    ("a" * 300, None, "File name too long"),
    ("ro/out", ("ro/out", "EROFS"), "read-only file system"),
    ("full", ("full/", "ENOSPC"), "no space left on the device"),
    ("late", ("kappa_curves", "ENOSPC"), "no space left on the device (*/late/report_figures/"
                                         "kappa_curves.png)"),
])
def test_report_out_that_cannot_be_written_is_one_line_and_nothing(sweep, tmp_path, out,
                                                                    inject, why):
    (tmp_path / "afile").write_text("x")
    before = files(tmp_path)
    p = apf([str(sweep), "--out", out, "--quiet"], tmp_path, inject, command="apf-report")
    assert p.returncode == 2, p.stderr
    line = one_line(p, "apf-report: error: --out: cannot write to ")
    lo, _, hi = why.partition("*")
    assert lo in line and line.endswith(hi), line
    assert files(tmp_path) == before  # no folder made, nothing half-written


def test_a_report_that_fails_late_keeps_the_earlier_one(sweep, tmp_path):
    out = tmp_path / "out"
    assert apf([str(sweep), "--out", str(out), "--quiet"], tmp_path,
               command="apf-report").returncode == 0
    before = {f: (out / f).read_bytes() for f in files(out) if (out / f).is_file()}
    p = apf([str(sweep), "--out", str(out), "--quiet"], tmp_path, ("table.csv", "ENOSPC"),
            command="apf-report")
    assert p.returncode == 2, p.stderr
    one_line(p, "apf-report: error: --out: cannot write to ")
    assert {f: (out / f).read_bytes() for f in files(out) if (out / f).is_file()} == before


# --------------------------------------------------------------------------- MLflow store

def closed_port() -> int:
    with socket.socket() as s:  # a port nothing listens on, on the loopback only
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def read_only(path: Path) -> None:
    """Make `path` read-only for this process (chattr +i for root), or skip."""
    path.chmod(0o444)
    if os.geteuid() == 0:
        subprocess.run(["chattr", "+i", str(path)], capture_output=True)
    try:
        with open(path, "r+b"):
            pass
    except OSError:
        return
    pytest.skip("cannot make a file read-only here")


@pytest.fixture
def readonly_db(tmp_path):
    db = tmp_path / "ro.db"
    with sqlite3.connect(db) as con:
        con.execute("CREATE TABLE t (x)")
    read_only(db)
    yield db
    subprocess.run(["chattr", "-i", str(db)], capture_output=True)


def test_probe_finds_a_store_that_cannot_be_used(tmp_path, readonly_db):
    from apfcli.loggers.to_mlflow import MlflowOptions, probe

    port = closed_port()
    t0 = time.monotonic()
    got = probe(MlflowOptions(tracking_uri=f"http://127.0.0.1:{port}"))
    assert got.startswith(f"logger.mlflow.tracking_uri: the tracking server http://127.0.0.1:"
                          f"{port} cannot be reached ("), got
    got = probe(MlflowOptions(tracking_uri=f"sqlite:///{readonly_db}"))
    assert got.startswith(f"logger.mlflow.tracking_uri: sqlite:///{readonly_db}: cannot be "
                          "written"), got
    (tmp_path / "afile").write_text("x")
    got = probe(MlflowOptions(tracking_uri=f"sqlite:///{tmp_path / 'afile' / 'm.db'}"))
    assert got and "is a file" in got, got
    assert probe(MlflowOptions(tracking_uri=f"sqlite:///{tmp_path / 'new' / 'm.db'}")) is None
    assert time.monotonic() - t0 < 10


@pytest.mark.parametrize("store", ["closed port", "read-only sqlite"])
def test_an_unusable_mlflow_store_is_one_line_in_seconds(tmp_path, store, request):
    pytest.importorskip("mlflow")
    uri = (f"http://127.0.0.1:{closed_port()}" if store == "closed port"
           else f"sqlite:///{request.getfixturevalue('readonly_db')}")
    before = files(tmp_path)
    t0 = time.monotonic()
    p = apf([*QUIET, "logger=mlflow", f"logger.mlflow.tracking_uri={uri}", "hydra.run.dir=run"],
            tmp_path, timeout=120)
    took = time.monotonic() - t0
    assert p.returncode == 2, p.stderr
    line = one_line(p, "apf: error: logger.mlflow.tracking_uri: ")
    assert line.endswith("(logger=mlflow; nothing was run)"), line
    assert files(tmp_path) == before
    assert took < 60, took  # MLflow's own retries took 105 s (sqlite) and 248 s (HTTP)


# --------------------------------------------------------------------------- signals

def test_a_signal_is_answered_within_a_fraction_of_a_second_on_a_large_map(tmp_path):
    """On a 41x41 map (the largest limits.map_side allows) with vmax=5, building the world,
    value iteration and training begin with tables of millions of entries. A signal is
    answered between two bytecodes: a stream of SIGPROF every 10 ms of CPU time
    (ITIMER_PROF) measures the longest stretch in which none could be — one numpy call,
    or one garbage collection. In CPU seconds: a busy machine does not change it."""
    from apfcli import train

    rows = ["." * 41 for _ in range(41)]
    rows[40], rows[0] = "S" + "." * 40, "." * 40 + "G"
    (tmp_path / "big.txt").write_text("\n".join(rows) + "\n")

    def longest_stretch() -> tuple[int, float]:
        ticks: list[float] = []
        old = signal.signal(signal.SIGPROF, lambda *a: ticks.append(time.process_time()))
        signal.setitimer(signal.ITIMER_PROF, 0.01, 0.01)
        try:
            train(setup="file", **{"setup.path": str(tmp_path / "big.txt")}, vmax=5, episodes=2,
                  progress=False)
        finally:
            signal.setitimer(signal.ITIMER_PROF, 0, 0)
            signal.signal(signal.SIGPROF, old)
        return len(ticks), float(np.diff(ticks).max())

    # the longest single numpy calls (growing the batch's tables) take about 0.1 CPU s; under
    # memory contention (CI's parallel workers beside a study) one stretched to 0.34 s, so a
    # second try decides: a call that always runs longer still fails both
    tries = [longest_stretch()]
    if tries[0][1] >= 0.25:
        tries.append(longest_stretch())
    # it was 0.4 s (1.8 at vmax=10)
    assert all(n > 50 for n, _ in tries) and min(g for _, g in tries) < 0.25, tries


def test_training_leaves_the_garbage_collector_on_also_when_stopped():
    import gc

    from apfcli import train

    train(episodes=3, progress=False)
    assert gc.isenabled()
    with pytest.raises(KeyboardInterrupt):
        train(episodes=30, progress=False, should_stop=lambda: True)
    assert gc.isenabled()


# --------------------------------------------------------------------------- Gymnasium

def _env():
    gym = pytest.importorskip("gymnasium")
    import apfcli  # noqa: F401 — registers apf/Grid-v0

    return gym.make("apf/Grid-v0", setup="1")


NAN, INF = math.nan, math.inf


@pytest.mark.parametrize("layer,kw,says", [
    ("PotentialAction", {"kappa": NAN}, "kappa must be a number, got nan"),
    ("PotentialAction", {"kappa": -1.0}, "kappa must be >= 0, got -1.0"),
    ("PotentialAction", {"kappa": "15"}, "kappa must be a real number, got '15'"),
    ("Shield", {"cutoff": NAN}, "cutoff must be a finite number, got nan"),
    ("Shield", {"cutoff": -INF}, "cutoff must be a finite number, got -inf"),
    ("Shield", {"cutoff": True}, "cutoff must be a real number, got True"),
    ("Shield", {"enforce": "no"}, "enforce must be True or False, got 'no'"),
    ("PotentialShaping", {"q": NAN}, "q must be a finite number, got nan"),
    ("PotentialShaping", {"q": INF}, "q must be a finite number, got inf"),
    ("PotentialShaping", {"q": 1e308}, "q is too large"),
])
def test_a_layer_refuses_a_bad_parameter_by_name(layer, kw, says):
    from apfcli.gym import wrappers

    with pytest.raises(ValueError) as e:
        getattr(wrappers, layer)(_env(), **kw)
    assert str(e.value).startswith(says), str(e.value)


def test_a_custom_layer_refuses_nan_and_good_ones_give_finite_rewards():
    from apfcli.gym import wrappers

    with pytest.raises(ValueError, match="^kappa must be a number, got nan"):
        wrappers.AgentLayer(_env(), kappa=NAN)
    env = wrappers.PotentialShaping(wrappers.Shield(wrappers.PotentialAction(
        _env(), kappa=INF), cutoff=-10.0), q=-40.0)  # κ = inf: never overrides, as apf
    env.reset(seed=0)
    rewards = [env.step(int(a))[1] for a in np.random.default_rng(0).integers(0, 9, 40)]
    assert all(math.isfinite(r) for r in rewards)


@pytest.mark.parametrize("kw,says", [({"gamma": NAN}, "gamma must be a number in [0, 1]"),
                                     ({"max_steps": NAN}, "max_steps must be an integer")])
def test_the_env_refuses_nan(kw, says):
    gym = pytest.importorskip("gymnasium")
    with pytest.raises(ValueError) as e:
        gym.make("apf/Grid-v0", setup="1", **kw)
    assert str(e.value).startswith(says)
