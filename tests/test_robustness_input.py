"""apf-robustness on bad and odd input (docs/robustness.md, docs/model.md §9): an `out=` that
is not a study's is refused before anything is written; `set=` entries are checked as apf
checks its overrides and take effect, or are refused; a claim of another setup is refused;
the documented `set=[...]` forms run; absurd sizes fail at once; SIGTERM exits 143; what a
study reads back from DIR is checked before it is built on."""
from __future__ import annotations

import contextlib
import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from robustness_cli import run_cli

from apfcli.robustness import cli
from apfcli.robustness.plan import make_plan

ROOT = Path(__file__).resolve().parents[1]
ROBUST = str(Path(sys.executable).with_name("apf-robustness"))
ENV = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR", "APF_NO_PREFLIGHT")}
TINY = ["family=setup3", "maps=1", "seeds=1", "episodes=5", "workers=1", "progress=false",
        "plots=false", "claims=[setup3_path_through_gap]"]


def refused(args: list[str], capsys) -> str:
    """Run the command; it must exit 2 with one line on stderr: that line."""
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        run_cli(args)
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("apf-robustness: error:"), err
    assert "Traceback" not in err
    return err


def listing(d: Path) -> dict:
    """Every file and directory under d: its bytes (files) and mtime."""
    out = {}
    for p in sorted(d.rglob("*")):
        st = p.stat()
        out[str(p.relative_to(d))] = (p.read_bytes() if p.is_file() else None, st.st_mtime_ns)
    return out


def _apf_run_dir(d: Path) -> Path:
    """A directory as `apf` leaves a run (the files that matter here)."""
    (d / ".hydra").mkdir(parents=True)
    (d / ".hydra" / "config.yaml").write_text("kappa: 15.0\nseeds: 1\n")
    (d / ".hydra" / "overrides.yaml").write_text("- kappa=15\n")
    (d / "summary.json").write_text('{"complete": true}\n')
    (d / "episodes.npz").write_bytes(b"PK\x03\x04 not really")
    return d


def _apf_sweep_dir(d: Path) -> Path:
    (d / "multirun.yaml").parent.mkdir(parents=True)
    (d / "multirun.yaml").write_text("hydra: {}\n")
    for j in ("0", "1"):
        _apf_run_dir(d / j)
    return d


# --------------------------------------------------------------------------- 1. out=


@pytest.mark.parametrize("kind", ["run", "sweep"])
@pytest.mark.parametrize("multirun", [False, True])
def test_out_of_an_apf_run_or_sweep_is_refused_with_nothing_written(kind, multirun, tmp_path, capsys):
    out = (_apf_run_dir if kind == "run" else _apf_sweep_dir)(tmp_path / "runs")
    before = listing(out)
    time.sleep(0.01)  # a rewrite would show in the mtimes
    err = refused([*(["-m", "shards=1"] if multirun else []), *TINY, f"out={out}"], capsys)
    assert "is not a robustness study" in err
    assert listing(out) == before


STUDY_ARGS = [*TINY[:1], "maps=2", *TINY[2:]]


@pytest.fixture(scope="module")
def made_study(tmp_path_factory):
    """A finished two-map study, made once; each test gets its own copy."""
    out = tmp_path_factory.mktemp("made") / "s"
    run_cli([*STUDY_ARGS, f"out={out}"])
    return out


@pytest.fixture
def small_study(made_study, tmp_path):
    import shutil

    out = tmp_path / "s"
    shutil.copytree(made_study, out)
    return out, [*STUDY_ARGS, f"out={out}"]


def test_a_study_under_another_config_is_refused_with_its_files_untouched(small_study, capsys):
    out, args = small_study
    before = listing(out)
    time.sleep(0.01)
    err = refused([*(a for a in args if not a.startswith("claims=")), "claims=all",
                   "resume=true"], capsys)
    assert "holds a study of another" in err
    assert listing(out) == before  # its .hydra/ too


# --------------------------------------------------------------------------- 2., 3. set=


@pytest.mark.parametrize("entry,key", [("episodes=10", "episodes"), ("seeds=3", "seeds"),
                                       ("seed=7", "seed"), ("progress=true", "progress")])
def test_set_refuses_the_studys_own_keys_naming_the_key_to_use(entry, key, tmp_path, capsys):
    """What is trained and what is recorded are one number: episodes, seeds and seed are
    the study's own keys, so `set=` may not give them a second value."""
    out = tmp_path / "s"
    err = refused([*TINY, f"set=[{entry}]", f"out={out}"], capsys)
    assert f"set: {key} is the study's own key: give {entry} instead" in err
    assert not out.exists()


@pytest.mark.parametrize("entry,message", [
    ("kappa=-1", "set: kappa: must be >= 0"),  # apf's own range check
    ("kappa=3", "compare kappa"),  # the claims' own variable: it would not take effect
    ("nope=1", "set: nope: unknown key"),
    ("level=[1,2]", "set: level: takes one option"),  # apf's group check
    ("potential.table={0:-8}", "would be merged into the default"),  # apf's dict check
    ("alpha=1,2", "a study sets one value"),
    ("setup=2", "the family draws every map"),
    ("gamma=lots", "set: gamma: must be a number"),
])
def test_set_entries_are_checked_like_apf_overrides(entry, message, tmp_path, capsys):
    out = tmp_path / "s"
    err = refused([*TINY, f"set=['{entry}']", f"out={out}"], capsys)
    assert message in err
    assert not out.exists()


def test_an_accepted_set_entry_takes_effect_in_every_config():
    fam = __import__("yaml").safe_load((ROOT / "conf" / "mapfamily" / "setup3.yaml").read_text())
    plan = make_plan(fam, {"maps": 1, "map_seed": 0, "seeds": 1, "seed": 0, "episodes": 5,
                           "set": []}, ["setup3_path_through_gap"],
                     extra=["max_steps=60", "alpha=0.25", "level=1"])
    assert plan.configs and all(c.plain["max_steps"] == 60 and c.plain["alpha"] == 0.25
                                and c.plain["episodes"] == 5 for c in plan.configs)


# --------------------------------------------------------------------------- 4. claims=


def test_a_claim_of_another_setup_is_refused_naming_its_family(tmp_path, capsys):
    out = tmp_path / "s"
    err = refused([*TINY[:-1], "claims=[setup3_path_through_gap,level4_best_reward]",
                   f"out={out}"], capsys)
    assert "claims: level4_best_reward is a claim of setup 1 (family setup1" in err
    assert "the claims of family setup3: " in err and "setup3_path_through_gap" in err
    assert not out.exists()


# --------------------------------------------------------------------------- 5. documented forms


def _documented_set() -> str:
    """The `set=` example of docs/robustness.md's key table, as written there."""
    text = (ROOT / "docs" / "robustness.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| `set` |"))
    return re.search(r"e\.g\. `([^`]*)`", row).group(1)


@pytest.mark.parametrize("form", ["DOC", "\"set=['max_steps=60']\"", "set=max_steps=60",
                                  "'set=[max_steps=60,alpha=0.25]'"])
def test_the_documented_set_forms_parse_as_bash_passes_them(form, tmp_path):
    """Each form as typed at a bash prompt (shlex splits it as bash does) gives the same
    entries."""
    typed = _documented_set() if form == "DOC" else form
    args = shlex.split(typed)
    argv = cli._argv([*TINY, *args, f"out={tmp_path / 's'}"])
    cli.register()  # as main() does before its preflight
    cli.preflight(argv)
    plan = cli._PLANNED["plan"]
    assert plan.settings["set"][0] == "max_steps=60"
    assert all(c.plain["max_steps"] == 60 for c in plan.configs)


def test_the_documented_set_example_runs(tmp_path):
    out = tmp_path / "s"
    run_cli([*TINY, *shlex.split(_documented_set()), f"out={out}"])
    study = json.loads((out / "study.json").read_text())
    assert study["meta"]["set"] == ["max_steps=60"]
    assert all(c["max_steps"] == 60 for c in study["signature"]["configs"])


# --------------------------------------------------------------------------- 6. bounds


@contextlib.contextmanager
def within(seconds: float):
    """Fail (not hang) if the block takes longer."""
    def alarm(signum, frame):
        raise TimeoutError(f"took more than {seconds} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@pytest.mark.parametrize("args,message", [
    (["maps=1000000000000"], "maps: at most 10000"),
    (["maps=0"], "maps: must be >= 1"),
    (["maps=-5"], "maps: must be >= 1"),
    (["seeds=1000000000"], "seeds: episodes × max_steps × seeds"),
    (["episodes=1000000000000"], "episodes: episodes × max_steps × seeds"),
    (["-m", "shards=1000000000"], "shards: at most 10000"),
    (["map_seed=9223372036854775800"], "map_seed: too large"),
    (["workers=100000"], "workers: at most"),
])
def test_absurd_sizes_fail_at_once_with_one_line(args, message, tmp_path, capsys):
    out = tmp_path / "s"
    with within(30):
        err = refused([*TINY, *args, f"out={out}"], capsys)
    assert message in err
    assert not out.exists()


# --------------------------------------------------------------------------- 7. signals


@pytest.mark.parametrize("sig,status", [(signal.SIGTERM, 143), pytest.param(
    signal.SIGINT, 130, marks=pytest.mark.slow)])
def test_a_signal_stops_the_study_with_128_plus_it_and_resume_continues(sig, status, tmp_path):
    out = tmp_path / "s"
    args = ["family=setup3", "maps=30", "seeds=1", "episodes=400", "workers=1",
            "progress=false", "plots=false", "claims=[setup3_path_through_gap]", f"out={out}"]
    p = subprocess.Popen([ROBUST, *args], cwd=tmp_path, env=ENV, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while not list((out / "maps").glob("*.json")) and time.monotonic() - t0 < 120:
        time.sleep(0.1)
    p.send_signal(sig)
    err = p.communicate(timeout=60)[1]
    assert p.returncode == status, err
    assert f"interrupted ({signal.Signals(sig).name})" in err and "resume=true" in err
    assert "Traceback" not in err
    kept = {q: q.stat().st_mtime_ns for q in (out / "maps").glob("*.json")}
    assert kept and json.loads((out / "robustness.json").read_text())["maps_done"] == len(kept)
    assert len(kept) < 30  # stopped early
    # resume=true continues from there (checked up to planning: the kept maps count)
    cli.register()  # as main() does before its preflight
    cli.preflight(cli._argv([*args, "resume=true"]))
    from apfcli.robustness.store import inspect_out

    done = inspect_out(out, cli._PLANNED["plan"], True, False)
    assert sorted(done) == sorted(json.loads(q.read_text())["index"] for q in kept)


# --------------------------------------------------------------------------- reading back


def _edit(path: Path, fn) -> None:
    d = json.loads(path.read_text())
    fn(d)
    path.write_text(json.dumps(d))


@pytest.mark.parametrize("damage,message", [
    (lambda out: _edit(out / "maps" / "0001.json",
                       lambda d: d["verdicts"]["setup3_path_through_gap"].update(verdict="holds")),
     "does not match its recorded SHA-256 digest"),
    (lambda out: (out / "maps" / "0001.json").write_text('{"index": 1, "compl'), "cannot be read"),
    (lambda out: (out / "maps" / "0001.json").write_text(
        (out / "maps" / "0000.json").read_text().replace('"index": 0', '"index": 1', 1)),
     "does not match its recorded SHA-256 digest"),
    (lambda out: _edit(out / "maps" / "0001.json", lambda d: (d.pop("digest"), d.update(seed=999))),
     "is not map 1 of this study's family"),
    (lambda out: (out / "study.json").write_text("[1, 2]"), "is not a study's description"),
])
def test_resume_checks_what_it_reads_back(small_study, damage, message, capsys):
    out, args = small_study
    damage(out)
    before = listing(out)
    time.sleep(0.01)
    err = refused([*args, "resume=true"], capsys)
    assert message in err
    assert listing(out) == before


@pytest.mark.parametrize("args,message", [
    (["out=/proc/x/y"], "out: cannot make /proc/x/y"),
    (["out=a,b"], "out: several values need -m"),
    (["-m", "maps=1,2"], "maps: a multirun sweeps shard= only"),
    (["claims=[]"], "claims: the list is empty"),
    (["claims=0.5"], "claims: must be all or a list"),
    (["set=['max_steps=12','max_steps=13']"], "set: max_steps is given twice"),
    (["family=1"], "mapfamily: unknown option '1'"),
    (["out=${nope}"], "out: Interpolation key 'nope' not found"),
    (["maps=\x1e"], "maps=\\x1e"),  # shown escaped: still one line
])
def test_other_bad_settings_found_by_fuzzing_are_one_line(args, message, tmp_path, capsys,
                                                          monkeypatch):
    monkeypatch.chdir(tmp_path)
    err = refused([*TINY, *args], capsys)
    assert message in err
    assert not list(tmp_path.iterdir())


def test_the_pages_are_built_only_on_a_study_that_checks(small_study, tmp_path, capsys):
    """python -m apfcli.robustness.link reads robustness.json: its maps and verdicts must be
    those of maps/, whose files must check."""
    from apfcli.robustness import link

    out, _ = small_study
    page = tmp_path / "page.md"
    page.write_text(f"x\n<!-- begin generated: {link.DOC_BLOCK} -->\n<!-- end generated -->\n")
    link.main(["--doc", str(page), str(out)])
    assert "#### Family `setup3`" in page.read_text()
    (out / "maps" / "0001.json").unlink()  # a map gone: the summary counts one that is not there
    before = page.read_text()
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        link.main(["--doc", str(page), str(out)])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and len(err.splitlines()) == 1 and "does not match" in err
    assert page.read_text() == before
