"""Fuzzing where input meets apf (docs/model.md §9): command-line overrides of every key with
values of any type and size, map files of any bytes, and sweeps killed at any point then
resumed. Each input either runs or is refused with one line; a resumed sweep equals the
uninterrupted one.

`make test` runs a small budget in-process; `pytest -m slow` a larger one, and the same
properties against the real `apf` command (subprocesses, real kills).
"""
from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from apfcli import atomic
from apfcli.errors import NumericalError
from apfcli.run import limits, lock, rundir
from apfcli.run.config import ConfigError, from_dict, map_rows
from apfcli.run.overrides import format_value
from apfcli.run.preflight import check_command_line
from apfcli.world import Grid, load_map_file, parse_map

SMALL = settings(max_examples=6, deadline=None, derandomize=True,
                 suppress_health_check=list(HealthCheck))
LARGE = settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
APF = str(Path(sys.executable).with_name("apf"))
ENV = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR", "APF_NO_PREFLIGHT")}

# every key of the config, and the config groups (docs/model.md §9 lists what is checked)
KEYS = ["kappa", "q", "tau", "alpha", "gamma", "episodes", "max_steps", "eval_every", "vmax",
        "seed", "seeds", "plots", "progress", "resume", "q_init", "setup.name", "setup.map",
        "setup.path", "level.pnet_boost", "level.cutoff", "potential.table", "potential.merge",
        "potential.prior", "potential.outside", "potential.goal_attraction", "reward.step",
        "reward.obstacle_hit", "reward.wall_hit", "reward.goal", "reward.near_obstacle",
        "reward.bands", "epsilon.kind", "epsilon.a", "epsilon.b", "epsilon.c",
        "epsilon.residual", "epsilon.value", "goal.condition", "start.random_episodes",
        "start.region", "limits.memory_gb", "limits.moves", "limits.map_side",
        "setup", "level", "potential", "reward", "epsilon", "limits"]

numbers = st.one_of(
    st.integers(-3, 60), st.integers(-10**40, 10**40),
    st.sampled_from([0, 1, 2**31, 2**63 - 1, 2**63, 10**9, 10**15]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e-320, 5e-324, 1e-300, 1e300, 1e308, -1e308, 0.5, 0.9, 1.0]))
scalars = st.one_of(numbers, st.booleans(), st.none(),
                    st.text(max_size=8), st.sampled_from(["1", "3b", "file", "decay", "full"]))
values = st.one_of(scalars, st.lists(scalars, max_size=4),
                   st.dictionaries(st.integers(-2, 5), numbers, max_size=4))
texts = st.one_of(values.map(format_value), st.text(max_size=12))


def _run_if_small(argv: list[str], tmp: Path) -> None:
    """A config the checks accept, run (train and write) when it is small enough for a
    test: it must run, or stop with NumericalError (exit 1, one line) — nothing else."""
    from hydra import compose, initialize_config_module

    from apfcli.run.training import train_config

    with initialize_config_module(config_module="apfcli.conf", version_base="1.3"):
        cfg = compose(config_name="config", overrides=argv)
    rows = map_rows(cfg)[0]
    cells = len(rows) * len(rows[0])
    if cfg.episodes * cfg.max_steps * cfg.seeds * max(cells / 121, 1) > 20_000:
        return  # accepted; too long to run in a test
    try:
        run = train_config(cfg)
        rundir.write_run(tmp, run, plots=False)
    except NumericalError:
        return
    assert rundir.read_summary(tmp)["complete"] is True


BASE = {"episodes": "3", "max_steps": "10", "plots": "false", "progress": "false"}


def _override_case(key: str, text: str, tmp: Path) -> None:
    argv = [f"{key}={text}", *(f"{k}={v}" for k, v in BASE.items() if k != key)]
    from hydra.core.global_hydra import GlobalHydra

    try:
        out = check_command_line(argv)
    except ConfigError as e:
        msg = str(e)
        assert msg and "\n" not in msg and "Traceback" not in msg, msg
        return
    except SystemExit as e:  # argparse: a flag-like override, exit 2 with its usage line
        assert e.code == 2
        return
    GlobalHydra.instance().clear()  # check keeps Hydra set up for launch; nothing launches here
    _run_if_small([a for a in out.argv if "=" in a], tmp)


@SMALL
@given(st.sampled_from(KEYS), texts)
def test_any_override_runs_or_is_one_line(tmp_path_factory, key, text):
    _override_case(key, text, tmp_path_factory.mktemp("o"))


@pytest.mark.slow
@LARGE
@given(st.sampled_from(KEYS), texts)
def test_any_override_runs_or_is_one_line_large(tmp_path_factory, key, text):
    _override_case(key, text, tmp_path_factory.mktemp("o"))


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(st.tuples(st.sampled_from(KEYS), texts), min_size=1, max_size=3))
def test_the_command_runs_or_exits_2_with_one_line(tmp_path_factory, items):
    d = tmp_path_factory.mktemp("cli")
    given = dict(items)  # one value per key: Hydra refuses a key given twice
    base = {**BASE, "limits.moves": "100000"}  # an accepted run stays short
    args = [f"{k}={v}" for k, v in {**base, **given}.items()]
    p = subprocess.run([APF, *args, f"hydra.run.dir={d / 'out'}"], cwd=d, env=ENV,
                       capture_output=True, text=True, timeout=600)
    assert "Traceback" not in p.stderr + p.stdout, p.stderr
    if p.returncode == 0:
        assert rundir.read_summary(d / "out") is not None
    else:
        lines = p.stderr.strip().splitlines()
        assert p.returncode in (1, 2) and len(lines) == 1 and lines[0].startswith("apf: "), \
            (p.returncode, p.stderr)


# --------------------------------------------------------------------------- map files

VALID = ["S.#..", "..#..", "....G"]
endings = st.sampled_from(["\n", "\r\n", "\r"])
encodings = st.sampled_from(["utf-8", "utf-8-sig", "utf-16", "latin-1", "cp1252"])
map_bytes = st.one_of(
    st.binary(max_size=200),
    st.tuples(st.lists(st.text(alphabet=".#SG\t \x00é", max_size=9), max_size=8), endings,
              encodings).map(lambda t: t[1].join(t[0]).encode(t[2], errors="replace")),
    st.tuples(endings, st.booleans(), st.integers(0, 3)).map(
        lambda t: ("\ufeff" if t[1] else "") + t[0] * t[2] + t[0].join(VALID) + t[0] * t[2]
    ).map(str.encode),
    st.integers(0, 60).map(lambda n: b"." * n * 1000),
)


def _map_case(data: bytes, tmp: Path) -> None:
    p = tmp / "m.txt"
    p.write_bytes(data)
    try:
        g = parse_map(load_map_file(p, max_bytes=limits.map_bytes(41)), f"setup.path ({p})")
    except ConfigError as e:
        assert str(e).startswith("setup.path") and "\n" not in str(e), str(e)
        return
    assert isinstance(g, Grid) and g.width * g.height > 0
    text = data.decode("utf-8-sig")
    if all(ch not in text for ch in "\t \x00é"):  # the valid maps, whatever their line ends
        assert set("".join(g.rows)) <= set(".#SG")


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(map_bytes)
def test_any_map_file_gives_a_grid_or_one_line(tmp_path_factory, data):
    _map_case(data, tmp_path_factory.mktemp("m"))


def test_line_ends_and_a_bom_do_not_change_the_map(tmp_path):
    want = parse_map(VALID).rows
    for ending in ("\n", "\r\n", "\r"):
        for bom in ("", "\ufeff"):
            p = tmp_path / "m.txt"
            p.write_bytes((bom + ending.join(VALID) + ending * 2).encode())
            assert parse_map(load_map_file(p)).rows == want, (ending, bom)


# --------------------------------------------------------------------------- resume

@pytest.fixture(scope="module")
def sweep_runs():
    """Three trained jobs of a sweep, and the directories they leave uninterrupted."""
    import copy

    from apfcli.run.training import train_config

    base = from_dict(episodes=12, eval_every=4, progress=False)  # composed once: the slow part
    out = []
    for k in (0.0, 5.0, 10.0):
        cfg = copy.deepcopy(base)
        cfg.kappa = k
        out.append(train_config(cfg))
    return out


class Killed(BaseException):
    """A process killed mid-write: its temporary file stays, nothing else happens."""


def _sweep(root: Path, runs, kill_at=None) -> None:
    """Write the sweep's jobs as apf does (lock, clean, resume check, write); the
    `kill_at`-th file write dies halfway (SIGKILL: no clean-up)."""
    calls = [0]
    real = atomic.atomic_write_bytes

    def write(path, data, *, sync=True):
        calls[0] += 1
        if calls[0] == kill_at:
            tmp = Path(path).parent / f".{Path(path).name}.{os.getpid()}.deadbeef.tmp"
            tmp.parent.mkdir(parents=True, exist_ok=True)
            tmp.write_bytes(data[: len(data) // 2])
            raise Killed
        real(path, data, sync=sync)

    try:
        atomic.atomic_write_bytes = write
        rundir.atomic_write_bytes = write
        for j, run in enumerate(runs):
            d = root / str(j)
            lock.acquire(d)
            try:
                rundir.clean_temp(d)
                if rundir.resume_check(d, run.config, list(run.world.grid.rows))[0] is None:
                    rundir.clear_run(d)
                    rundir.write_run(d, run, plots=False)
            finally:
                lock.release(d)
    finally:
        atomic.atomic_write_bytes = real
        rundir.atomic_write_bytes = real


def _same_sweep(a: Path, b: Path) -> None:
    """The same files; summaries equal but for the files' hashes (a zip entry carries its
    time), episodes.npz arrays bit for bit."""
    names = [sorted(str(p.relative_to(x)) for p in x.rglob("*") if p.is_file()) for x in (a, b)]
    assert names[0] == names[1]
    for name in names[0]:
        if name.endswith(rundir.SUMMARY):
            sa, sb = (json.loads((x / name).read_text()) for x in (a, b))
            sa.pop("file_digests"), sb.pop("file_digests")
            assert sa == sb, name
        elif name.endswith(".npz"):
            with np.load(a / name) as x, np.load(b / name) as y:
                assert x.files == y.files and all(x[k].tobytes() == y[k].tobytes()
                                                  for k in x.files), name
        else:
            assert (a / name).read_bytes() == (b / name).read_bytes(), name


@settings(max_examples=8, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(st.integers(1, 6))
def test_a_sweep_killed_anywhere_resumes_to_the_uninterrupted_result(tmp_path_factory,
                                                                      sweep_runs, kill_at):
    ref, root = tmp_path_factory.mktemp("ref"), tmp_path_factory.mktemp("killed")
    _sweep(ref, sweep_runs)
    with pytest.raises(Killed):
        _sweep(root, sweep_runs, kill_at=kill_at)
    assert list(root.rglob("*.tmp"))  # what the kill left
    _sweep(root, sweep_runs)  # resume=true
    _same_sweep(ref, root)


@pytest.mark.slow
@settings(max_examples=6, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.floats(0.5, 12.0), st.sampled_from([signal.SIGKILL, signal.SIGTERM, signal.SIGINT]))
def test_the_command_killed_anywhere_resumes_to_the_uninterrupted_result(
        tmp_path_factory, ref_sweep, after, sig):
    ref, args = ref_sweep
    d = tmp_path_factory.mktemp("kill")
    sweep = d / "sweep"
    p = subprocess.Popen([APF, *args, f"hydra.sweep.dir={sweep}"], cwd=d, env=ENV,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(after)
    p.send_signal(sig)
    p.wait(120)
    q = subprocess.run([APF, *args, "resume=true", f"hydra.sweep.dir={sweep}"], cwd=d, env=ENV,
                       capture_output=True, text=True, timeout=600)
    assert q.returncode == 0, q.stderr
    for job in ("0", "1", "2"):
        a, b = (json.loads((x / job / "summary.json").read_text()) for x in (ref, sweep))
        for s in (a, b):
            for k in ("wall_time_s", "train_time_s", "config", "file_digests", "summary_sha256"):
                s.pop(k)
        assert a == b, job
        with np.load(ref / job / "episodes.npz") as x, np.load(sweep / job / "episodes.npz") as y:
            assert all(x[k].tobytes() == y[k].tobytes() for k in x.files)
        assert not list((sweep / job).rglob("*.tmp"))


@pytest.fixture(scope="module")
def ref_sweep(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    args = ["-m", "kappa=0,5,10", "episodes=1500", "plots=true", "progress=false"]
    p = subprocess.run([APF, *args, f"hydra.sweep.dir={d / 'sweep'}"], cwd=d, env=ENV,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    return d / "sweep", args



# --------------------------------------------------------------------------- apf-robustness

ROBUST_KEYS = ["maps", "map_seed", "seeds", "seed", "episodes", "claims", "set", "out", "resume",
               "workers", "shard", "shards", "progress", "plots", "family"]
SET_ITEMS = ["max_steps=12", "alpha=0.5", "kappa=-1", "kappa=3", "episodes=3", "seeds=2",
             "nope=1", "level=[1,2]", "gamma=2", "setup=2", "limits.moves=10", "q=1e308",
             "potential.table={0:-8}", "tau=nan", "x", "=1", "-m"]
CLAIM_ITEMS = ["setup3_path_through_gap", "setup3_converges", "level4_best_reward", "nope", "all"]
OUTS = ["", ".", "..", "/", "/proc/x/y", "a,b", "${nope}", "x" * 300, "o/a b", "o/-x",
        "run/summary.json/x", "run", "sweep", "study"]


def _items(xs):
    return xs.map(lambda v: "[" + ",".join(v) + "]")


robust_values = {
    "set": st.one_of(_items(st.lists(st.sampled_from(SET_ITEMS), max_size=3)), texts,
                     st.lists(st.sampled_from(SET_ITEMS), max_size=2).map(
                         lambda v: "[" + ",".join(f"'{x}'" for x in v) + "]")),
    "claims": st.one_of(_items(st.lists(st.sampled_from(CLAIM_ITEMS), max_size=3)), texts),
    "out": st.one_of(st.sampled_from(OUTS), st.text(max_size=12).map(lambda t: "o/" + t)),
}
ROBUST_BASE = {"family": "setup3", "maps": "1", "seeds": "1", "episodes": "3", "workers": "1",
               "progress": "false", "plots": "false", "claims": "[setup3_path_through_gap]",
               "out": "study"}


def _tree(d: Path) -> dict:
    return {str(p.relative_to(d)): (p.read_bytes() if p.is_file() else None, p.stat().st_mtime_ns)
            for p in sorted(d.rglob("*"))}


def _robustness_case(items: dict, tmp: Path, capsys) -> None:
    """The settings either run a tiny study to its end or are refused with one line, exit
    2, and nothing in the directory changed (no half-made study)."""
    from apfcli.robustness import cli as rcli
    from apfcli.robustness.store import checked_maps, read_study

    (tmp / "run" / ".hydra").mkdir(parents=True)  # an apf run, a sweep, a finished study
    (tmp / "run" / ".hydra" / "config.yaml").write_text("kappa: 15\n")
    (tmp / "run" / "summary.json").write_text("{}")
    (tmp / "sweep" / "0").mkdir(parents=True)
    (tmp / "sweep" / "multirun.yaml").write_text("{}")
    args = [f"{k}={v}" for k, v in {**ROBUST_BASE, **items}.items()]
    before = _tree(tmp)
    old_argv, old_term, cwd = sys.argv, signal.getsignal(signal.SIGTERM), os.getcwd()
    os.chdir(tmp)
    capsys.readouterr()
    try:
        try:
            rcli.register()  # as main() does first
            argv = rcli._argv(args)
            rcli.preflight(argv)
        except SystemExit as e:
            err = capsys.readouterr().err.strip()
            assert e.code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
            # the line names what is wrong: a key (or the override) first
            assert re.match(r"apf-robustness: error: [\w.]+[:=]", err), err
            assert _tree(tmp) == before, err
            return
        plan = rcli._PLANNED["plan"]
        out = Path(str(OmegaConf_out(argv)))
        moves = len(plan.maps) * plan.agents * max(c.plain["episodes"] * c.plain["max_steps"]
                                                   for c in plan.configs) if plan.configs else 0
        if moves > 5_000 or len(plan.maps) > 3:
            return  # accepted; too long to run in a test
        sys.argv = ["apf-robustness", *args]
        rcli.main()
    finally:
        sys.argv = old_argv
        signal.signal(signal.SIGTERM, old_term)
        os.chdir(cwd)
    study = read_study(tmp / out)
    done = checked_maps(tmp / out, claims=[c["id"] for c in study["claims"]])
    summary = json.loads((tmp / out / "robustness.json").read_text())
    assert summary["maps_done"] == len(done) >= 1


def OmegaConf_out(argv: list[str]) -> str:
    """The out= the command line gives (the last one), as Hydra reads it."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    outs = [o for o in OverridesParser.create().parse_overrides([a for a in argv if "=" in a])
            if o.key_or_group == "out"]
    return str(outs[-1].value())


robust_settings = st.tuples(
    st.dictionaries(st.sampled_from(ROBUST_KEYS),
                    st.one_of(texts, st.sampled_from(["0", "-1", "2", "10**12", "1000000000",
                                                      "9223372036854775807", "true"])),
                    min_size=1, max_size=2),
    st.lists(st.one_of(*(st.tuples(st.just(k), v) for k, v in robust_values.items())),
             max_size=2)).map(lambda t: {**t[0], **dict(t[1])})


@SMALL
@given(robust_settings)
def test_any_robustness_settings_run_or_are_one_line(tmp_path_factory, capsys, items):
    _robustness_case(items, tmp_path_factory.mktemp("r"), capsys)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(robust_settings)
def test_any_robustness_settings_run_or_are_one_line_large(tmp_path_factory, capsys, items):
    _robustness_case(items, tmp_path_factory.mktemp("r"), capsys)


# --------------------------------------------------------------------------- apf-report inputs

@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """One tiny run directory (2 seeds, plots=false) and the table apf-report makes of it."""
    from apfcli.report.cli import main as report_main
    from apfcli.run.training import train_config

    d = tmp_path_factory.mktemp("tiny") / "run"
    rundir.write_run(d, train_config(episodes=12, seeds=2, eval_every=4, progress=False), plots=False)
    out = tmp_path_factory.mktemp("tiny_out")
    report_main([str(d), "--out", str(out), "--quiet"])
    return d, _table(out)


def _table(out: Path) -> list[dict]:
    import csv

    with open(out / "table.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k != "path"} for row in csv.DictReader(f)]


def _paths(node, prefix=()):
    """Every (dict key or list index) path of a JSON document."""
    out = [prefix]
    items = node.items() if isinstance(node, dict) else enumerate(node) \
        if isinstance(node, list) else []
    for k, v in items:
        out += _paths(v, prefix + (k,))
    return out


JUNK = st.one_of(st.sampled_from([math.nan, math.inf, -math.inf, "x", "", None, True, False, [],
                                  {}, 10**30, -1, 0, 1.5, 1e308, "1.0", [None], {"mean": 1}]),
                 st.floats(allow_nan=False, allow_infinity=False), st.integers())
# (what, where in [0, 1) or which path, a value, a bit, reseal: the summary's own digest
# recomputed, so that the field checks and not the digest must catch it)
summary_edits = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0, 1, exclude_max=True)),
    st.tuples(st.just("flip"), st.floats(0, 1, exclude_max=True), st.integers(0, 7)),
    st.tuples(st.just("set"), st.integers(0, 10**6), JUNK, st.booleans()),
    st.tuples(st.just("delete"), st.integers(0, 10**6), st.booleans()),
    st.tuples(st.just("extra"), st.integers(0, 10**6), JUNK, st.booleans()),
    st.tuples(st.just("schema"), st.sampled_from([0, 1, 3, -1, "2", None, 2.0, True]), st.booleans()),
    # what must still be reported, and the same: other whitespace and key order, or a time
    st.tuples(st.just("format"), st.sampled_from([None, 0, 1, 4]), st.booleans()),
    st.tuples(st.just("time"), st.floats(0, 1e6), st.booleans()))
npz_edits = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0, 1, exclude_max=True)),
    st.tuples(st.just("flip"), st.floats(0, 1, exclude_max=True), st.integers(0, 7)),
    st.tuples(st.just("arrays"), st.sampled_from(["drop", "extra", "nan", "inf", "short", "int",
                                                  "2d"]), st.integers(0, 100), st.booleans()))


def _edited_bytes(p: Path, edit) -> bool:
    """A byte-level edit of file p (truncate at a fraction, or flip a bit there); False,
    and p untouched, for an edit of another kind."""
    if edit[0] not in ("truncate", "flip"):
        return False
    data = p.read_bytes()
    at = int(edit[1] * len(data))
    p.write_bytes(data[:at] if edit[0] == "truncate"
                  else data[:at] + bytes([data[at] ^ (1 << edit[2])]) + data[at + 1:])
    return True


def _seal(s: dict) -> dict:
    from apfcli.run import verify

    try:
        return {**s, verify.SEAL: verify.content_digest(s)}
    except (ValueError, TypeError):  # NaN or inf: no canonical JSON, so nothing to seal
        return s


def _edit_summary(d: Path, edit) -> None:
    p = d / rundir.SUMMARY
    if _edited_bytes(p, edit):
        return
    s = json.loads(p.read_text())
    reseal = edit[-1]
    if edit[0] == "format":
        p.write_text(json.dumps(dict(reversed(s.items())) if edit[2] else s, indent=edit[1]))
        return
    if edit[0] == "time":
        s["wall_time_s"] = edit[1]
    elif edit[0] == "schema":
        s["schema"] = edit[1]
    else:
        paths = [q for q in _paths(s) if q]
        if edit[0] == "extra":
            paths = [()] + [q for q in paths if isinstance(_at(s, q), dict)]
        path = paths[edit[1] % len(paths)]
        if edit[0] == "extra":
            _at(s, path)["zz_extra"] = edit[2]
        elif edit[0] == "delete":
            _at(s, path[:-1]).pop(path[-1])
        else:
            _at(s, path[:-1])[path[-1]] = edit[2]
    p.write_text(json.dumps(_seal(s) if reseal else s))


def _at(node, path):
    for k in path:
        node = node[k]
    return node


def _edit_npz(d: Path, edit) -> None:
    p = d / rundir.EPISODES
    if _edited_bytes(p, edit):
        return
    _, op, which, reseal = edit
    with np.load(p) as z:
        arrs = {k: z[k] for k in z.files}
    name = sorted(arrs)[which % len(arrs)]
    a = arrs[name]
    if op == "drop":
        arrs.pop(name)
    elif op == "extra":
        arrs["zz_extra"] = np.zeros(3)
    elif op in ("nan", "inf") and a.size:
        a = a.astype(float)
        a.flat[which % a.size] = np.nan if op == "nan" else np.inf
        arrs[name] = a
    elif op == "short" and a.ndim and a.shape[-1]:
        arrs[name] = a[..., :-1]
    elif op == "int":
        arrs[name] = a.astype(np.int64)
    elif op == "2d":
        arrs[name] = a.reshape(-1)
    p.write_bytes(rundir.npz_bytes(arrs))
    try:
        s = json.loads((d / rundir.SUMMARY).read_bytes())
        s["file_digests"][rundir.EPISODES] = rundir.file_digest(p)
    except Exception:  # noqa: BLE001 — a summary the other edit broke: nothing to reseal
        return
    if reseal:  # a consistent pair: the digest recorded, the summary sealed again
        (d / rundir.SUMMARY).write_text(json.dumps(_seal(s)))


def _report_case(tiny, tmp: Path, edit_summary, edit_npz) -> None:
    """Damage a copy of the tiny run; apf-report must exit 0 with the table of what the
    summary says — the reference table when nothing was resealed — or exit 2 with one
    line and nothing written; never a traceback, never a NaN or a changed number."""
    import shutil

    from apfcli.report.cli import main as report_main

    src, ref = tiny
    d, out = tmp / "run", tmp / "out"
    shutil.copytree(src, d)
    if edit_summary is not None:
        _edit_summary(d, edit_summary)
    if edit_npz is not None:
        _edit_npz(d, edit_npz)
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            report_main([str(d), "--out", str(out), "--quiet"])
            code = 0
        except SystemExit as e:
            code = e.code
    err = err.getvalue()
    event("refused" if code == 2 else "reported")
    if code == 2:
        assert err.count("\n") == 1 and err.startswith("apf-report: error: "), err
        assert "Traceback" not in err and not out.exists(), err
        return
    assert code == 0 and err == "", (code, err)
    table = _table(out)
    assert "nan" not in json.dumps(table).lower()
    resealed = any(e is not None and e[0] not in ("truncate", "flip", "format") and e[-1]
                   for e in (edit_summary, edit_npz))
    if not resealed:
        assert table == ref
        return
    s = json.loads((d / rundir.SUMMARY).read_text())  # resealed: the table is the summary's
    for row in table:
        for name, m in s["metrics"].items():
            lo, hi = m["ci95"]
            assert [row[f"{name}.{k}"] for k in ("mean", "ci_lo", "ci_hi", "n")] == [
                "" if v is None else repr(v) if isinstance(v, float) else str(v)
                for v in (m["mean"], lo, hi)] + [str(m["n"])]


@settings(max_examples=100, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(st.one_of(st.tuples(summary_edits, st.none()), st.tuples(st.none(), npz_edits),
                 st.tuples(summary_edits, npz_edits)))
def test_any_run_directory_is_reported_right_or_refused_in_one_line(tmp_path_factory, tiny_run,
                                                                     edits):
    _report_case(tiny_run, tmp_path_factory.mktemp("r"), *edits)


@pytest.mark.slow
@LARGE
@given(st.one_of(st.tuples(summary_edits, st.none()), st.tuples(st.none(), npz_edits),
                 st.tuples(summary_edits, npz_edits)))
def test_any_run_directory_is_reported_right_or_refused_in_one_line_large(tmp_path_factory,
                                                                           tiny_run, edits):
    _report_case(tiny_run, tmp_path_factory.mktemp("r"), *edits)
