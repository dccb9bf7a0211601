"""The command line in a person's hands: `apf --help` from the schema, output that reads whole
in a log, the one line per sweep job and the table at a sweep's end, quiet and NO_COLOR,
shell completion, and a run's config composed once.

The subprocesses run with stdout and stderr to files or pipes, i.e. as in a Slurm log.
"""
from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import signal
import subprocess
import sys
from io import StringIO
from pathlib import Path

import pytest
import yaml

from apfcli.measure.intervals import fmt_interval
from apfcli.run.config import GROUPS, ApfConfig
from apfcli.run.ui import help as apf_help
from apfcli.run.ui.console import AppConsole, PlainProgress
from apfcli.run.ui.tables import TABLE_METRICS, job_label, sweep_table

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
APF = str(BIN / "apf")
ENV = {k: v for k, v in os.environ.items()
       if k not in ("HYDRA_FULL_ERROR", "APF_NO_PREFLIGHT", "NO_COLOR", "FORCE_COLOR",
                    "TTY_COMPATIBLE", "TTY_INTERACTIVE")}
TINY = ["episodes=3", "plots=false", "eval_every=2"]
COLOUR = re.compile(r"\x1b\[[0-9;]*?(?:3[0-9]|9[0-7]|38)[;m]")  # a foreground colour code


def apf(args, cwd, env=None, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([APF, *args], cwd=cwd, env={**ENV, **(env or {})},
                          capture_output=True, text=True, timeout=300, **kw)


# --------------------------------------------------------------------------- help

def test_help_is_apfs_own_from_the_schema(tmp_path):
    p = apf(["--help"], tmp_path, env={"COLUMNS": "100"})
    assert p.returncode == 0 and p.stderr == ""
    out = p.stdout
    lines = out.splitlines()
    assert lines[0].startswith("apf — ") and "powered by Hydra" not in out
    assert len(lines) <= 55, len(lines)  # about a screen (52 with figures.format and .dpi)
    assert not list(tmp_path.iterdir())  # nothing composed, nothing written
    flat = " ".join(out.split())
    # every group with every option of conf/<group>/, the default named
    for g, default, options, _ in apf_help.group_rows():
        assert sorted(options) == sorted(f.stem for f in (ROOT / "conf" / g).glob("*.yaml"))
        head = f"{g}={default}" if default else f"+{g}=NAME"
        assert head in out, g
        assert all(o in flat for o in options), g
    # every top-level key, its default and its meaning, one row each
    for row in apf_help.key_rows():
        hits = [ln for ln in lines if ln.strip().startswith(f"{row.key}={row.default} ")]
        assert len(hits) == 1, row
        assert " ".join(row.help.replace("`", "").split()) in flat, row
    for where in ("apf -m", "+experiment=", "apf-report", "setup.path", "--hydra-help",
                  "docs/model.md"):
        assert where in out, where


def test_version_is_apfs_with_its_dependencies(tmp_path):
    from importlib import metadata

    p = apf(["--version"], tmp_path, env={"COLUMNS": "100"})
    assert p.returncode == 0 and p.stderr == ""
    lines = p.stdout.splitlines()
    assert lines[0] == f"apf {metadata.version('apf')}"
    text = " ".join(lines[1:])
    for name in ("numpy", "hydra-core", "omegaconf", "matplotlib", "rich"):
        assert f"{name} {metadata.version(name)}" in text
    assert "Hydra " not in p.stdout and all(len(ln) <= 100 for ln in lines)


def test_hydra_help_stays_hydras(tmp_path):
    p = apf(["--hydra-help"], tmp_path)
    assert p.returncode == 0 and "== Flags ==" in p.stdout and "--shell-completion" in p.stdout


def test_every_schema_field_has_its_meaning_and_its_default_is_the_configs():
    """The schema is the one source of key docs, and conf/config.yaml agrees with its defaults."""
    import typing

    hints = typing.get_type_hints(ApfConfig)
    for f in dataclasses.fields(ApfConfig):
        assert f.metadata.get("help"), f.name
        if f.name in GROUPS or dataclasses.is_dataclass(hints[f.name]):
            for sub in dataclasses.fields(hints[f.name]):
                assert sub.name == "name" or sub.metadata.get("help"), (f.name, sub.name)
    shipped = yaml.safe_load((ROOT / "conf" / "config.yaml").read_text())
    rows = {r.key: r.default for r in apf_help.key_rows()}
    flat = {}
    for k, v in shipped.items():
        if k in ("defaults", "hydra"):
            continue
        for sub, x in (v.items() if isinstance(v, dict) and f"{k}." in " ".join(rows) else [("", v)]):
            flat[f"{k}.{sub}" if sub else k] = x  # a node of keys (goal, start, figures) by its keys
    for k, v in flat.items():
        assert rows[k] == apf_help.fmt_default(v), k
    assert set(rows) >= set(flat)


def test_readme_key_tables_are_the_schemas():
    from tools import readme

    assert readme.current(ROOT / "README.md") == readme.tables(), \
        "rerun: python -m tools.readme README.md"
    for r in apf_help.key_rows():
        assert f"| `{r.key}` | `{r.default}` |" in readme.tables()


def test_apf_report_help(capsys):
    from apfcli.report.cli import main as report_main

    with pytest.raises(SystemExit) as e:
        report_main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "common commands:" in out and "apf-report --thesis" in out and "exit status 2" in out
    assert max(len(ln) for ln in out.splitlines()) <= 80


# --------------------------------------------------------------------------- in a log

def _table_rows(text: str) -> list[list[str]]:
    return [[c.strip() for c in ln.strip().strip("│┃").split("│" if "│" in ln else "┃")]
            for ln in text.splitlines() if ln.startswith(("│", "┃"))]


def _tables(text: str) -> list[list[list[str]]]:
    """Every table of a console's text, as rows of cells (a table starts at its top line)."""
    out: list[list[list[str]]] = []
    for ln in text.splitlines():
        if ln.startswith("┏"):
            out.append([])
        elif out and ln.startswith(("│", "┃")):
            out[-1] += _table_rows(ln)
    return out


def _joined(tables: list[list[list[str]]]) -> list[list[str]]:
    """The parts of a table split by columns, joined again by their key column."""
    rows = [list(r) for r in tables[0]]
    for t in tables[1:]:
        assert [r[0] for r in t] == [r[0] for r in rows]  # the key column repeated
        for r, more in zip(rows, t):
            r += more[1:]
    return rows


def _widest(text: str) -> int:
    return max((len(ln) for ln in text.splitlines()), default=0)


def test_a_run_in_a_log_at_100_columns_fits_with_whole_cells(tmp_path):
    out_file = tmp_path / "log.txt"
    with open(out_file, "w") as f:
        p = subprocess.run([APF, *TINY, "seeds=8", f"hydra.run.dir={tmp_path / 'run'}"],
                           cwd=tmp_path, env={**ENV, "COLUMNS": "100"}, stdout=f,
                           stderr=subprocess.PIPE, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    text = out_file.read_text()
    assert "…" not in text and "\x1b[" not in text
    assert _widest(text) <= 100 and _widest(p.stderr) <= 100
    lines = text.splitlines()
    assert re.fullmatch(r"episodes=3 · eval_every=2 · setup 1 · level 1 · 8 seeds — trained in "
                        r"\d+\.\d\d s, [\d,]+ moves", lines[0]), lines[0]  # the title, whole
    tables = _tables(text)
    assert len(tables) >= 2  # 11 columns do not fit in 100: split, the key column repeated
    rows = _joined(tables)
    assert rows[0] == ["metric", "mean", "95% CI"] + [f"seed {s}" for s in range(8)]
    assert [r[0] for r in rows[1:]] == list(TABLE_METRICS)
    number = r"-?\d[\d.]*(e[+-]\d+)?|—"
    for r in rows[1:]:
        assert len(r) == 11, r
        assert all(re.fullmatch(number, c) for c in [r[1]] + r[3:]), r
        assert re.fullmatch(rf"—|\[({number}), ({number})\]", r[2]), r
    assert lines[-1] == f"run directory: {tmp_path / 'run'}"
    # progress: the plain start line, no live bar
    assert "━" not in p.stderr and "\r" not in p.stderr
    assert p.stderr.splitlines() == ["episodes=3 · eval_every=2 · setup 1 · level 1 · 8 seeds: "
                                     "0/24 episodes"]


def test_a_sweep_names_its_jobs_and_ends_with_one_table(tmp_path):
    sweep = tmp_path / "sweep"
    p = apf(["-m", "kappa=0,5", "seeds=2", *TINY, f"hydra.sweep.dir={sweep}"], tmp_path,
            env={"COLUMNS": "100"})
    assert p.returncode == 0, p.stderr
    assert _widest(p.stdout) <= 100 and _widest(p.stderr) <= 100
    lines = p.stdout.splitlines()
    for job, kappa in ((0, 0), (1, 5)):
        i = next(i for i, ln in enumerate(lines) if ln.startswith(f"job {job} · "))
        line = lines[i] if " — r_avg " in lines[i] else lines[i] + " " + lines[i + 1].strip()
        assert line.startswith(f"job {job} · κ={kappa} · episodes=3 · eval_every=2 · setup 1 · "
                               "level 1 · 2 seeds — "), line
        # two seeds: the seeds, no interval (apfcli/measure/intervals.py)
        assert "r_avg" in line and "safmet" in line and "(seeds " in line and "[" not in line
    start = lines.index(next(ln for ln in lines if ln.startswith("sweep: 2 job(s), 2 complete")))
    rows = _joined(_tables("\n".join(lines[start:])))
    assert rows[0][:2] == ["job", "κ"] and rows[0][-1] == "status"
    summaries = [json.loads((sweep / str(j) / "summary.json").read_text()) for j in (0, 1)]
    for r, s in zip(rows[1:], summaries):
        assert r[1] == str(int(s["config"]["kappa"])) and r[-1] == "complete"
        assert r[2] == fmt_interval(s["metrics"]["r_avg"]) and "(seeds " in r[2]
    assert lines[-2:] == [f"sweep directory: {sweep}", f"report: apf-report {sweep}"]
    assert "…" not in p.stdout


def test_a_sweep_jobs_line_breaks_between_its_parts():
    from apfcli.run.ui.tables import result_line

    m = {"r_avg": {"mean": -1278.25, "ci95": [-2498.0, -59.23]},
         "safmet": {"mean": 1.744, "ci95": [-0.8229, 4.311]},
         "goal_rate": {"mean": 0.3, "ci95": [-0.3353, 0.9353]}}
    label = "job 12 · κ=15 · τ=5 · q=40 · episodes=2500 · setup 3 · level 3b · 8 seeds"
    one = result_line(label, m, 2.5)
    assert len(one) > 100 and result_line(label, m, 2.5, width=200) == one
    lines = result_line(label, m, 2.5, width=100).splitlines()
    assert lines[0] == f"{label} — 2.50 s" and all(len(ln) <= 100 for ln in lines)
    assert " · ".join(ln.strip() for ln in lines[1:]) == one[len(label) + 3:-len(" · 2.50 s")]
    narrow = result_line(label, m, 2.5, width=40).splitlines()  # between parts, none cut
    joined = "".join(narrow)
    assert all(len(ln) <= 40 for ln in narrow) and joined.count("[") + joined.count("±") == 3


def test_quiet_prints_nothing_and_no_color_has_no_colour(tmp_path):
    p = apf([*TINY, "quiet=true", f"hydra.run.dir={tmp_path / 'q'}"], tmp_path)
    assert p.returncode == 0 and p.stdout == "" and p.stderr == ""
    assert json.loads((tmp_path / "q" / "summary.json").read_text())["complete"] is True
    forced = apf(["kappa=-1"], tmp_path, env={"FORCE_COLOR": "1"})
    assert forced.returncode == 2 and COLOUR.search(forced.stderr)  # the check can fail
    plain = apf(["kappa=-1"], tmp_path, env={"FORCE_COLOR": "1", "NO_COLOR": "1"})
    assert plain.returncode == 2 and "kappa: must be >= 0" in plain.stderr
    assert not COLOUR.search(plain.stderr)


def test_plain_progress_prints_at_a_sensible_rate():
    now = [0.0]
    buf = StringIO()
    bar = PlainProgress(AppConsole(file=buf, width=60), every_s=10, clock=lambda: now[0])
    task = bar.add_task("job 3 · κ=5", total=2500, unit="episodes")
    for done in range(1, 2501):
        now[0] = done * 0.02  # 50 s in all
        bar.update(task, completed=done)
    lines = buf.getvalue().splitlines()
    assert lines[0] == "job 3 · κ=5: 0/2,500 episodes"
    assert len(lines) == 1 + 5  # one at the start, then one per 10 s
    assert lines[1] == "job 3 · κ=5: 500/2,500 episodes (20%) · 0:00:10 elapsed · eta 0:00:40"


def test_a_wide_table_is_split_by_columns_never_cut():
    """apf-report's tables are 190-400 characters wide: at 100 columns each becomes parts
    that fit, each repeating the key column, every cell whole; in a log and on a terminal."""
    from rich.table import Table

    t = Table(title="κ sweep, level 1")
    heads = ["κ"] + [f"metric number {i} (95% CI)" for i in range(9)]
    for h in heads:
        t.add_column(h)
    cells = [[str(k)] + [f"-{k}5810.25 [-1.587e+04, 1.249e+04]" for _ in range(9)]
             for k in (0, 15)]
    for r in cells:
        t.add_row(*r)
    for terminal in (False, True):
        buf = StringIO()
        console = AppConsole(file=buf, width=100, force_terminal=terminal, color_system=None)
        console.print(t)
        text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", buf.getvalue())
        assert "…" not in text and _widest(text) <= 100
        tables = _tables(text)
        assert len(tables) >= 3
        assert _joined(tables) == [heads] + cells
        assert text.splitlines()[0] == "κ sweep, level 1"
        assert "κ sweep, level 1 (continued)" in text.splitlines()
    buf = StringIO()
    narrow = Table()
    narrow.add_column("k")
    narrow.add_column("v")
    narrow.add_row("a", "one two three four five six seven")
    AppConsole(file=buf, width=20).print(narrow)  # one column too wide for 20: it wraps
    assert _widest(buf.getvalue()) <= 20 and "…" not in buf.getvalue()
    assert " ".join(" ".join(r[1] for r in _table_rows(buf.getvalue())[1:]).split()) == \
        "one two three four five six seven"


def test_a_table_that_fits_is_one_table():
    from rich.table import Table

    t = Table()
    t.add_column("a")
    t.add_row("1")
    buf = StringIO()
    AppConsole(file=buf, width=100).print(t)
    assert len(_tables(buf.getvalue())) == 1


def test_a_log_is_100_columns_unless_columns_says(monkeypatch):
    monkeypatch.delenv("COLUMNS", raising=False)
    assert AppConsole(file=StringIO()).width == 100
    monkeypatch.setenv("COLUMNS", "120")
    assert AppConsole(file=StringIO()).width == 120


def test_progress_keeps_its_counts_whole():
    """A long label gives way, the counts and clocks do not: the plain line of a log and
    rich's live bar on a terminal."""
    from apfcli.run.ui.console import progress

    label = "job 12 · κ=15 · τ=5 · q=40 · episodes=2500 · setup 3 · level 3b · variant L3b · 8 seeds"
    now = [0.0]
    buf = StringIO()
    plain = PlainProgress(AppConsole(file=buf, width=100), clock=lambda: now[0])
    task = plain.add_task(label, total=20000, unit="episodes")
    now[0] = 20.0
    plain.update(task, completed=12500)
    lines = buf.getvalue().splitlines()
    assert all(len(ln) <= 100 for ln in lines)
    assert lines[1].endswith(": 12,500/20,000 episodes (62%) · 0:00:20 elapsed · eta 0:00:12")
    assert lines[1].startswith("job 12 · κ=15") and "…" in lines[1]
    buf = StringIO()
    console = AppConsole(file=buf, width=100, force_terminal=True, color_system=None)
    with progress(console) as bar:
        t = bar.add_task(label, total=20000, unit="episodes")
        bar.update(t, completed=12500)
        bar.refresh()
    last = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", buf.getvalue().split("\r")[-1]).splitlines()
    shown = [ln for ln in last if "12500/20000" in ln]
    assert shown and all(len(ln) <= 100 for ln in shown)
    assert "episodes" in shown[0] and "eta" in shown[0]


def test_labels_and_the_sweep_table_from_overrides():
    from omegaconf import OmegaConf

    cfg = OmegaConf.create({"setup": {"name": "1"}, "level": {"name": "3b"}, "seeds": 4})
    assert job_label(cfg, ["kappa=5", "level='3b'", "+variant=L2", "seeds=4", "plots=false"],
                     job=3) == "job 3 · κ=5 · variant L2 · setup 1 · level 3b · 4 seeds"
    assert job_label(cfg) == "setup 1 · level 3b · 4 seeds"
    m = {"r_avg": {"mean": -10.0, "ci95": [-12.0, -8.0]}, "safmet": {"mean": 0.5, "ci95": [None, None]},
         "goal_rate": {"mean": 1.0, "ci95": [1.0, 1.0]}}
    rows = [{"job": "0", "overrides": ["kappa=0", "seeds=2", "plots=False"], "metrics": m,
             "status": "complete"},
            {"job": "1", "overrides": ["kappa=5", "seeds=2", "plots=False"], "metrics": None,
             "status": "no summary"}]
    table, shared = sweep_table(rows)
    assert shared == ["seeds=2", "plots=false"]  # as typed, not as the basic sweeper wrote it
    buf = StringIO()
    AppConsole(file=buf, width=100).print(table)
    got = _table_rows(buf.getvalue())
    assert got[0] == ["job", "κ", "r_avg (95% CI)", "safmet (95% CI)", "goal_rate (95% CI)", "status"]
    assert got[1] == ["0", "0", "-10.0 ± 2.0", "0.5", "1 ± 0", "complete"]
    assert got[2] == ["1", "5", "—", "—", "—", "no summary"]


# --------------------------------------------------------------------------- completion

@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_bash_completion_of_the_apf_command(tmp_path):
    script = ('eval "$(apf -sc install=bash)"; COMP_LINE="apf level=3"; COMP_POINT=${#COMP_LINE}; '
              'COMP_WORDS=(apf level=3); COMP_CWORD=1; hydra_bash_completion; '
              'echo "${COMPREPLY[@]}"')
    p = subprocess.run(["bash", "-c", script], cwd=tmp_path, capture_output=True, text=True,
                       env={**ENV, "PATH": f"{BIN}{os.pathsep}{ENV.get('PATH', '')}"}, timeout=300)
    assert p.returncode == 0, p.stderr
    conf_levels = (Path(__file__).resolve().parents[1] / "conf" / "level").glob("3*.yaml")
    assert set(p.stdout.split()) == {f"level={f.stem}" for f in conf_levels}
    assert {"level=3a", "level=3b", "level=3c"} <= set(p.stdout.split())


# --------------------------------------------------------------------------- start-up

WHAT_LOADS = """
import atexit, json, sys
atexit.register(lambda: print(json.dumps(sorted(sys.modules)), file=sys.stderr))
sys.argv = ["apf", *sys.argv[1:]]
from apfcli.run.cli import main
main()
"""


@pytest.mark.parametrize("args, needs, not_loaded", [
    (["--help"], {"apfcli.run.ui.help"},
     {"numpy", "rich", "apfcli.run.training", "apfcli.run.preflight", "hydra_plugins"}),  # no plugin scan
    ([*TINY, "progress=false"], {"numpy", "apfcli.run.training", "apfcli.run.ui.sweep"},
     {"matplotlib", "apfcli.report", "apfcli.figures", "apfcli.gym", "gymnasium", "optuna",
      "submitit", "joblib", "hydra_plugins.apf_batched_launcher._core",
      "hydra_plugins.apf_slurm_launcher._core", "importlib.metadata", "email"}),
])
def test_start_up_loads_only_what_it_needs(tmp_path, args, needs, not_loaded):
    p = subprocess.run([sys.executable, "-c", WHAT_LOADS, *args, f"hydra.run.dir={tmp_path / 'r'}"],
                       cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    loaded = set(json.loads(p.stderr.strip().splitlines()[-1]))
    assert needs <= loaded
    assert not {m for m in loaded for n in not_loaded if m == n or m.startswith(n + ".")}


# --------------------------------------------------------------------------- composed once

def _main(monkeypatch, argv, env=None, sweep_calls=None):
    """apf's main() in this process, counting Hydra's compositions of the primary config
    (and, into `sweep_calls`, of sweep jobs): the config loader of every Hydra that
    GlobalHydra is given counts them."""
    from hydra.core.global_hydra import GlobalHydra

    from apfcli.run import cli

    calls = []
    initialize = GlobalHydra.initialize

    def counting_initialize(self, hydra):
        initialize(self, hydra)
        loader = hydra.config_loader
        load, load_sweep = loader.load_configuration, loader.load_sweep_config

        def load_configuration(*a, **kw):
            calls.append(list(kw.get("overrides", a[1] if len(a) > 1 else [])))
            return load(*a, **kw)

        def load_sweep_config(master_config, sweep_overrides):
            if sweep_calls is not None:
                sweep_calls.append(list(sweep_overrides))
            return load_sweep(master_config, sweep_overrides)

        loader.load_configuration, loader.load_sweep_config = load_configuration, load_sweep_config

    monkeypatch.setattr(GlobalHydra, "initialize", counting_initialize)
    monkeypatch.setattr(sys, "argv", ["apf", *argv])
    for k, v in (env or {}).items():
        monkeypatch.setenv(k, v)
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        cli.main()
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)
    return calls


def test_a_run_is_composed_once_and_written_as_hydra_writes_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = [*TINY, "progress=false", "level=4"]
    calls = _main(monkeypatch, [*args, f"hydra.run.dir={tmp_path / 'a'}"])
    assert len(calls) == 1  # the check's composition is the run's
    # Hydra's own way (no check): it composes twice more (get_mode, run); the same files
    calls = _main(monkeypatch, [*args[:-1], "level='4'", f"hydra.run.dir={tmp_path / 'b'}"],
                  env={"APF_NO_PREFLIGHT": "1"})
    assert len(calls) == 2
    for name in ("config.yaml", "hydra.yaml", "overrides.yaml"):
        a, b = ((tmp_path / d / ".hydra" / name).read_text() for d in ("a", "b"))
        assert a == b.replace(str(tmp_path / "b"), str(tmp_path / "a")), name
    sa, sb = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("a", "b"))
    assert sa["metrics"] == sb["metrics"] and sa["config"] == sb["config"]


def test_a_sweeps_master_config_is_composed_once(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    calls = _main(monkeypatch, ["-m", "kappa=1,2", *TINY, "progress=false", "quiet=true",
                                f"hydra.sweep.dir={tmp_path / 's'}"])
    master = [c for c in calls if "kappa=1,2" in c]
    assert len(master) == 1  # Hydra alone: get_mode and multirun compose it again
    assert all((tmp_path / "s" / j / "summary.json").is_file() for j in ("0", "1"))


@pytest.mark.parametrize("launcher", ["batched", "basic"])
def test_a_sweep_composes_each_choice_of_groups_once(tmp_path, monkeypatch, launcher):
    # the check composes one config per set of config-group choices and each job's values
    # on a copy (apfcli.run.preflight._SweepComposer); the launcher takes copies of those
    # (ComposedLoader) and the sweeper's own check skips them (_skip_checked), instead of
    # composing each job twice more, and the job files are the ones Hydra's own way writes
    monkeypatch.chdir(tmp_path)
    args = ["-m", "kappa=1,2", "level='1','4'", *TINY, "progress=false", "quiet=true",
            f"hydra/launcher={launcher}"]
    if launcher == "batched":
        args += ["hydra.launcher.n_jobs=1", "hydra.launcher.n_plot_jobs=1"]
    ours = []
    _main(monkeypatch, [*args, f"hydra.sweep.dir={tmp_path / 'a'}"], sweep_calls=ours)
    assert sorted(ours) == [["level='1'"], ["level='4'"]]
    alone = []  # Hydra's own way: the sweeper and the launcher compose each job
    _main(monkeypatch, [*args, f"hydra.sweep.dir={tmp_path / 'b'}"],
          env={"APF_NO_PREFLIGHT": "1"}, sweep_calls=alone)
    assert len(alone) == 8 and len({tuple(j) for j in alone}) == 4
    for job in ("0", "1", "2", "3"):
        for name in ("config.yaml", "hydra.yaml", "overrides.yaml"):
            a, b = ((tmp_path / d / job / ".hydra" / name).read_text() for d in ("a", "b"))
            assert a == b.replace(str(tmp_path / "b"), str(tmp_path / "a")), (job, name)


def test_the_sweepers_own_check_runs_only_on_jobs_apfs_check_did_not_compose():
    from apfcli.run.preflight import ComposedLoader, _skip_checked

    class Sweeper:
        def __init__(self):
            self.seen = []

        def validate_batch_is_legal(self, batch):
            self.seen.append([list(b) for b in batch])

    master = object()
    s = Sweeper()
    _skip_checked(s, ComposedLoader(None, master, frozenset({("kappa=1",), ("kappa=2",)})), master)
    s.validate_batch_is_legal([["kappa=1"], ["kappa=3"], ["kappa=2"]])
    assert s.seen == [[["kappa=3"]]]
    other = Sweeper()  # a sweeper that samples: apf's check composed none of its jobs
    _skip_checked(other, ComposedLoader(None, master), master)
    other.validate_batch_is_legal([["kappa=1"]])
    assert other.seen == [[["kappa=1"]]]


def test_the_batched_launcher_does_not_validate_what_the_check_validated(tmp_path, monkeypatch):
    # apf's check validated every job; the launcher's plan validates only jobs it did not
    # (a sweep started without the check: APF_NO_PREFLIGHT=1)
    from hydra_plugins.apf_batched_launcher import _core

    monkeypatch.chdir(tmp_path)
    validated = []
    real = _core.validate
    monkeypatch.setattr(_core, "validate", lambda cfg: validated.append(cfg.kappa) or real(cfg))
    args = ["-m", "kappa=1,2", *TINY, "progress=false", "quiet=true", "hydra/launcher=batched",
            "hydra.launcher.n_jobs=1", "hydra.launcher.n_plot_jobs=1"]
    _main(monkeypatch, [*args, f"hydra.sweep.dir={tmp_path / 'a'}"])
    assert validated == []
    _main(monkeypatch, [*args, f"hydra.sweep.dir={tmp_path / 'b'}"], env={"APF_NO_PREFLIGHT": "1"})
    assert sorted(validated) == [1.0, 2.0]
    assert all((tmp_path / d / j / "summary.json").is_file() for d in "ab" for j in "01")


@pytest.mark.parametrize("overrides", [
    ["level='1','3b'", "tau=1,5", "seeds=2"],
    ["+experiment=kappa_tradeoff", "potential.table={0:-9,1:-5,2:-3}"],
    ["++kappa=4", "~plots", "seed=range(2)", "setup='1','2'", "logger=[csv]"],
    ["kappa=1,2", "hydra.job.config.override_dirname.exclude_keys=[seed]", "seed=3"],
])
def test_the_checks_job_configs_are_hydras(overrides, tmp_path, monkeypatch):
    # every job config the check composes (and the launcher then gets) is
    # the one Hydra's load_sweep_config composes from the master config: values, flags,
    # hydra.overrides.task and override_dirname included
    from omegaconf import OmegaConf

    from apfcli.run.config import register_configs
    from apfcli.run.preflight import check_command_line

    monkeypatch.chdir(tmp_path)
    register_configs()
    checked = check_command_line(["-m", *overrides, f"hydra.sweep.dir={tmp_path}"])
    assert checked.jobs
    for job in checked.jobs:
        ours = checked.composer(list(job))
        hydras = checked.loader.load_sweep_config(checked.cfg, list(job))
        assert OmegaConf.to_yaml(ours) == OmegaConf.to_yaml(hydras), job
        assert ours == hydras
        for node in ("", "hydra"):
            a, b = (OmegaConf.select(c, node) if node else c for c in (ours, hydras))
            assert (OmegaConf.is_struct(a), OmegaConf.is_readonly(a)) == \
                (OmegaConf.is_struct(b), OmegaConf.is_readonly(b)), (job, node)


def _boom(cfg):
    raise RuntimeError(f"boom at kappa={cfg.kappa}")


@pytest.mark.parametrize("argv", [["kappa=2"], ["-m", "kappa=2,3"]])
def test_a_job_that_raises_is_reported_as_hydra_reports_it(tmp_path, monkeypatch, capsys, argv):
    # launch runs the checked config as @hydra.main would: the traceback from the task
    # function on, Hydra's hint, exit status 1 (a sweep: after every job ran)
    from apfcli.run.config import register_configs
    from apfcli.run.preflight import check_command_line, launch

    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    register_configs()
    checked = check_command_line([*argv, *TINY, f"hydra.run.dir={tmp_path / 'r'}",
                     f"hydra.sweep.dir={tmp_path / 's'}"])
    assert checked.runnable
    with pytest.raises(SystemExit) as e:
        launch(checked, _boom)
    assert e.value.code == 1
    err = capsys.readouterr().err
    frames = re.findall(r'File "[^"]*", line \d+, in (\w+)', err)
    assert frames == ["_boom"], err
    assert "RuntimeError: boom at kappa=2" in err and "HYDRA_FULL_ERROR=1" in err
    if "-m" in argv:  # the basic launcher ran both jobs before the sweep failed
        assert sorted(p.name for p in (tmp_path / "s").iterdir()) == ["0", "1", "multirun.yaml"]


def test_the_checks_flags_are_hydras(monkeypatch):
    # apfcli.run.preflight reads argv with its own copy of @hydra.main's flags (Hydra has no
    # public parser): a Hydra release that adds or changes a flag fails here first
    import argparse

    from hydra._internal.utils import get_args_parser  # the test's reference only

    from apfcli.run.preflight import args_parser

    def flags(parser):
        return {(tuple(sorted(a.option_strings)), a.dest, a.nargs, tuple(a.choices or ()),
                 a.const if a.nargs == "?" else None)
                for a in parser._actions if not isinstance(a, argparse._HelpAction)}

    assert flags(args_parser()) == flags(get_args_parser())


@pytest.mark.parametrize("overrides", [
    [], ["kappa=1"], ["kappa=0,5,10", "level='1','4'"], ["seed=range(3)", "kappa=1", "kappa=2,3"],
    ["+x=1,2", "~plots", "++tau=choice(1,5)", "q=[1,2]", "setup.rows=[a,'b c']"],
])
def test_the_jobs_of_a_basic_sweep_are_hydras(overrides):
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper  # the reference only
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from apfcli.run.overrides import sweep_jobs

    parsed = OverridesParser.create().parse_overrides(overrides)
    assert sweep_jobs(parsed) == BasicSweeper.split_arguments(parsed, None)[0]


@pytest.mark.parametrize("overrides", [
    ["kappa=3", "potential.table={0:-8}", "seeds=2"], ["+extra.a=1", "++kappa=4", "~plots"],
    ["nokey=1"], ["+kappa=1"], ["~nokey"], ["kappa=abc"],
])
def test_value_overrides_apply_as_hydra_applies_them(overrides):
    import copy

    from hydra import compose, initialize_config_module
    from hydra._internal.config_loader_impl import ConfigLoaderImpl  # the reference only
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from apfcli.run.config import register_configs
    from apfcli.run.overrides import apply_values

    register_configs()
    with initialize_config_module("apfcli.conf", version_base="1.3"):
        base = compose("config", return_hydra_config=True)
    parsed = OverridesParser.create().parse_overrides(overrides)
    ours, hydras = copy.deepcopy(base), copy.deepcopy(base)
    try:
        ConfigLoaderImpl._apply_overrides_to_config(parsed, hydras)
    except Exception:
        with pytest.raises(Exception):  # noqa: B017 (whatever Hydra raised, ours raises)
            apply_values(parsed, ours)
    else:
        apply_values(parsed, ours)
        assert ours == hydras


def test_two_commands_at_once_are_one_line_not_a_traceback():
    from apfcli.run.config import ConfigError
    from apfcli.run.preflight import check_command_line

    with pytest.raises(ConfigError, match="--multirun and --cfg: give only one of"):
        check_command_line(["-m", "kappa=0,1", "--cfg", "job"])
