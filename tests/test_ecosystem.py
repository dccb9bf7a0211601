"""Integrations: parallel and cluster launchers, multi-objective tuning, Pareto fronts, user
maps. The sweeps are real `apf -m` runs into tmp_path with tiny episodes."""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from sweep_outputs import complete_jobs

import apfcli
from apfcli.report.pareto import main as pareto_main
from apfcli.report.pareto import optuna_solutions, pareto_front, plot_pareto, read_sweep
from apfcli.run.config import ConfigError

_BIN = Path(sys.executable).with_name("apf")
APF = [str(_BIN)] if _BIN.exists() else [sys.executable, "-m", "apfcli.run.cli"]
TINY = ["episodes=30", "seeds=1", "plots=false", "progress=false"]


def apf(*args: str, cwd: Path, check: bool = True, env: dict | None = None
        ) -> subprocess.CompletedProcess:
    env = {**os.environ, "HYDRA_FULL_ERROR": "0", "COLUMNS": "120", **(env or {})}
    out = subprocess.run([*APF, *args], cwd=cwd, capture_output=True, text=True, env=env,
                         timeout=120)
    if check:
        assert out.returncode == 0, f"apf {' '.join(args)}\n{out.stdout[-2000:]}\n{out.stderr[-3000:]}"
    return out


def job_metrics(sweep: Path) -> dict[str, dict]:
    """job number -> (overrides, metrics) of every complete job of a sweep."""
    return {d.name: {"overrides": over, "metrics": s["metrics"], "config": s["config"]}
            for d, s, over in complete_jobs(sweep)}


def compose_apf(overrides: list[str]):
    """apf's config with its hydra node, whatever GlobalHydra holds before (restored after)."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.initialize import get_gh_backup, restore_gh_from_backup

    backup = get_gh_backup()
    GlobalHydra.instance().clear()
    try:
        apfcli.run.config.register_configs()
        with initialize_config_module(config_module="apfcli.conf", version_base="1.3"):
            return compose(config_name="config", overrides=overrides, return_hydra_config=True)
    finally:
        restore_gh_from_backup(backup)


@pytest.fixture(scope="module")
def basic_sweep(tmp_path_factory) -> Path:
    """A plain (basic launcher) sweep of two κ values: the reference for the launchers."""
    d = tmp_path_factory.mktemp("basic")
    apf("-m", "kappa=0,15", *TINY, f"hydra.sweep.dir={d / 'sweep'}", cwd=d)
    return d / "sweep"


def test_basic_sweep(basic_sweep):
    jobs = job_metrics(basic_sweep)
    assert list(jobs) == ["0", "1"]
    assert [j["config"]["kappa"] for j in jobs.values()] == [0.0, 15.0]


# --------------------------------------------------------------------------- launchers

JOBLIB, SUBMITIT = "hydra_plugins.hydra_joblib_launcher", "hydra_plugins.hydra_submitit_launcher"


# Slurm is not installed here: these stand-ins for sbatch / srun / sacct run the array tasks
# of a submitted script one after the other on this machine, so hydra/launcher=apf_slurm is
# exercised end to end (Hydra -> submitit's Slurm executor -> sbatch script -> jobs).
FAKE_SBATCH = r"""
import os, pathlib, re, subprocess, sys, time
state = pathlib.Path(os.environ["FAKE_SLURM_DIR"])
ARRAY = r"^#SBATCH --array=(\d+)-(\d+)%(\d+)$"

def tasks_of(script):
    m = re.search(ARRAY, script, re.M)
    return list(range(int(m[1]), int(m[2]) + 1)) if m else [None]

def set_state(name, st):
    (state / f"state.{name}").write_text(st)

if sys.argv[1] == "--fake-run":  # the detached 'cluster': run the tasks in order
    time.sleep(0.3)  # submitit moves the job pickles into place after sbatch returns
    jid, path = sys.argv[2], sys.argv[3]
    script = pathlib.Path(path).read_text()
    out = re.search(r"^#SBATCH --output=(.+)$", script, re.M)[1]
    for t in tasks_of(script):
        name = f"{jid}_{t}" if t is not None else jid
        env = dict(os.environ, SLURM_JOB_ID=jid, SLURM_NTASKS="1", SLURM_JOB_NUM_NODES="1",
                   SLURM_NODEID="0", SLURM_JOB_NODELIST="localhost", SLURM_PROCID="0",
                   SLURM_LOCALID="0", FAKE_SLURM_JOB=name)
        if t is not None:
            env.update(SLURM_ARRAY_JOB_ID=jid, SLURM_ARRAY_TASK_ID=str(t))
        log = pathlib.Path(out.replace("%A", jid).replace("%a", str(t)).replace("%j", name))
        log.parent.mkdir(parents=True, exist_ok=True)
        set_state(name, "RUNNING")
        with open(log, "a") as f:
            rc = subprocess.run(["bash", path], env=env, stdout=f, stderr=subprocess.STDOUT).returncode
        set_state(name, "COMPLETED" if rc == 0 else "FAILED")
    sys.exit(0)

script = pathlib.Path(sys.argv[-1]).read_text()
counter = state / "next_id"
jid = int(counter.read_text()) if counter.exists() else 1000
counter.write_text(str(jid + 1))
keep = state / f"{jid}.sbatch"
keep.write_text(script)
for t in tasks_of(script):
    set_state(f"{jid}_{t}" if t is not None else str(jid), "PENDING")
subprocess.Popen([sys.executable, __file__, "--fake-run", str(jid), str(keep)],
                 start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
print(f"Submitted batch job {jid}")
"""
FAKE_SRUN = r"""
import os, subprocess, sys
args, out = sys.argv[1:], None
while args and args[0].startswith("--"):
    opt = args.pop(0)
    if opt == "--output":
        out = args.pop(0)
jid = os.environ["SLURM_JOB_ID"]
a, t = os.environ.get("SLURM_ARRAY_JOB_ID", jid), os.environ.get("SLURM_ARRAY_TASK_ID", "")
out = out.replace("%A", a).replace("%a", t).replace("%t", "0").replace("%j", os.environ["FAKE_SLURM_JOB"])
with open(out, "a") as f:
    sys.exit(subprocess.run(args, stdout=f, stderr=subprocess.STDOUT).returncode)
"""
FAKE_SACCT = r"""
import os, pathlib, sys
state = pathlib.Path(os.environ["FAKE_SLURM_DIR"])
want = {sys.argv[i + 1] for i, a in enumerate(sys.argv) if a == "-j"}
print("JobID|State|NodeList")
for p in sorted(state.glob("state.*")):
    name = p.name[len("state."):]
    if name.split("_")[0] in want:
        print(f"{name}|{p.read_text()}|localhost")
"""


def fake_slurm(root: Path) -> dict[str, str]:
    """Write the stand-in Slurm commands under root; returns the environment to use them."""
    (root / "bin").mkdir(parents=True)
    (root / "state").mkdir()
    for name, body in (("sbatch", FAKE_SBATCH), ("srun", FAKE_SRUN), ("sacct", FAKE_SACCT)):
        p = root / "bin" / name
        p.write_text(f"#!{sys.executable}\n{body}")
        p.chmod(0o755)
    return {"PATH": f"{root / 'bin'}{os.pathsep}{os.environ['PATH']}",
            "FAKE_SLURM_DIR": str(root / "state")}


@pytest.mark.parametrize("plugin,launcher", [
    (JOBLIB, ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]),
    (SUBMITIT, ["hydra/launcher=submitit_local"]),
    (SUBMITIT, ["hydra/launcher=apf_slurm"]),
], ids=["joblib", "submitit_local", "apf_slurm"])
def test_launcher_gives_the_basic_launchers_results(plugin, launcher, basic_sweep, tmp_path):
    pytest.importorskip(plugin)
    sweep = tmp_path / "sweep"
    env = fake_slurm(tmp_path / "slurm") if "slurm" in launcher[0] else {}
    apf("-m", "kappa=0,15", *TINY, *launcher, f"hydra.sweep.dir={sweep}", cwd=tmp_path, env=env)
    got, ref = job_metrics(sweep), job_metrics(basic_sweep)
    assert list(got) == list(ref)
    for k in ref:  # same seeds, same results, bit for bit (docs/model.md §10)
        assert got[k]["overrides"][:1] == ref[k]["overrides"][:1]
        assert got[k]["metrics"] == ref[k]["metrics"]
    if "submitit" in launcher[0] or "slurm" in launcher[0]:
        logs = list((sweep / ".submitit").rglob("*_log.out"))
        assert len(logs) == 2
    if "slurm" in launcher[0]:  # what apf_slurm.yaml asked Slurm for
        script = next((tmp_path / "slurm" / "state").glob("*.sbatch")).read_text()
        for line in ("#SBATCH --array=0-1%2", "#SBATCH --cpus-per-task=1", "#SBATCH --mem=1GB",
                     "#SBATCH --time=30", "#SBATCH --job-name=apf", "export OMP_NUM_THREADS=1"):
            assert line in script


@pytest.mark.parametrize("name,target,keys", [
    ("apf_slurm", "SlurmLauncher", {"array_parallelism": 256, "cpus_per_task": 1,
                                    "timeout_min": 30, "mem_gb": 1}),
    ("apf_local", "JoblibLauncher", {"n_jobs": -1, "prefer": "processes"}),
])
def test_shipped_launcher_configs_compose(name, target, keys):
    pytest.importorskip(SUBMITIT if "slurm" in name else JOBLIB)
    cfg = compose_apf([f"hydra/launcher={name}"])
    la = cfg.hydra.launcher
    assert la._target_.endswith(target)
    for k, v in keys.items():
        assert la[k] == v


def test_launcher_configs_ship_in_the_wheel():
    from importlib import resources

    d = resources.files("apfcli.conf") / "hydra" / "launcher"
    assert {"apf_local.yaml", "apf_slurm.yaml"} <= {p.name for p in d.iterdir()}
    # (that every conf/ folder is a package of the wheel: tests/test_packaging.py)


# --------------------------------------------------------------------------- tuning

@pytest.mark.parametrize("preset,params", [("tune_level1", {"kappa"}),
                                           ("tune_level3", {"level", "tau", "q"})])
def test_tune_presets_compose(preset, params):
    pytest.importorskip("hydra_plugins.hydra_optuna_sweeper")
    cfg = compose_apf([f"+experiment={preset}"])
    sw = cfg.hydra.sweeper
    assert sw._target_.endswith("OptunaSweeper")
    assert sw.sampler._target_ == "optuna.samplers.NSGAIISampler"
    assert list(sw.direction) == ["maximize", "minimize"]
    assert set(sw.params) == params and sw.n_trials == 40


def test_optuna_sweep_and_pareto_cli(tmp_path, basic_sweep, capsys):
    pytest.importorskip("hydra_plugins.hydra_optuna_sweeper")
    sweep = tmp_path / "tune"
    p = apf("-m", "+experiment=tune_level1", "hydra.sweeper.n_trials=4", *TINY,
            f"hydra.sweep.dir={sweep}", cwd=tmp_path, env={"COLUMNS": "100"})
    # Optuna's lines, in a log: plain (no colour codes), as Optuna writes them otherwise
    assert re.search(r"^\[I \d{4}-\d\d-\d\d [\d:,]+\] A new study created", p.stderr, re.M)
    assert "\x1b[" not in p.stderr and "\x1b[" not in p.stdout
    # the κ a sampler chose, shown with 6 significant digits in the job lines and the table
    assert not re.search(r"κ=\d+\.\d{7,}", p.stdout) and re.search(r"κ=\d+(\.\d+)? ", p.stdout)
    jobs = job_metrics(sweep)
    assert len(jobs) == 4
    kappas = [j["config"]["kappa"] for j in jobs.values()]
    assert all(0 <= k <= 35 for k in kappas)
    # the sweeper saw what run_job returned: its Pareto solutions are our front of the trials
    sols = optuna_solutions(sweep)
    assert sols
    tuner = read_sweep(sweep)
    ours = sorted(tuple(p) for p in tuner.points[tuner.front])
    theirs = sorted(tuple(s["values"]) for s in sols)
    np.testing.assert_allclose(ours, theirs)
    out = tmp_path / "pareto.png"
    assert pareto_main([str(sweep), str(basic_sweep), "--out", str(out)]) == 0
    assert out.stat().st_size > 0
    assert "tuner: 4 complete jobs" in capsys.readouterr().out
    # --out under a file: one line, exit status 2 (it was a traceback)
    assert pareto_main([str(sweep), str(basic_sweep), "--out", str(out / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"apf-pareto: error: --out: cannot write to {out / 'x.png'}: {out} is a file", err


# --------------------------------------------------------------------------- Pareto

MAXMIN = ("maximize", "minimize")


def test_pareto_front_hand_made():
    # (r_avg, safmet): C beats A and B on both; D is worst on r_avg but the safest
    pts = [(1.0, 1.0), (2.0, 2.0), (3.0, 0.5), (0.0, 0.0)]
    assert pareto_front(pts).tolist() == [False, False, True, True]
    # a chain where every point trades one objective for the other: all on the front
    chain = [(-300, 0.01), (-250, 0.05), (-200, 0.2), (-100, 1.0)]
    assert pareto_front(chain).all()
    # equal points do not dominate each other; one better in one objective does
    assert pareto_front([(1, 1), (1, 1)]).tolist() == [True, True]
    assert pareto_front([(1, 1), (1, 0.5)]).tolist() == [False, True]
    assert pareto_front([(1, 1), (2, 1)]).tolist() == [False, True]
    # NaN is never on the front and dominates nothing
    assert pareto_front([(np.nan, 0.0), (1, 1)]).tolist() == [False, True]
    # other directions
    assert pareto_front([(1, 1), (2, 2)], ("maximize", "maximize")).tolist() == [False, True]
    assert pareto_front([(1, 1), (2, 2)], ("minimize", "minimize")).tolist() == [True, False]
    assert pareto_front(np.zeros((0, 2))).shape == (0,)
    with pytest.raises(ValueError):
        pareto_front([1, 2, 3])
    with pytest.raises(ValueError):
        pareto_front([(1, 2)], ("maximize",))


def test_pareto_front_matches_brute_force():
    rng = np.random.default_rng(0)
    pts = np.round(rng.normal(size=(60, 2)), 1)  # rounding makes ties
    mask = pareto_front(pts, MAXMIN)
    for i, p in enumerate(pts):
        dom = any(q[0] >= p[0] and q[1] <= p[1] and (q[0] > p[0] or q[1] < p[1]) for q in pts)
        assert mask[i] == (not dom)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    """One tiny run directory: the template of the hand-made sweeps below."""
    from apfcli.run import rundir
    from apfcli.run.training import train_config

    d = tmp_path_factory.mktemp("tiny")
    rundir.write_run(d, train_config(episodes=5, progress=False), plots=False)
    return d


def _fake_sweep(root: Path, rows: list[tuple[str, float, float]], template: Path,
                complete=True) -> Path:
    """Job directories whose summaries say (r_avg, safmet) = (r, s): the template run's
    files with those two metrics set and the summary sealed again, as apf would write it."""
    import shutil

    from apfcli.run.verify import seal

    for n, (ov, r, s) in enumerate(rows):
        d = root / str(n)
        shutil.copytree(template, d)
        (d / ".hydra").mkdir(parents=True)
        (d / ".hydra" / "overrides.yaml").write_text(f"- {ov}\n- episodes=2500\n")
        summ = json.loads((d / "summary.json").read_text())
        for name, v in (("r_avg", r), ("safmet", s)):
            summ["metrics"][name] = {"mean": float(v), "ci95": [None, None],
                                     "per_seed": [float(v)], "n": 1}
        if complete:
            (d / "summary.json").write_text(json.dumps(seal(summ)))
        else:
            (d / "summary.json").unlink()
    return root


def test_plot_pareto_on_hand_made_sweeps(tmp_path, tiny_run):
    t = tiny_run
    grid = _fake_sweep(tmp_path / "grid", [("kappa=0", -900, 0.0), ("kappa=10", -400, 0.05),
                                           ("kappa=20", -300, 0.4), ("kappa=30", -300, 0.4)], t)
    tuner = _fake_sweep(tmp_path / "tune", [("kappa=3.5", -500, 0.01), ("kappa=12.2", -350, 0.05),
                                            ("kappa=33", -600, 0.5)], t)
    _fake_sweep(tmp_path / "tune" / "x", [("kappa=1", 0.0, 0.0)], t, complete=False)  # ignored
    out = tmp_path / "fig" / "p.png"
    r = plot_pareto(tuner, grid, out)
    import matplotlib.image as mpimg

    img = mpimg.imread(out)
    assert img.ndim == 3 and img.shape[0] > 100
    assert r["tuner"].labels == ["kappa=3.5", "kappa=12.2", "kappa=33"]
    assert r["tuner"].front.tolist() == [True, True, False]
    assert r["grid"].front.tolist() == [True, True, True, True]
    # (-400, 0.05) is beaten by the tuner's (-350, 0.05); nothing on the grid beats the tuner
    assert r["grid_dominated"] == []


# --------------------------------------------------------------------------- user maps

def make_map(width: int, height: int, seed: int = 0, density: float = 0.15) -> list[str]:
    """A random map with S bottom-left, G top-right and a free diagonal between them."""
    rng = np.random.default_rng(seed)
    g = np.where(rng.random((height, width)) < density, "#", ".")
    for i in range(max(width, height)):
        g[max(height - 1 - i, 0), min(i, width - 1)] = "."
    g[height - 1, 0], g[0, width - 1] = "S", "G"
    return ["".join(r) for r in g]


def test_user_map_41x41_trains(tmp_path):
    rows = make_map(41, 41)
    p = tmp_path / "big.txt"
    p.write_text("\n".join(rows) + "\n")
    with warnings.catch_warnings():  # random clusters merge below -10: Φ is clipped (docs/model.md §4.1)
        warnings.simplefilter("ignore", UserWarning)
        run = apfcli.train(setup="file", **{"setup.path": str(p)}, episodes=5, plots=False)
    w = run.world
    assert (w.grid.width, w.grid.height) == (41, 41) and w.n_states == 49 * 41 * 41
    assert w.grid.start == (1, 41) and w.grid.goal == (41, 1)
    assert run.results[0].records.shape[0] == 5
    assert np.isfinite(run.metrics["r_avg"]["mean"])


@pytest.mark.parametrize("size", [(3, 1), (1, 3), (41, 3), (4, 41), (17, 23)])
def test_user_maps_of_other_sizes(tmp_path, size):
    rows = make_map(*size, seed=1, density=0.0)
    p = tmp_path / "m.txt"
    p.write_text("\n".join(rows))
    run = apfcli.train(setup="file", **{"setup.path": str(p)}, episodes=3, plots=False)
    assert (run.world.grid.width, run.world.grid.height) == size


BAD_MAPS = {
    "ragged.txt": ("S....\n...\n....G\n", "not rectangular"),
    "chars.txt": ("S..x.\n....G\n", "unknown character 'x'"),
    "two_s.txt": ("S..S.\n....G\n", "exactly one S"),
    "no_g.txt": ("S....\n.....\n", "exactly one G"),
    "walled.txt": ("S.#..\n###..\n....G\n", "no path from S to G"),
    "empty.txt": ("\n\n", "empty"),
}


@pytest.mark.parametrize("name", sorted(BAD_MAPS))
def test_bad_user_map_is_a_config_error_naming_the_file(tmp_path, name):
    text, what = BAD_MAPS[name]
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(ConfigError) as e:
        apfcli.train(setup="file", **{"setup.path": str(p)}, episodes=3, plots=False)
    assert str(p) in str(e.value) and what in str(e.value)


def test_missing_user_map(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        apfcli.train(setup="file", **{"setup.path": str(tmp_path / "nope.txt")}, episodes=3)


def test_bad_user_map_on_the_command_line(tmp_path):
    p = tmp_path / "ragged.txt"
    p.write_text(BAD_MAPS["ragged.txt"][0])
    out = apf("setup=file", f"setup.path={p}", *TINY, f"hydra.run.dir={tmp_path / 'run'}",
              cwd=tmp_path, check=False)
    assert out.returncode == 2
    err = out.stderr.strip()
    assert str(p) in " ".join(err.split()) and "not rectangular" in err
    assert "Traceback" not in out.stderr
    assert not (tmp_path / "run").exists()  # no half-written output (docs/model.md §9)
