"""The `apf` command under signals and contention (docs/model.md §9): a signal is answered at
once in every phase and every launcher, each interrupted job leaves interrupted.json; a run
directory another apf holds is refused (a single run) or left to it (a sweep job); a full
output location is one line and exit status 2.

The scenarios run the real command, all at once (a thread each), and the tests read their
results. Waits are in CPU seconds of the apf process, not wall time, so a busy machine
does not move a signal into another phase. `pytest -m slow` adds one signal per phase.
"""
from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from apfcli.run import lock
from apfcli.run.rundir import INTERRUPTED, SUMMARY, read_summary

APF = str(Path(sys.executable).with_name("apf"))
ENV = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR", "APF_NO_PREFLIGHT")}
QUIET = ["plots=false", "progress=false"]
# value iteration for Q* that takes ~10^4 sweeps: moves away from G pay more than G does
LONG_VI = ["gamma=0.999", "reward.step=1"]
LONG_TRAINING = ["kappa=0", "episodes=200000"]  # κ = 0 soon stops reaching G: all 50 moves


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a process and its live descendants (Linux /proc): a
    batched sweep trains in its pool processes."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    own = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    kids = []
    try:
        for t in Path(f"/proc/{pid}/task").iterdir():
            kids += [int(c) for c in (t / "children").read_text().split()]
    except OSError:
        pass
    return own + sum(cpu_seconds(c) for c in kids)


def interrupt(args, cwd, out: Path, *, sig=signal.SIGTERM, marker=".hydra/config.yaml",
              count=1, cpu_after=1.0, wall_after=0.0, group=False):
    """Start apf, wait until `count` files match `marker` under `out` and the process has
    used `cpu_after` more CPU seconds (and `wall_after` seconds passed), send `sig`;
    returns (process, seconds from the signal to its exit, (stdout, stderr))."""
    p = subprocess.Popen([APF, *args], cwd=cwd, env=ENV, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    t0 = time.monotonic()
    while len(list(out.glob(marker))) < count:
        if p.poll() is not None or time.monotonic() - t0 > 240:
            return p, None, p.communicate()
        time.sleep(0.02)
    c0 = cpu_seconds(p.pid)
    while p.poll() is None and cpu_seconds(p.pid) < c0 + cpu_after:
        time.sleep(0.02)
    time.sleep(wall_after)
    ts = time.monotonic()
    os.killpg(p.pid, sig) if group else p.send_signal(sig)
    out_err = p.communicate(timeout=120)
    return p, time.monotonic() - ts, out_err


def notes(d: Path) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted(d.rglob(INTERRUPTED))]


def _file_limit():
    resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))  # Python ignores SIGXFSZ


SCENARIOS = {
    "value iteration": lambda d: interrupt(
        [*LONG_VI, *QUIET, f"hydra.run.dir={d / 'out'}"], d, d / "out", cpu_after=1.5),
    "batched launcher": lambda d: interrupt(
        ["-m", "hydra/launcher=batched", "hydra.launcher.progress=false", *LONG_TRAINING,
         "kappa=0,1", *QUIET, f"hydra.sweep.dir={d / 'out'}"], d, d / "out",
        marker="multirun.yaml", cpu_after=1.5),
    "joblib launcher": lambda d: interrupt(  # only the parent is signalled: it passes it on
        ["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", *LONG_TRAINING, "kappa=0,1",
         *QUIET, f"hydra.sweep.dir={d / 'out'}"], d, d / "out", marker="*/.hydra/config.yaml",
        count=2, cpu_after=0.0, wall_after=1.0),  # the parent only waits: no CPU to count
    "file size limit": lambda d: subprocess.run(
        [APF, "episodes=20", "progress=false", f"hydra.run.dir={d / 'out'}"], cwd=d, env=ENV,
        capture_output=True, text=True, timeout=240, preexec_fn=_file_limit),
}


@pytest.fixture(scope="module")
def scenarios(tmp_path_factory):
    """Every scenario at once, each in its own directory: name -> (result, directory)."""
    # the directories first, in this thread: pytest makes its base directory on first use,
    # and threads doing that at once race
    dirs = {name: tmp_path_factory.mktemp(name.replace(" ", "_")) for name in SCENARIOS}

    def one(name):
        return name, (SCENARIOS[name](dirs[name]), dirs[name])

    with ThreadPoolExecutor(max_workers=len(SCENARIOS)) as pool:
        return dict(pool.map(one, SCENARIOS))


def _one_line(err: str, prefix: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err and lines and all(ln.startswith(prefix) for ln in lines), err
    return lines[-1]


def test_a_signal_in_value_iteration_is_answered_at_once(scenarios):
    (p, seconds, (out, err)), d = scenarios["value iteration"]
    assert seconds is not None, err
    assert p.returncode == 143, (p.returncode, err)
    line = _one_line(err, "apf: interrupted (SIGTERM)")
    assert "while value iteration in the run" in line, line
    assert seconds < 5, seconds  # answered within a second; slack for a busy machine
    (note,) = notes(d / "out")
    assert note["stage"] == "value iteration" and note["complete"] is False
    assert read_summary(d / "out") is None and not (d / "out" / lock.LOCK).exists()


@pytest.mark.parametrize("launcher", ["batched launcher", "joblib launcher"])
def test_every_interrupted_job_of_a_launcher_leaves_its_note(scenarios, launcher):
    if launcher == "joblib launcher":
        pytest.importorskip("hydra_plugins.hydra_joblib_launcher")
    (p, seconds, (out, err)), d = scenarios[launcher]
    assert seconds is not None, err
    assert p.returncode == 143, (p.returncode, err)
    _one_line(err, "apf: interrupted (SIGTERM)")
    got = notes(d / "out")
    assert len(got) == 2 and all(n["reason"] == "SIGTERM" and n["complete"] is False
                                 for n in got), got
    assert sorted(n["config"]["kappa"] for n in got) == [0, 1]
    assert not list((d / "out").glob(f"*/{SUMMARY}")) and not list((d / "out").glob("*/.*.tmp"))
    assert seconds < 10, seconds


def test_a_full_output_location_is_one_line_and_exit_2(scenarios):
    p, d = scenarios["file size limit"]
    assert p.returncode == 2, (p.returncode, p.stderr)
    line = _one_line(p.stderr, "apf: error: hydra.run.dir: cannot write to ")
    assert "File too large" in line, line
    assert read_summary(d / "out") is None and not list((d / "out").rglob("*.tmp"))


# --------------------------------------------------------------------------- contention

def test_a_run_directory_another_apf_holds(tmp_path):
    """A single run into it exits 2 and writes nothing; a resumed sweep leaves the held
    job to its holder and runs the others."""
    held, sweep = tmp_path / "run", tmp_path / "sweep"
    lock.acquire(held)
    lock.acquire(sweep / "1")
    try:
        with ThreadPoolExecutor(2) as pool:
            single = pool.submit(subprocess.run, [APF, "episodes=5", *QUIET,
                                                  f"hydra.run.dir={held}"], cwd=tmp_path,
                                 env=ENV, capture_output=True, text=True, timeout=240)
            multi = pool.submit(subprocess.run, [APF, "-m", "kappa=0,5,10", "episodes=5",
                                                 "resume=true", *QUIET,
                                                 f"hydra.sweep.dir={sweep}"],
                                cwd=tmp_path, env=ENV, capture_output=True, text=True,
                                timeout=240)
            single, multi = single.result(), multi.result()
    finally:
        lock.release(held)
        lock.release(sweep / "1")
    assert single.returncode == 2, single.stderr
    line = _one_line(single.stderr, "apf: error: hydra.run.dir: ")
    assert f"is in use by another apf (pid {os.getpid()} on " in line
    assert sorted(p.name for p in held.iterdir()) == []  # not even .hydra/
    assert multi.returncode == 0, multi.stderr
    skip = [ln for ln in multi.stdout.splitlines() if ln.startswith("apf: skip sweep job 1")]
    assert skip and f"is being run by another apf (pid {os.getpid()} on " in skip[0]
    assert read_summary(sweep / "0") is not None and read_summary(sweep / "2") is not None
    assert read_summary(sweep / "1") is None


# --------------------------------------------------------------------------- every phase

PHASES = {  # phase -> (arguments, the file that shows it began, CPU seconds to wait then)
    "setting up": (["setup=file", "setup.path=big.txt", "seeds=2", *QUIET],
                   ".hydra/overrides.yaml", 0.05),
    "value iteration": ([*LONG_VI, *QUIET], ".hydra/overrides.yaml", 1.5),
    "training": ([*LONG_TRAINING, *QUIET], ".hydra/overrides.yaml", 1.0),
    # moves that pay keep the yardsticks' dynamic programme from stopping early
    "metrics": (["episodes=1", "max_steps=20000", "gamma=0.99", "reward.step=1", *QUIET],
                ".hydra/overrides.yaml", 3.0),
    "figures": (["episodes=300", "seeds=8", "progress=false"], "figures/*.png", 0.05),
}


@pytest.mark.slow
@pytest.mark.parametrize("phase", list(PHASES))
def test_a_signal_in_each_phase_is_answered_at_once(tmp_path, phase):
    rows = ["." * 41 for _ in range(41)]
    rows[40], rows[0] = "S" + "." * 40, "." * 40 + "G"
    (tmp_path / "big.txt").write_text("\n".join(rows) + "\n")
    args, marker, cpu = PHASES[phase]
    p, seconds, (out, err) = interrupt([*args, f"hydra.run.dir={tmp_path / 'out'}"], tmp_path,
                                       tmp_path / "out", marker=marker, cpu_after=cpu)
    assert p.returncode == 143 and seconds is not None, err
    (note,) = notes(tmp_path / "out")
    assert note["stage"] == phase, (note["stage"], err)
    assert seconds < 2, seconds
