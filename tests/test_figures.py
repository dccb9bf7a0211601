"""Job figures drawn after the run (`apf-report --job-figures`, issue #3): the same PNGs,
byte for byte, as the run would have drawn itself."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from apfcli.figures import FIGURES
from apfcli.report import job_figures as figures
from apfcli.run import rundir, verify
from apfcli.run.training import train_config


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """One trained run written twice: with figures, and without (as plots=false does)."""
    root = tmp_path_factory.mktemp("jobfig")
    run = train_config(episodes=60, seeds=2, kappa=10, progress=False)
    rundir.write_run(root / "ref", run, plots=True)
    for j in range(3):
        rundir.write_run(root / "sweep" / str(j), run, plots=False)
    (root / "sweep" / "multirun.yaml").write_text("{}\n")
    return root, run


def test_drawn_later_are_the_figures_of_the_run_byte_for_byte(runs):
    root, _ = runs
    out = figures.job_figures([root / "sweep"], processes=2)
    assert out["drawn"] == 3 and out["failed"] == [] and out["skipped"] == 0
    ref = json.loads((root / "ref" / "summary.json").read_text())
    for j in range(3):
        d = root / "sweep" / str(j)
        for name in FIGURES:
            assert (d / "figures" / name).read_bytes() == (root / "ref" / "figures" / name).read_bytes()
        assert json.loads((d / "summary.json").read_text())["files"] == ref["files"]
    again = figures.job_figures([root / "sweep"], processes=1)  # nothing left to draw
    assert again["drawn"] == 0 and again["skipped"] == 3


def test_results_read_back_are_the_trained_ones(runs):
    root, run = runs
    _, world, res = rundir.load_results(root / "ref")
    assert world.grid.rows == run.world.grid.rows
    for a, b in zip(res, run.results):
        assert a.spec == b.spec and a.trace == b.trace
        assert a.records.tobytes() == b.records.tobytes()
        assert np.asarray(a.d1).tobytes() == np.asarray(b.d1).tobytes()
        assert a.d_qstar.tobytes() == b.d_qstar.tobytes() and a.ptable.tobytes() == b.ptable.tobytes()


def test_a_job_without_traces_fails_alone_with_a_reason(runs, tmp_path):
    root, run = runs
    d = tmp_path / "old"
    rundir.write_run(d, run, plots=False)
    with np.load(d / "episodes.npz") as z:  # as an apf before this feature wrote it
        arrs = {k: z[k] for k in z.files if k != "trace"}
    np.savez_compressed(d / "episodes.npz", **arrs)
    s = json.loads((d / "summary.json").read_text())  # its digest recorded: a consistent pair
    s["file_digests"]["episodes.npz"] = rundir.file_digest(d / "episodes.npz")
    (d / "summary.json").write_text(json.dumps(verify.seal(s)))
    out = figures.job_figures([d], processes=1)
    assert out["drawn"] == 0 and len(out["failed"]) == 1
    assert "episodes.npz: misses trace" in out["failed"][0][1] and "rerun it" in out["failed"][0][1]
    assert not (d / "figures").exists()
    assert json.loads((d / "summary.json").read_text())["files"] == ["episodes.npz"]


def test_cli_draws_then_reports_and_refuses_bad_combinations(runs, tmp_path):
    root, run = runs
    d = tmp_path / "sweep" / "0"
    rundir.write_run(d, run, plots=False)
    (tmp_path / "sweep" / "multirun.yaml").write_text("{}\n")
    cmd = [sys.executable, "-m", "apfcli.report", "--quiet", "--job-figures", "--parallel", "1",
           str(tmp_path / "sweep")]
    p = subprocess.run(cmd, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert all((d / "figures" / n).exists() for n in FIGURES)
    assert (tmp_path / "sweep" / "report.md").exists()
    p = subprocess.run([sys.executable, "-m", "apfcli.report", "--job-figures", "--thesis",
                        str(tmp_path)], capture_output=True, text=True)
    assert p.returncode == 2 and "--job-figures" in p.stderr and "Traceback" not in p.stderr
    p = subprocess.run([sys.executable, "-m", "apfcli.report", "--job-figures", "--parallel", "0",
                        str(tmp_path / "sweep")], capture_output=True, text=True)
    assert p.returncode == 2 and "--parallel" in p.stderr


def test_the_3d_potential_is_an_option_beside_the_run(runs, tmp_path, capsys):
    from apfcli.report import potential3d

    root, _ = runs
    assert potential3d.main([str(root / "ref")]) == 0
    out = root / "ref" / "figures" / "potential_3d.png"
    assert out.stat().st_size > 1000 and str(out) in capsys.readouterr().out
    assert potential3d.main([str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such directory" in err
