"""Failing cleanly (docs/model.md §9): bad input, interrupts, resuming a sweep, numerics.

Every bad input of docs/model.md §9 runs the real `apf` in a fresh directory and must end with one
line on stderr naming the key or file, exit status 2, no traceback and nothing under
outputs/. The subprocesses of the bad-input table start together (a thread pool) and the
parametrised tests read their results.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from probabilities import softmax_probs

from apfcli.agent import levels as lv
from apfcli.agent import shell
from apfcli.run.config import ConfigError, from_dict
from apfcli.run.rundir import INTERRUPTED, SUMMARY, atomic_write_bytes, config_diff, read_summary, resumable
from apfcli.world import Grid, parse_map

APF = str(Path(sys.executable).with_name("apf"))
ENV = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR", "APF_NO_PREFLIGHT")}
FAST = ["episodes=20", "plots=false", "progress=false"]


def apf(args, cwd, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([APF, *args], cwd=cwd, env=ENV, capture_output=True, text=True,
                          timeout=120, **kw)


# --------------------------------------------------------------------------- bad input

# map files for the setup=file cases: name -> bytes
MAPS = {
    "ragged.txt": b"S....\n....\n....G\n",
    "no_start.txt": b".....\n.....\n....G\n",
    "two_goals.txt": b"S...G\n.....\n....G\n",
    # S/G "on an obstacle": a cell holds one character, so a # written over S leaves no S
    "start_on_obstacle.txt": b"#....\n.....\n....G\n",
    "unknown_char.txt": b"S....\n..X..\n....G\n",
    "walled_in.txt": b"S.#..\n###..\n....G\n",
    "binary.txt": b"\xff\xfeS\x00G\n",
}

# id -> (arguments, words the one line must contain)
BAD = {
    "unknown key": (["foo=1"], ["foo:", "unknown key"]),
    "unknown key added": (["+foo=1"], ["foo:", "unknown key"]),
    "wrong type float": (["kappa=abc"], ["kappa:", "must be a number", "abc"]),
    "wrong type int": (["episodes=1.5"], ["episodes:", "must be an integer", "1.5"]),
    "unknown level": (["level=9"], ["level:", "unknown option '9'", "3b"]),
    "unknown setup": (["setup=7"], ["setup:", "unknown option '7'", "file"]),
    "tau zero": (["tau=0"], ["tau:", "> 0"]),
    "alpha zero": (["alpha=0"], ["alpha:", "(0, 1]"]),
    "alpha above 1": (["alpha=1.5"], ["alpha:", "(0, 1]"]),
    "gamma above 1": (["gamma=1.5"], ["gamma:", "[0, 1]"]),
    "kappa negative": (["kappa=-1"], ["kappa:", ">= 0"]),
    "episodes negative": (["episodes=-5"], ["episodes:", ">= 1"]),
    "map file not rectangular": (["setup=file", "setup.path=ragged.txt"],
                                 ["setup.path (ragged.txt):", "not rectangular"]),
    "map lacks S": (["setup=file", "setup.path=no_start.txt"],
                    ["no_start.txt", "exactly one S", "found 0"]),
    "map repeats G": (["setup=file", "setup.path=two_goals.txt"],
                      ["two_goals.txt", "exactly one G", "found 2"]),
    "map S on an obstacle": (["setup=file", "setup.path=start_on_obstacle.txt"],
                             ["start_on_obstacle.txt", "exactly one S", "found 0"]),
    "map unknown character": (["setup=file", "setup.path=unknown_char.txt"],
                              ["unknown_char.txt", "unknown character 'X'", "row 2"]),
    "map goal unreachable": (["setup=file", "setup.path=walled_in.txt"],
                             ["walled_in.txt", "no path from S to G"]),
    "potential increases": (["potential.table={0:-10,1:-5,2:-6}"],
                            ["potential.table:", "increases with distance", "d=2"]),
    "map file missing": (["setup=file", "setup.path=nowhere.txt"],
                         ["setup.path:", "nowhere.txt", "does not exist"]),
    "map file unreadable": (["setup=file", "setup.path=binary.txt"],
                            ["setup.path:", "binary.txt", "cannot read"]),
    "map file not given": (["setup=file"], ["setup.path:", "needs a map file"]),
    "sweep without -m": (["kappa=0,5"], ["kappa=0,5", "-m"]),
    "sweep one bad value": (["-m", "kappa=0,-1,5"],
                            ["kappa:", ">= 0", "sweep job 1", "nothing was run"]),
    "sweep unknown level": (["-m", "level=1,9"], ["level:", "unknown option '9'"]),
    "integer beyond int64": (["episodes=" + "1" + "0" * 30], ["episodes:", "64-bit integer"]),
    "job beyond the moves limit": (["seeds=1000000000"], ["seeds:", "moves at most",
                                                          "limits.moves"]),
    "list for a group": (["level=[1,2]"], ["level:", "takes one option", "-m level=1,2"]),
    "dict that Hydra would merge": (["potential.table={0:-10,2:-3}"],
                                    ["potential.table:", "merged", "keeping 1"]),
    "escape fill not positive": (["escape=water", "escape.fill=-1"], ["escape.fill:", "> 0"]),
    "unknown escape": (["escape=fire"], ["escape:", "unknown option 'fire'"]),
}


@pytest.fixture(scope="module")
def bad_runs(tmp_path_factory):
    """Run every BAD case at once, each in its own directory: id -> (process, directory)."""
    # the directories first, in this thread: mktemp makes pytest's base directory on first
    # use, which is not safe from several threads at once
    dirs = {name: tmp_path_factory.mktemp("bad") for name in BAD}

    def one(item):
        name, (args, _) = item
        d = dirs[name]
        for fname, data in MAPS.items():
            (d / fname).write_bytes(data)
        return name, (apf([*FAST, *args], cwd=d), d)

    with ThreadPoolExecutor(max_workers=max(2, min(8, os.cpu_count() or 2))) as pool:
        return dict(pool.map(one, BAD.items()))


@pytest.mark.parametrize("name", list(BAD))
def test_bad_input_is_one_line_exit_2_and_leaves_nothing(bad_runs, name):
    p, d = bad_runs[name]
    lines = p.stderr.splitlines()
    assert p.returncode == 2, (p.returncode, p.stderr[-2000:])
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith("apf: error: ")
    for word in BAD[name][1]:
        assert word in lines[0], (word, lines[0])
    assert "Traceback" not in p.stderr + p.stdout
    assert p.stdout == ""
    out = d / "outputs"
    assert not out.exists() or not any(out.rglob("*")), sorted(out.rglob("*"))
    assert not (d / "multirun.yaml").exists()


def test_troubleshooting_shows_the_lines_apf_prints():
    """docs/troubleshooting.md's examples are generated (tests/error_examples.py): the page
    must show what apf prints for them now."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import error_examples

    page = error_examples.PAGE.read_text()
    begin = f"<!-- begin generated: {error_examples.BLOCK} -->\n"
    shown = page.split(begin)[1].split("\n<!-- end generated -->")[0]
    assert shown == error_examples.block(), "rerun: python tests/error_examples.py --write"


# in-process: what validate() checks besides the command-line table above
@pytest.mark.parametrize("overrides,key", [
    ({"tau": -1.0}, "tau"), ({"tau": float("nan")}, "tau"), ({"gamma": -0.1}, "gamma"),
    ({"max_steps": 0}, "max_steps"), ({"start.region": [1, 1, 12, 3]}, "start.region"),
    ({"setup.map": ["S..", "..", "..G"]}, "setup.map"),
    ({"setup": "file", "setup.path": "/"}, "setup.path"),
    ({"eval_every": 0}, "eval_every"), ({"vmax": 12}, "vmax"), ({"seeds": 0}, "seeds"),
    ({"start.region": [3, 3, 2, 4]}, "start.region"),
    ({"start.region": [1, 1, 1, 1], "start.random_episodes": 5, "setup.map": ["#S.", "..G"]},
     "start.region"),
    ({"epsilon.a": 1.5}, "epsilon.a"), ({"reward.goal": float("inf")}, "reward.goal"),
    ({"potential.table": {0: 5.0}}, "potential.table"),
])
def test_validate_names_the_key(overrides, key):
    with pytest.raises(ConfigError, match=rf"^{key.replace('.', '[.]')}: "):
        from_dict(overrides)


# --------------------------------------------------------------------------- maps, any text

@settings(max_examples=400, deadline=None)
@given(st.lists(st.one_of(st.text(alphabet=".#SG", max_size=7), st.text(max_size=5)),
                max_size=6))
def test_parse_map_gives_a_grid_or_config_error(rows):
    try:
        g = parse_map(rows)
    except ConfigError as e:
        assert str(e).startswith("setup.map: ")
        return
    assert isinstance(g, Grid)
    assert g.obstacle.shape == (len(rows), len(rows[0]))
    assert "".join(rows).count("S") == 1 and "".join(rows).count("G") == 1


# --------------------------------------------------------------------------- interrupts

def _cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a process (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_sigint_and_sigterm_stop_the_run_and_leave_a_note(tmp_path):
    procs = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        d = tmp_path / sig.name
        procs[sig] = (subprocess.Popen(
            # κ = 0 soon stops reaching G (docs/model.md §1), so every episode runs all 50 moves:
            # ~10^7 moves, far longer than the wait below however fast the trainer is
            [APF, "kappa=0", "episodes=200000", "plots=false", "progress=false",
             f"hydra.run.dir={d}"],
            cwd=tmp_path, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True), d)
    for p, d in procs.values():  # training starts right after Hydra saves the config
        t0 = time.monotonic()
        while not (d / ".hydra" / "config.yaml").exists():
            assert p.poll() is None, p.communicate()
            assert time.monotonic() - t0 < 60
            time.sleep(0.05)
    # then value iteration (~0.1 CPU s): waiting in CPU seconds, not wall time, keeps a busy
    # machine from signalling it before training has begun
    for p, _ in procs.values():
        c0 = _cpu_seconds(p.pid)
        while p.poll() is None and _cpu_seconds(p.pid) < c0 + 1.5:
            time.sleep(0.05)
    for sig, (p, _) in procs.items():
        p.send_signal(sig)
    for sig, (p, d) in procs.items():
        out, err = p.communicate(timeout=60)
        assert p.returncode == 128 + sig, (p.returncode, err)
        lines = err.splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"apf: interrupted ({sig.name})"), err
        assert "Traceback" not in err + out
        assert not (d / SUMMARY).exists() and read_summary(d) is None
        note = json.loads((d / INTERRUPTED).read_text())
        assert note["complete"] is False and note["reason"] == sig.name
        assert note["stage"] == "training"
        assert 0 <= note["episodes_done"] < note["episodes_total"] == 200000
        assert note["config"]["episodes"] == 200000
        assert not [f for f in d.iterdir() if f.name.endswith(".tmp")]


# --------------------------------------------------------------------------- resume

def test_resume_runs_only_the_missing_job(tmp_path):
    sweep = tmp_path / "sweep"
    args = ["-m", "level=2", "q=10,20,40", *FAST, f"hydra.sweep.dir={sweep}"]
    p = apf(args, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    before = {j: (sweep / j / SUMMARY).stat().st_mtime_ns for j in "012"}
    npz = {j: (sweep / j / "episodes.npz").read_bytes() for j in "02"}
    (sweep / "1" / SUMMARY).unlink()

    p = apf([*args, "resume=true"], cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    skips = [ln for ln in p.stdout.splitlines() if ln.startswith("apf: skip")]
    assert len(skips) == 2 and "sweep job 0" in skips[0] and "sweep job 2" in skips[1], p.stdout
    assert "sweep job 1" not in p.stdout.split("apf: skip")[0]
    for j in "02":  # untouched, although Hydra re-created their .hydra/
        assert (sweep / j / SUMMARY).stat().st_mtime_ns == before[j]
        assert (sweep / j / "episodes.npz").read_bytes() == npz[j]
        assert read_summary(sweep / j) is not None
    s1 = read_summary(sweep / "1")
    assert s1 is not None and s1["config"]["q"] == 20 and s1["config"]["resume"] is True


def test_resume_compares_configs(tmp_path):
    cfg = {"kappa": 5.0, "potential": {"table": {0: -10.0}}, "plots": True, "resume": False,
           "progress": True}
    stored = json.loads(json.dumps(cfg))  # as summary.json holds it: string keys
    assert config_diff(stored, {**cfg, "resume": True, "progress": False}) == []
    assert config_diff(stored, {**cfg, "plots": False}) == []  # figures exist: enough
    assert config_diff({**stored, "plots": False}, cfg) == ["plots"]  # figures missing
    assert config_diff(stored, {**cfg, "kappa": 6.0}) == ["kappa"]
    assert config_diff(stored, {**cfg, "potential": {"table": {0: -9.0}}}) == \
        ["potential.table.0"]
    atomic_write_bytes(tmp_path / SUMMARY, json.dumps({"complete": True, "config": stored})
                       .encode())
    # the same config, but a summary of nothing else (no metrics, no files): not a run to skip
    assert resumable(tmp_path, cfg) == (None, [])
    assert resumable(tmp_path, {**cfg, "kappa": 1.0}) == (None, ["kappa"])
    atomic_write_bytes(tmp_path / SUMMARY, json.dumps({"complete": False, "config": stored})
                       .encode())
    assert resumable(tmp_path, cfg) == (None, [])


def test_atomic_write_leaves_whole_files_only(tmp_path):
    target = tmp_path / "x.json"
    atomic_write_bytes(target, b"old")

    with pytest.raises(TypeError):
        atomic_write_bytes(target, object())  # fails while writing
    assert target.read_bytes() == b"old"
    assert [f.name for f in tmp_path.iterdir()] == ["x.json"]
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask


# --------------------------------------------------------------------------- numerics

def _ctx(n, q, tau, p, boost=0.0):
    return SimpleNamespace(q=np.full(n, q), tau=np.full(n, tau), p_here=p,
                           boost=np.full(n, boost), pot_action=np.zeros(n, np.int64),
                           p_act_norm=np.full(n, 3.0))


@pytest.mark.parametrize("level", ["3a", "3b", "3c"])
@pytest.mark.parametrize("tau,q,qscale", [(1e-6, 1e3, 1e4), (1e-6, -1e3, 1e4), (1e-6, 0, 1e4),
                                          (1e-300, 1e3, 1e4), (1e6, 1e3, 1e-4), (5, 40, 1e300)])
def test_softmax_levels_stay_finite(level, tau, q, qscale):
    rng = np.random.default_rng(0)
    Q = qscale * rng.uniform(-1, 1, (6, 9))
    Q[0], Q[1], Q[2], Q[3, ::2] = qscale, -qscale, 0.0, qscale  # ties at the extremes
    p = np.array([-10.0, -5.0, 0.0, -3.0, -10.0, -1e-9])
    with np.errstate(over="ignore", invalid="ignore"):
        for boost in (0.0, 0.5):
            ctx = _ctx(6, q, tau, p, boost)
            choice = lv.LEVELS[level].choose(Q, ctx)
            probs = softmax_probs(choice.values)
            assert np.isfinite(probs).all() and (probs >= 0).all()
            np.testing.assert_allclose(probs.sum(1), 1.0)
            a, _ = shell.act(choice, rng.random((6, 2)), np.zeros(6), ctx)
            assert ((a >= 0) & (a < 9)).all()


def test_level_3c_trains_without_nan_at_extreme_tau_and_q():
    from apfcli.run.training import train_config

    run = train_config(level="3c", tau=1e-6, q=1e3, episodes=20, max_steps=20)
    r = run.results[0]
    assert np.isfinite(r.q).all() and np.isfinite(r.records).all()


# --------------------------------------------------------------------------- memory

def test_records_grow_with_episodes_only():
    """Per-episode series are the only thing that grows with episodes: everything a run
    keeps is constant + episodes * len(FIELDS) floats (+ one d1 value per eval episode)."""
    from apfcli.learn import FIELDS
    from apfcli.run.training import train_config

    def kept(episodes):
        r = train_config(episodes=episodes, eval_every=10, max_steps=10).results[0]
        assert r.records.shape == (episodes, len(FIELDS))
        assert len(r.d1) <= episodes // 10 and len(r.trace) <= 10
        return sum(x.nbytes for x in (r.records, r.d1, r.q, r.ptable)), len(r.d1)

    (b20, d20), (b120, d120) = kept(20), kept(120)
    assert b120 - b20 == 100 * len(FIELDS) * 8 + (d120 - d20) * 8
