"""The run directory is guarded (docs/model.md §8, §9): one writer at a time (a lock with the
PID and host, taken over from a dead process), resume skips only an intact run and says
why not, temporary files of a killed run are cleaned, a run that is not finite is not
written, and an unusable output location is one line and exit status 2. In-process: the
same functions the `apf` command calls; tests/test_interrupts.py runs the command itself.
"""
from __future__ import annotations

import contextlib
import dataclasses
import errno
import json
import multiprocessing
import os
import signal
import time

import numpy as np
import pytest
from defaults import default_shared, default_spec, thesis_world
from omegaconf import OmegaConf

from apfcli.errors import NumericalError
from apfcli.learn import train_agents
from apfcli.run import lock, rundir
from apfcli.run.training import train_config
from apfcli.world import parse_map

FORK = multiprocessing.get_context("fork")


@pytest.fixture(scope="module")
def trained():
    return train_config(episodes=30, seeds=2, eval_every=10, progress=False)


def written(run, d, plots=False):
    rundir.write_run(d, run, plots=plots)
    return d, json.loads(json.dumps(run.config)), list(run.world.grid.rows)


# --------------------------------------------------------------------------- resume

def test_resume_skips_an_intact_run(trained, tmp_path):
    d, cfg, rows = written(trained, tmp_path / "job")
    done, why, diff = rundir.resume_check(d, cfg, rows)
    assert done is not None and why is None and diff == []
    s = json.loads((d / rundir.SUMMARY).read_text())
    assert s["file_digests"]["episodes.npz"]["bytes"] == (d / "episodes.npz").stat().st_size
    assert s["world"]["map_sha256"] == rundir.map_digest(rows)


def _flip(p):
    b = bytearray(p.read_bytes())
    b[len(b) // 2] ^= 0xFF
    p.write_bytes(bytes(b))


DAMAGE = {
    "map changed": (lambda d, c, r: (c, r[:-1] + ["." * len(r[0])]), "content hash differs"),
    "config changed": (lambda d, c, r: ({**c, "kappa": 99.0}, r), "another config (differs in kappa)"),
    "npz deleted": (lambda d, c, r: ((d / "episodes.npz").unlink(), (c, r))[1], "episodes.npz is missing"),
    "npz truncated": (lambda d, c, r: ((d / "episodes.npz").write_bytes(
        (d / "episodes.npz").read_bytes()[:100]), (c, r))[1], "episodes.npz has 100 bytes"),
    "npz bit flip": (lambda d, c, r: (_flip(d / "episodes.npz"), (c, r))[1], "SHA-256"),
    "summary []": (lambda d, c, r: ((d / rundir.SUMMARY).write_text("[]"), (c, r))[1],
                   "not a run summary"),
    "summary null": (lambda d, c, r: ((d / rundir.SUMMARY).write_text("null"), (c, r))[1],
                     "not a run summary"),
    "summary cut": (lambda d, c, r: ((d / rundir.SUMMARY).write_text('{"complete": tr'),
                                     (c, r))[1], "not a run summary"),
    "summary incomplete": (lambda d, c, r: ((d / rundir.SUMMARY).write_text('{"complete": false}'),
                                            (c, r))[1], "not complete"),
    "no digests (older apf)": (lambda d, c, r: (_drop(d, "file_digests", "schema",
                                                     "summary_sha256"), (c, r))[1],
                               "written by an older apf"),
    "summary edited": (lambda d, c, r: (_edit_metric(d), (c, r))[1],
                       "changed after apf wrote it"),
    "figure deleted": (lambda d, c, r: ((d / "figures" / "map.png").unlink(), (c, r))[1],
                       "figures/map.png is missing"),
}


def _drop(d, *keys):
    s = json.loads((d / rundir.SUMMARY).read_text())
    for k in keys:
        del s[k]
    (d / rundir.SUMMARY).write_text(json.dumps(s))


def _edit_metric(d):
    s = json.loads((d / rundir.SUMMARY).read_text())
    s["metrics"]["r_avg"]["mean"] += 1.0
    (d / rundir.SUMMARY).write_text(json.dumps(s))


@pytest.mark.parametrize("name", list(DAMAGE))
def test_resume_reruns_a_damaged_run_and_says_why(trained, tmp_path, name):
    d, cfg, rows = written(trained, tmp_path / "job", plots=name == "figure deleted")
    damage, why = DAMAGE[name]
    cfg, rows = damage(d, cfg, rows)
    done, reason, _ = rundir.resume_check(d, cfg, rows)
    assert done is None and why in reason, reason


def test_resume_says_an_interrupted_run_was_interrupted(tmp_path):
    rundir.write_interrupted(tmp_path, {"reason": "SIGTERM", "stage": "training"})
    assert rundir.resume_check(tmp_path, {}, None)[1] == \
        "its earlier run was interrupted (SIGTERM while training)"
    assert rundir.resume_check(tmp_path / "empty", {}, None) == (None, None, [])


# --------------------------------------------------------------------------- the lock

def _hold(d, ready, go):
    lock.acquire(d)
    ready.set()
    go.wait(60)


def _holder(d):
    """A child process that holds d's lock until `go` is set: (child, go), once it holds it."""
    ready, go = FORK.Event(), FORK.Event()
    child = FORK.Process(target=_hold, args=(d, ready, go))
    child.start()
    assert ready.wait(60)
    return child, go


@contextlib.contextmanager
def held_elsewhere(d):
    """Another process holds d's lock while the block runs (and lets it go after): the child."""
    child, go = _holder(d)
    try:
        yield child
    finally:
        go.set()
        child.join(60)


def left_by_killed_process(d) -> None:
    """d's lock as a process killed while it held it leaves it (SIGKILL: no clean-up). Its
    `go` is never set: a killed waiter would keep Event.set waiting for it forever."""
    child, _ = _holder(d)
    os.kill(child.pid, signal.SIGKILL)
    child.join(60)


def test_one_writer_per_directory(tmp_path):
    d = tmp_path / "run"
    with held_elsewhere(d) as child:
        with pytest.raises(lock.Busy) as e:
            lock.acquire(d)
        assert e.value.holder["pid"] == child.pid and e.value.holder["host"]
        assert f"another apf (pid {child.pid} on " in lock.describe(e.value.holder)
    assert lock.acquire(d) is True and lock.acquire(d) is False  # ours now; re-entrant
    assert lock.read_holder(d)["pid"] == os.getpid() and lock.held(d)
    lock.release(d)
    assert not (d / lock.LOCK).exists() and not lock.held(d)


def test_the_lock_of_a_killed_process_is_taken_over(tmp_path):
    d = tmp_path / "run"
    left_by_killed_process(d)  # no chance to clean up: the file stays
    assert (d / lock.LOCK).exists() and lock.stale(d)
    assert lock.acquire(d) is True and lock.read_holder(d)["pid"] == os.getpid()
    lock.release(d)


def test_without_flock_the_pid_decides(tmp_path, monkeypatch):
    import fcntl

    def no_flock(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")
    monkeypatch.setattr(fcntl, "flock", no_flock)
    d = tmp_path / "run"
    d.mkdir()
    dead = FORK.Process(target=time.sleep, args=(0,))
    dead.start()
    dead.join()
    import socket
    (d / lock.LOCK).write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname()}))
    assert lock.acquire(d) is True  # its process is gone: taken over
    lock.release(d)
    (d / lock.LOCK).write_text(json.dumps({"pid": os.getppid(), "host": socket.gethostname()}))
    with pytest.raises(lock.Busy):
        lock.acquire(d)


def test_temporary_files_of_a_killed_run_are_cleaned_by_the_next(tmp_path):
    d = tmp_path / "run"
    (d / "figures").mkdir(parents=True)
    stale = [d / "figures" / ".collisions.png.4242.deadbeef.tmp",
             d / "figures" / ".collisions.4242.deadbeef.png.tmp",
             d / ".summary.json.17.0badcafe.tmp"]
    kept = [d / "figures" / "reward.png", d / ".notes.tmp", d / ".hydra" / ".x.1.abcdef12.tmp"]
    for p in stale + kept:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(b"x")
    assert rundir.clean_temp(d) == []  # only under the directory's lock
    lock.acquire(d)
    try:
        assert sorted(rundir.clean_temp(d)) == sorted(stale)
    finally:
        lock.release(d)
    assert all(p.exists() for p in kept) and not any(p.exists() for p in stale)


def test_a_sweep_interrupted_outside_its_jobs_notes_the_stopped_ones(trained, tmp_path):
    """After its workers were ended (joblib kills them): a note for each job whose lock no
    live process holds and that has neither summary nor note; the others are left alone."""
    sweep = tmp_path / "sweep"
    left_by_killed_process(sweep / "0")
    (sweep / "0" / ".hydra").mkdir(parents=True)
    (sweep / "0" / ".hydra" / "config.yaml").write_text("kappa: 5.0\n")  # Hydra saved it
    written(trained, sweep / "1")
    rundir.write_interrupted(sweep / "2", {"reason": "SIGINT", "stage": "training"})
    (sweep / "3").mkdir()
    got = rundir.note_stopped_jobs(sweep, {"reason": "SIGTERM", "stage": "stopped"})
    assert got == [sweep / "0" / rundir.INTERRUPTED]
    note = json.loads(got[0].read_text())
    assert note["complete"] is False and note["config"] == {"kappa": 5.0}  # which job it was
    assert json.loads((sweep / "2" / rundir.INTERRUPTED).read_text())["reason"] == "SIGINT"
    assert not (sweep / "0" / lock.LOCK).exists()


# --------------------------------------------------------------------------- finite

def test_a_run_that_is_not_finite_writes_nothing(trained, tmp_path):
    bad = dataclasses.replace(trained.results[1], q=trained.results[1].q.copy())
    bad.q[3, 4] = np.nan
    run = dataclasses.replace(trained, results=[trained.results[0], bad])
    with pytest.raises(NumericalError, match="^Q of seed 1 holds 1 non-finite value"):
        rundir.write_run(tmp_path / "nan", run)
    metrics = {**trained.metrics, "r_avg": {**trained.metrics["r_avg"], "mean": float("inf")}}
    with pytest.raises(NumericalError, match="^metric r_avg"):
        rundir.write_run(tmp_path / "inf", dataclasses.replace(trained, metrics=metrics))
    assert not (tmp_path / "nan").exists() and not (tmp_path / "inf").exists()


def test_the_trainer_stops_at_the_first_evaluation_that_is_not_finite():
    """pbrs with a gain beyond float64 (validate() refuses it: here the trainer is called
    directly): the shaping term overflows, Q becomes NaN, and training stops at the next
    ε = 0 evaluation instead of running on."""
    w = thesis_world(parse_map(["S....", "..#..", "....G"]))
    specs = [default_spec(seed=s, level="pbrs", q=1e308, episodes=10_000) for s in range(2)]
    with np.errstate(all="ignore"), pytest.raises(NumericalError,
                                                  match=r"^Q of seed \d became non-finite .* by "
                                                        r"episode (5|10|15)$"):
        train_agents(w, specs, default_shared(eval_every=5, max_steps=20))


# --------------------------------------------------------------------------- output location

def test_an_unusable_output_location_is_one_line_and_exit_2(tmp_path, capsys):
    from apfcli.run.guard import RunDirGuard

    (tmp_path / "file").write_text("x")
    guard = RunDirGuard()
    for key, hook in (("run", guard.on_run_start), ("sweep", guard.on_multirun_start)):
        cfg = OmegaConf.create({"hydra": {key: {"dir": str(tmp_path / "file" / "out")}}})
        with pytest.raises(SystemExit) as e:
            hook(cfg)
        assert e.value.code == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"apf: error: hydra.{key}.dir: cannot "
                                                       "write to"), lines
        assert lines[0].endswith(f"{tmp_path / 'file' / 'out'}: {tmp_path / 'file'} is a file")
    e = OSError(errno.EFBIG, os.strerror(errno.EFBIG), str(tmp_path / "x.npz"))
    assert lock.location_error("hydra.run.dir", tmp_path, e) == \
        f"hydra.run.dir: cannot write to {tmp_path}: File too large ({tmp_path / 'x.npz'})"


def test_a_held_run_directory_is_refused_before_hydra_writes(tmp_path, capsys):
    from apfcli.run.guard import RunDirGuard

    d = tmp_path / "run"
    with held_elsewhere(d) as child:
        with pytest.raises(SystemExit) as e:
            RunDirGuard().on_run_start(OmegaConf.create({"hydra": {"run": {"dir": str(d)}}}))
        assert e.value.code == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"apf: error: hydra.run.dir: {d} is in use by another apf (pid "
                              f"{child.pid} on ") and "\n" not in err
        assert sorted(p.name for p in d.iterdir()) == [lock.LOCK]  # nothing written


@pytest.mark.parametrize("where", ["elsewhere", "egg-info here", "two here"])
def test_summary_versions_are_importlib_metadatas(tmp_path, monkeypatch, where):
    # summary.json's versions are read without importlib.metadata (a tiny run's start-up):
    # the same strings it gives, also where the working directory holds metadata of its own
    from importlib import metadata

    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend("")  # the working directory, as `python -m apfcli.cli` has it
    if where != "elsewhere":
        (tmp_path / "numpy.egg-info").mkdir()
        (tmp_path / "numpy.egg-info" / "PKG-INFO").write_text("Name: numpy\nVersion: 0.0.1\n")
    if where == "two here":
        (tmp_path / "numpy-9.dist-info").mkdir()
    for pkg in ("apf", "numpy", "hydra-core", "omegaconf", "matplotlib", "rich", "no-such-pkg"):
        try:
            want = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            want = "unknown"
        assert rundir._dist_version(pkg) == want, pkg
    if where == "egg-info here":
        assert rundir._dist_version("numpy") == "0.0.1"  # the first folder on sys.path wins
