"""Run directories are verified before anything is built on them (apfcli/run/verify.py).

apf-report, resume, `--job-figures` and the Pareto figure read run directories back; each
checks summary.json (strict JSON, layout version, its own SHA-256, types, finite numbers,
metrics that are the aggregate of their seeds) and episodes.npz (its recorded SHA-256, the
arrays' names and shapes) first. A run that does not verify is one line naming it and what
is wrong, exit status 2, nothing written; a sweep whose jobs shared a directory
(`hydra.sweep.subdir=same`) or whose directory holds another job's run is refused the same
way. One tiny sweep (two jobs, plots=false) is made per module; each case damages a copy.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from apfcli.report.cli import main as report_main
from apfcli.run import rundir, verify

APF = str(Path(sys.executable).with_name("apf"))
ARGS = ["episodes=20", "plots=false", "progress=false", "quiet=true"]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("sweep")
    p = subprocess.run([APF, "-m", "kappa=0,15", *ARGS, f"hydra.sweep.dir={d / 's'}"], cwd=d,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return d / "s"


def summary(d: Path) -> dict:
    return json.loads((d / "summary.json").read_text())


def reseal(d: Path, edit) -> None:
    """Edit a summary and seal it again: what only the field checks can catch."""
    s = summary(d)
    edit(s)
    s[verify.SEAL] = verify.content_digest(s)
    (d / "summary.json").write_text(json.dumps(s))


def edit_text(d: Path, old: str, new: str) -> None:
    p = d / "summary.json"
    text = p.read_text()
    assert old in text
    p.write_text(text.replace(old, new, 1))


def swap_npz(s: Path) -> None:
    a, b = (s / "0" / "episodes.npz").read_bytes(), (s / "1" / "episodes.npz").read_bytes()
    (s / "0" / "episodes.npz").write_bytes(b)
    (s / "1" / "episodes.npz").write_bytes(a)


def rewrite_npz(d: Path, change) -> None:
    """episodes.npz rewritten with `change` applied to its arrays, its digest recorded
    and the summary sealed: a consistent pair whose arrays are wrong."""
    with np.load(d / "episodes.npz") as z:
        arrs = {k: z[k] for k in z.files}
    change(arrs)
    (d / "episodes.npz").write_bytes(rundir.npz_bytes(arrs))
    reseal(d, lambda s: s["file_digests"].update({"episodes.npz": rundir.file_digest(
        d / "episodes.npz")}))


def same_subdir(s: Path) -> None:
    """What `apf -m ... hydra.sweep.subdir=same` left before it was refused: one directory,
    the last job's, and a multirun.yaml of two jobs."""
    shutil.rmtree(s / "0")
    (s / "1").rename(s / "same")
    text = (s / "multirun.yaml").read_text()
    assert "subdir: ${hydra.job.num}" in text
    (s / "multirun.yaml").write_text(text.replace("subdir: ${hydra.job.num}", "subdir: same"))


def mean_line(s: Path, job: str) -> str:
    return f'"mean": {json.dumps(summary(s / job)["metrics"]["r_avg"]["mean"])}'


DAMAGE = {  # name -> (damage the sweep copy, the job named, words of the line)
    "npz swapped between jobs": (swap_npz, "0", "episodes.npz"),
    "npz deleted": (lambda s: (s / "1" / "episodes.npz").unlink(), "1", "episodes.npz is missing"),
    "npz truncated": (lambda s: (s / "1" / "episodes.npz").write_bytes(
        (s / "1" / "episodes.npz").read_bytes()[:1000]), "1", "has 1000 bytes"),
    "npz bit flip": (lambda s: (s / "1" / "episodes.npz").write_bytes(
        bytes(b ^ (i == 500) * 0x10 for i, b in enumerate((s / "1" / "episodes.npz").read_bytes()))),
        "1", "SHA-256"),
    "NaN metric": (lambda s: edit_text(s / "1", mean_line(s, "1"), '"mean": NaN'), "1", "NaN"),
    "inf metric": (lambda s: edit_text(s / "1", mean_line(s, "1"), '"mean": 1e999'), "1",
                   "not a finite number"),
    "summary truncated": (lambda s: (s / "1" / "summary.json").write_text(
        (s / "1" / "summary.json").read_text()[:500]), "1", "not valid JSON"),
    "summary edited": (lambda s: reseal(s / "1", lambda x: None) or edit_text(
        s / "1", mean_line(s, "1"), '"mean": -1.5'), "1", "changed after apf wrote it"),
    "older schema": (lambda s: reseal(s / "1", lambda x: x.pop("schema")), "1",
                     "written by an older apf"),
    "other schema": (lambda s: reseal(s / "1", lambda x: x.update(schema=7)), "1",
                     "this apf reads layouts 2, 3, got the number 7"),
    "string for a number": (lambda s: reseal(s / "1", lambda x: x["metrics"]["r_avg"].update(
        mean="-200")), "1", "metrics.r_avg.mean: must be a number, got the string '-200'"),
    "NaN resealed as null per seed": (lambda s: reseal(s / "1", lambda x: x["metrics"]["r_avg"]
                                                       .update(per_seed=[None])), "1",
                                      "not the aggregate of its per-seed values"),
    "config of a wrong type": (lambda s: reseal(s / "1", lambda x: x["config"].update(kappa="15")),
                               "1", "config.kappa: must be a number"),
    "missing key": (lambda s: reseal(s / "1", lambda x: x.pop("metrics")), "1",
                    "metrics: must be an object"),
    "extra config key": (lambda s: reseal(s / "1", lambda x: x["config"].update(kapa=1)), "1",
                         "config.kapa: is no key of the config"),
    "npz without a series": (lambda s: rewrite_npz(s / "1", lambda a: a.pop("reward")), "1",
                             "misses reward"),
    "npz of another length": (lambda s: rewrite_npz(s / "1", lambda a: a.update(
        goal=a["goal"][:, :5])), "1", "goal is float64 (1, 5), expected 1×20"),
    "NaN in a series, digest updated": (lambda s: rewrite_npz(s / "1", lambda a: a["reward"]
                                                            .__setitem__((0, 3), np.nan)),
                                        "1", "reward holds NaN or infinite values"),
    "another job's run copied in": (lambda s: [shutil.copy(s / "1" / n, s / "0" / n)
                                               for n in ("summary.json", "episodes.npz")],
                                    "0", "kappa=0 (its .hydra/overrides.yaml), but its "
                                    "summary.json is of kappa=15.0"),
    "job directories swapped": (lambda s: ((s / "0").rename(s / "x"), (s / "1").rename(s / "0"),
                                           (s / "x").rename(s / "1")),
                                "0", "holds sweep job 1"),
    "subdir=same": (lambda s: same_subdir(s), "",
                    "its jobs 0, 1 all wrote into same/ (hydra.sweep.subdir=same)"),
}


@pytest.mark.parametrize("name", list(DAMAGE))
def test_a_run_that_does_not_verify_is_one_line_and_nothing_is_written(sweep, tmp_path, capsys,
                                                                        name):
    s = tmp_path / "s"
    shutil.copytree(sweep, s)
    damage, job, words = DAMAGE[name]
    damage(s)
    before = sorted(p.relative_to(s) for p in s.rglob("*"))
    with pytest.raises(SystemExit) as e:
        report_main([str(s), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.count("\n") == 1, err
    where = s / job if job else s
    assert err.startswith(f"apf-report: error: {where}: ") and words in err, err
    assert "Traceback" not in err and "nothing was written" in err
    assert not (tmp_path / "out").exists()
    assert sorted(p.relative_to(s) for p in s.rglob("*")) == before


def test_the_intact_sweep_reports_every_job(sweep, tmp_path):
    s = tmp_path / "s"
    shutil.copytree(sweep, s)
    report_main([str(s), "--out", str(tmp_path / "out"), "--quiet"])
    table = (tmp_path / "out" / "table.csv").read_text().splitlines()
    assert len(table) == 3 and "nan" not in "".join(table).lower()
    for row, job in zip(table[1:], ("0", "1")):
        assert row.startswith(f"{job},") and repr(summary(s / job)["metrics"]["r_avg"]["mean"]) in row


def test_the_same_checks_guard_resume_and_drawing_later(sweep, tmp_path):
    """resume_check reruns, load_results (apf-report --job-figures) refuses, a run whose
    summary was edited after apf wrote it."""
    s = tmp_path / "s"
    shutil.copytree(sweep, s)
    d = s / "1"
    cfg = summary(d)["config"]
    rows = summary(d)["world"]["map"]
    assert rundir.resume_check(d, cfg, rows)[0] is not None
    edit_text(d, mean_line(s, "1"), '"mean": -1.5')
    done, why, _ = rundir.resume_check(d, cfg, rows)
    assert done is None and "changed after apf wrote it" in why
    with pytest.raises(ValueError, match="changed after apf wrote it"):
        rundir.load_results(d)


@pytest.mark.parametrize("subdir, refused", [
    ("same", "sweep jobs 0, 1, 2 would all write into"),
    ("x/../same", "sweep jobs 0, 1, 2 would all write into"),
    ("${hydra.job.name}", "sweep jobs 0, 1, 2 would all write into"),
    ("k${kappa}", None), ("${hydra.job.override_dirname}", None), ("${hydra.job.num}", None),
])
def test_a_sweep_whose_jobs_share_a_directory_is_refused_before_it_runs(subdir, refused):
    """Up front, with the job directories the launcher would use: not after the jobs have
    overwritten each other (the sweep table then said `1 job(s), 1 complete`)."""
    from hydra.core.global_hydra import GlobalHydra

    from apfcli.run.config import ConfigError, register_configs
    from apfcli.run.preflight import check_command_line

    register_configs()
    argv = ["-m", "kappa=0,5,15", "episodes=5", f"hydra.sweep.subdir={subdir}"]
    try:
        if refused:
            with pytest.raises(ConfigError, match="^hydra.sweep.subdir=") as e:
                check_command_line(argv)
            assert refused in str(e.value) and "nothing was run" in str(e.value)
        else:
            assert check_command_line(argv).runnable
    finally:
        GlobalHydra.instance().clear()


def test_the_command_refuses_subdir_same_with_one_line(tmp_path):
    p = subprocess.run([APF, "-m", "kappa=0,15", *ARGS, f"hydra.sweep.dir={tmp_path / 's'}",
                        "hydra.sweep.subdir=same"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert p.stderr.startswith("apf: error: hydra.sweep.subdir=same: sweep jobs 0, 1 would")
    assert not (tmp_path / "s").exists()


def test_the_thesis_comparison_refuses_a_preset_sweep_that_does_not_verify(sweep, tmp_path, capsys):
    """A preset whose runs do not verify is refused, not reported as `not run`."""
    root = tmp_path / "thesis"
    shutil.copytree(sweep, root / "table7_1")
    (root / "table7_1" / "1" / "episodes.npz").unlink()
    with pytest.raises(SystemExit) as e:
        report_main(["--thesis", str(root), "--quiet"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.count("\n") == 1, err
    assert f"{root / 'table7_1' / '1'}: episodes.npz is missing" in err
    assert not (root / "REPORT.md").exists()


def test_job_figures_are_not_drawn_for_a_sweep_that_does_not_verify(sweep, tmp_path, capsys):
    s = tmp_path / "s"
    shutil.copytree(sweep, s)
    swap_npz(s)
    with pytest.raises(SystemExit) as e:
        report_main(["--job-figures", str(s), "--quiet"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.count("\n") == 1 and "episodes.npz" in err, err
    assert not list(s.rglob("*.png"))


def test_the_sweep_table_shows_a_job_that_does_not_verify_as_such(sweep, tmp_path):
    from apfcli.run.ui.sweep import job_row

    s = tmp_path / "s"
    shutil.copytree(sweep, s)
    assert job_row(s / "0", s)["status"] == "complete"
    (s / "0" / "episodes.npz").unlink()
    row = job_row(s / "0", s)
    assert row["status"].startswith("not verified (episodes.npz is missing") and not row["metrics"]


def test_resume_reruns_just_the_job_that_does_not_verify_and_then_it_reports(sweep, tmp_path,
                                                                              capsys):
    """The remedy the error line names: resume=true (which rewrites every job's .hydra/ with
    its own resume=true) reruns the damaged job only, and the sweep then reports."""
    s = tmp_path / "s"
    shutil.copytree(sweep, s)
    (s / "1" / "episodes.npz").unlink()
    kept = (s / "0" / "summary.json").read_bytes()
    p = subprocess.run([APF, "-m", "kappa=0,15", *ARGS, f"hydra.sweep.dir={s}", "resume=true"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert (s / "0" / "summary.json").read_bytes() == kept and (s / "1" / "episodes.npz").exists()
    report_main([str(s), "--out", str(tmp_path / "out"), "--quiet"])
    assert capsys.readouterr().err == ""
    assert len((tmp_path / "out" / "table.csv").read_text().splitlines()) == 3
