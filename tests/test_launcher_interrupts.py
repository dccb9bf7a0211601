"""A batched sweep under a signal while one job is written and another still trains.

The batched launcher writes each job the moment its seeds are trained, while the pool
trains on. A signal then stops the pool at once; the job being written (and any other whose
seeds all finished) is still written whole, every other job gets interrupted.json, no
process of the sweep is left behind (checked by pid: pool processes and writers), and
`resume=true` trains only the jobs that were not finished.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from apfcli.run.rundir import INTERRUPTED, SUMMARY

APF = str(Path(sys.executable).with_name("apf"))
ENV = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR", "APF_NO_PREFLIGHT")}
# job 0 trains for minutes (κ = 0: every episode its 50 moves), job 1 for a moment: two
# pool processes (the queue dealt longest first), so job 1 is written while job 0 trains;
# its figures make the writing last
GRID = ["-m", "hydra/launcher=batched", "hydra.launcher.n_jobs=2", "hydra.launcher.n_plot_jobs=2",
        "episodes=300000,20", "kappa=0", "seeds=1", "plots=true", "progress=false"]


def descendants(pid: int) -> set[int]:
    """Every live process below pid (Linux /proc)."""
    out: set[int] = set()
    try:
        for t in Path(f"/proc/{pid}/task").iterdir():
            for c in (t / "children").read_text().split():
                out |= {int(c)} | descendants(int(c))
    except OSError:
        pass
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def interrupt_while_writing(sweep: Path, sig: int, group: bool):
    p = subprocess.Popen([APF, *GRID, f"hydra.sweep.dir={sweep}"], cwd=sweep.parent, env=ENV,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    t0 = time.monotonic()
    while not (sweep / "1" / ".hydra" / "config.yaml").exists():  # job 1's writer began
        if p.poll() is not None or time.monotonic() - t0 > 240:
            pytest.fail(f"the sweep ended before job 1 was written: {p.communicate()}")
        time.sleep(0.01)
    kids = descendants(p.pid)
    os.killpg(p.pid, sig) if group else p.send_signal(sig)
    out, err = p.communicate(timeout=120)
    return p, kids, err


@pytest.mark.parametrize("sig, group", [(signal.SIGTERM, False), (signal.SIGINT, True)],
                         ids=["SIGTERM to apf", "Ctrl-C to the process group"])
def test_an_interrupted_sweep_keeps_its_finished_jobs_and_leaves_no_process(tmp_path, sig, group):
    sweep = tmp_path / "sweep"
    p, kids, err = interrupt_while_writing(sweep, sig, group)
    assert p.returncode == 128 + sig, err
    assert "Traceback" not in err, err
    assert kids  # the pool processes and the writers
    deadline = time.monotonic() + 5
    while any(alive(k) for k in kids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert [k for k in kids if alive(k)] == []  # no pool process nor writer survives
    done = json.loads((sweep / "1" / SUMMARY).read_text())
    assert done["complete"] is True and done["config"]["episodes"] == 20
    assert len(list((sweep / "1" / "figures").glob("*.png"))) == len(
        [f for f in done["files"] if f.startswith("figures/")]) > 0
    note = json.loads((sweep / "0" / INTERRUPTED).read_text())
    assert note["complete"] is False and note["config"]["episodes"] == 300000
    assert not (sweep / "0" / SUMMARY).exists() and not (sweep / "1" / INTERRUPTED).exists()
    assert "1 job(s) have interrupted.json, 1 finished job(s) are written" in " ".join(err.split())
    if group:
        return
    # resume: job 1 is skipped as it is, job 0 alone goes to the pool (stopped once it is
    # there: its training is the first run's)
    kept = (sweep / "1" / SUMMARY).read_bytes()
    again = subprocess.Popen([APF, *GRID, f"hydra.sweep.dir={sweep}", "resume=true"],
                             cwd=tmp_path, env=ENV, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    lines = []
    for line in again.stderr:
        lines.append(line)
        if line.startswith("pool: "):
            break
    again.send_signal(signal.SIGTERM)
    again.communicate(timeout=120)
    assert lines and lines[-1].startswith("pool: 1 agents of 1 jobs"), lines
    assert (sweep / "1" / SUMMARY).read_bytes() == kept
