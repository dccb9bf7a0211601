"""hydra/launcher=apf_slurm's own launch (hydra_plugins/apf_slurm_launcher/) without a
cluster, through the stand-in sbatch/srun/sacct of test_ecosystem.py: resume=true submits
only the jobs without a complete run. The live-cluster tests are tests/test_slurm.py."""
from __future__ import annotations

import pytest
from test_ecosystem import SUBMITIT, TINY, apf, fake_slurm, job_metrics


def test_resume_submits_only_the_jobs_without_a_complete_run(tmp_path):
    pytest.importorskip(SUBMITIT)
    sweep = tmp_path / "sweep"
    env = fake_slurm(tmp_path / "slurm")
    args = ["-m", "kappa=0,15", *TINY, "hydra/launcher=apf_slurm", f"hydra.sweep.dir={sweep}"]
    first = apf(*args, cwd=tmp_path, env=env)
    assert "2 job(s) submitted as Slurm array" in first.stderr
    want = job_metrics(sweep)
    (sweep / "1" / "summary.json").unlink()
    again = apf(*args, "resume=true", cwd=tmp_path, env=env)
    assert "1 of 2 job(s) complete" in again.stderr and "1 job(s) submitted" in again.stderr
    scripts = sorted((tmp_path / "slurm" / "state").glob("*.sbatch"))
    assert len(scripts) == 2  # an array of the two jobs, then job 1 alone (no array)
    assert "#SBATCH --array=0-1%2" in scripts[0].read_text() and "--array" not in scripts[1].read_text()
    got = job_metrics(sweep)
    assert {k: v["metrics"] for k, v in got.items()} == {k: v["metrics"] for k, v in want.items()}
