"""apf-report (issue #4): the sweep tables equal the runs' summaries, the figures exist, the
thesis comparison lists the thesis' values from apfcli/thesis_results.yaml, and level 3b's
q columns are found identical. The sweeps are tiny (40 episodes, 2 seeds, no per-run plots)
and made once per module through the real `apf -m` command line."""
from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from apfcli.report.cli import main as report_main
from apfcli.report.jobs import Job, flatten, matches
from apfcli.report.numbers import thesis_num
from apfcli.report.sweep import FIGDIR
from apfcli.report.thesis.claims import CLAIMS
from apfcli.report.thesis.context import load_thesis
from apfcli.report.thesis.tables import thesis_paper_agreement
from apfcli.report.tidy import have_pyarrow
from apfcli.run.rundir import read_summary

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]
TINY = ["episodes=40", "seeds=2", "plots=false", "progress=false"]


def apf(*args: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([str(BIN / "apf"), "-m", *args, *TINY], cwd=cwd, text=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def wait(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err[-2000:]


def apf_report(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "apf-report"), *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory) -> Path:
    """A thesis root with tiny versions of the presets: a κ sweep, a 3×2 τ × q grid on 3b,
    Table 7.1's five points (the real preset), and setups 2 and 3."""
    root = tmp_path_factory.mktemp("thesis")
    wait([  # two at a time: each is mostly Hydra's start-up
        apf("+experiment=kappa_tradeoff", "kappa=0,10,20", f"hydra.sweep.dir={root / 'kappa_tradeoff'}", cwd=root),
        apf("+experiment=table7_2", "tau=1,5,30", "q=0,40", f"hydra.sweep.dir={root / 'table7_2'}", cwd=root)])
    wait([apf("+experiment=table7_1", f"hydra.sweep.dir={root / 'table7_1'}", cwd=root),
          apf("+experiment=setup2", f"hydra.sweep.dir={root / 'setup2'}", cwd=root)])
    wait([apf("+experiment=setup3", f"hydra.sweep.dir={root / 'setup3'}", cwd=root)])
    return root


def _summaries(d: Path) -> dict[str, dict]:
    return {p.name: read_summary(p) for p in sorted(d.iterdir()) if p.is_dir() and p.name.isdigit()}


def _md_table(md: str, first_header: str) -> list[dict[str, str]]:
    """The rows of the markdown table whose first header cell is `first_header`."""
    lines = md.splitlines()
    for i, line in enumerate(lines):
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        if line.startswith("|") and cells[0] == first_header:
            rows = []
            for row in lines[i + 2:]:
                if not row.startswith("|"):
                    break
                rows.append(dict(zip(cells, [c.strip() for c in row.strip().strip("|").split(" | ")])))
            return rows
    raise AssertionError(f"no table with header {first_header!r}")


def _close(text: str, value: float) -> bool:
    """A report cell's number against the exact value: equal to the digits printed (half
    a unit of its last decimal), or to 4 significant digits for a number without decimals
    that fnum printed."""
    text = text.strip().replace("−", "-")
    dec = len(text.split(".")[1]) if "." in text else 0
    return (abs(float(text) - value) <= 0.5 * 10 ** -dec * (1 + 1e-9) + 1e-12
            or math.isclose(float(text), value, rel_tol=6e-4, abs_tol=1e-12))


def _mean_half(cell: str) -> tuple[str, str]:
    """(mean, half-width) of `m ± h`, or (mean, half of the interval) of `m [lo, hi]`, as
    printed."""
    if " ± " in cell:
        m, h = cell.split(" ± ")
        return m, h
    if " (seeds " in cell:  # fewer than three seeds: no interval
        return cell.split(" (seeds ")[0], ""
    m, rest = cell.split(" [")
    lo, hi = rest.rstrip("]").split(", ")
    return m, repr((float(hi) - float(lo)) / 2)


def test_digits_follow_the_interval_and_the_thesis_is_printed_as_printed():
    from apfcli.report.numbers import fmt_ci, thesis_num

    assert fmt_ci({"mean": 0.045123, "ci95": [0.045123 - 0.0005492, 0.045123 + 0.0005492]}) \
        == "0.04512 ± 0.00055"
    assert fmt_ci({"mean": -847.04, "ci95": [-963.84, -730.24]}) == "-847 ± 117"
    # a rate's interval is cut at [0, 1]; a count's at 0
    assert fmt_ci({"mean": 1 / 3, "ci95": [-1.101, 1.768], "bounds": (0.0, 1.0)}) == "0.3 [0.0, 1.0]"
    assert fmt_ci({"mean": 0.02, "ci95": [-0.01, 0.05], "bounds": (0.0, None)}) \
        == "0.020 [0.000, 0.050]"
    assert [thesis_num(v) for v in (-221.78, 0.04818, -1406, -256.9556)] == \
        ["-221.78", "0.04818", "-1406", "-256.9556"]


@pytest.mark.parametrize("sweep", ["kappa_tradeoff", "table7_2"])
def test_sweep_report_equals_summaries(sweeps, sweep):
    d = sweeps / sweep
    if sweep == "kappa_tradeoff":  # through the console script
        r = apf_report(str(d), cwd=sweeps)
        assert r.returncode == 0, r.stderr
        assert "κ sweep" in r.stdout
    else:
        report_main([str(d), "--quiet"])
    summ = _summaries(d)
    assert len(summ) == (3 if sweep == "kappa_tradeoff" else 6)
    ext = "parquet" if have_pyarrow() else "csv"  # the tidy tables (tests/test_loggers.py)
    assert (d / f"results.{ext}").is_file() and (d / f"episodes.{ext}").is_file()
    # table.csv: full precision, one row per job
    with open(d / "table.csv", newline="") as f:
        rows = {row["job"]: row for row in csv.DictReader(f)}
    assert set(rows) == set(summ)
    for job, s in summ.items():
        row = rows[job]
        assert float(row["kappa"]) == s["config"]["kappa"]
        assert float(row["tau"]) == s["config"]["tau"] and float(row["q"]) == s["config"]["q"]
        for name, m in s["metrics"].items():
            if m["mean"] is None:
                assert row[f"{name}.mean"] == ""
                continue
            assert float(row[f"{name}.mean"]) == m["mean"], name
            for k, v in zip(("ci_lo", "ci_hi"), m["ci95"]):
                assert (row[f"{name}.{k}"] == "") if v is None else float(row[f"{name}.{k}"]) == v
            assert int(row[f"{name}.n"]) == m["n"]
    # report.md: the generic table, 4 significant digits, mean ± half-width
    md = (d / "report.md").read_text()
    for row in _md_table(md, "job"):
        s = summ[row["job"]]
        for name in ("r_avg", "safmet", "goal_rate", "max_obstacle_speed_100"):
            m = s["metrics"][name]
            mean, half = _mean_half(row[name])
            assert _close(mean, m["mean"]), (name, row[name], m)
            if " ± " in row[name]:
                assert _close(half, (m["ci95"][1] - m["ci95"][0]) / 2), (name, row[name], m)
    figs = d / FIGDIR
    if sweep == "kappa_tradeoff":
        assert "κ sweep" in md
        for f in ("kappa_tradeoff.png", "kappa_metrics.png", "kappa_curves.png", "greedy_paths.png"):
            assert (figs / f).stat().st_size > 1000, f
        # the κ table of the report shows each κ's r_avg as its summary has it
        for row in _md_table(md, "κ"):
            s = next(v for v in summ.values() if v["config"]["kappa"] == float(row["κ"]))
            assert _close(_mean_half(row["r_avg"])[0], s["metrics"]["r_avg"]["mean"])
    else:
        assert "τ × q grid" in md
        for f in ("tau_q_r_avg.png", "tau_q_safmet.png"):
            assert (figs / f).stat().st_size > 1000, f
        grid = _md_table(md, "r_avg: τ \\ q")
        for row in grid:
            for q in ("0", "40"):
                s = next(v for v in summ.values() if v["config"]["tau"] == float(row["r_avg: τ \\ q"])
                         and v["config"]["q"] == float(q))
                assert _close(_mean_half(row[q])[0], s["metrics"]["r_avg"]["mean"])
        # 3b: every q column of a τ row is the same run, and the report says so
        assert "**every q column of every τ row is the same run**" in md
        assert md.count("**identical** over q") == 3
        for tau in (1.0, 30.0):
            a, b = [v for v in summ.values() if v["config"]["tau"] == tau]
            assert a["metrics"]["r_avg"]["per_seed"] == b["metrics"]["r_avg"]["per_seed"]


def test_level_report_and_thesis_comparison(sweeps):
    report_main([str(sweeps / "table7_1"), "--quiet"])
    md = (sweeps / "table7_1" / "report.md").read_text()
    rows = _md_table(md, "level")
    assert [row["level"] for row in rows] == ["1 (κ = 0)", "1 (κ = 15)", "4 (κ = 35)", "3b", "3c"]
    summ = _summaries(sweeps / "table7_1")
    by_level = {(s["config"]["level"]["name"], s["config"]["kappa"]): s for s in summ.values()}
    got = _mean_half(rows[0]["mean reward r_avg"])[0]
    assert _close(got, by_level[("1", 0.0)]["metrics"]["r_avg"]["mean"])
    assert (sweeps / "table7_1" / FIGDIR / "levels.png").exists()

    report_main(["--thesis", str(sweeps), "--quiet"])  # = python -m apfcli.report --thesis
    rep = (sweeps / "REPORT.md").read_text()
    thesis = load_thesis()
    # up front: setup 1's verdicts are partly true by construction, and where to look instead
    # provenance first: commit, seeds, settings and the maps as run, read from the runs
    prov = rep.index("## Provenance")
    assert prov < rep.index("## Claims") and "| table7_1 | 5 | 0, 1 (2 per job) | 40 |" in rep
    assert "setup 1" in rep[prov:rep.index("## Claims")] and "S.........." in rep
    assert re.search(r"\*\*\d+ hold: \d+ by test, \d+ by map construction, \d+ by the equations\*\*", rep)
    assert "A second way q could act: underflow." in rep and "Not computed" not in rep
    claims = json.loads((sweeps / "claims.json").read_text())
    assert claims["provenance"]["presets"]["table7_2"]["seeds"] == [0, 1]
    caveat = rep.index("**Caveat on the setup-1 verdicts:**")
    assert caveat < rep.index("## Claims")
    link = re.search(r"\[docs/robustness.md\]\(([^)]+)\)", rep[caveat:])
    assert link and (sweeps / link.group(1)).resolve() == ROOT / "docs" / "robustness.md"
    # Table 7.1: each row's thesis values from the yaml, next to the toolkit's
    t71 = {row["level"]: row for row in _md_table(rep, "level")}
    cols = thesis["table7_1"]["columns"]
    for trow in thesis["table7_1"]["rows"]:
        row = t71[trow["label"]]
        for m, head in cols.items():  # exactly as transcribed
            assert row[f"{head} — thesis"] == thesis_num(trow["values"][m]), (trow["label"], m)
        s = next(v for v in summ.values() if matches(_job(v), trow["match"]))
        cell = row[f"{cols['max_obstacle_speed_100']} — toolkit"].removesuffix(" ✓")
        assert _close(_mean_half(cell)[0], s["metrics"]["max_obstacle_speed_100"]["mean"])
    # Table 7.2: thesis / toolkit per cell, every thesis cell listed
    grid = {row["r_avg: τ \\ q"]: row for row in _md_table(rep, "r_avg: τ \\ q")}
    for ti, tau in enumerate(thesis["table7_2"]["tau"]):
        for qi, q in enumerate(thesis["table7_2"]["q"]):
            cell = grid[str(tau)][str(q)]
            assert cell.split(" / ")[0] == thesis_num(thesis["table7_2"]["r_avg"][ti][qi]), cell
            assert cell.endswith("not run") == (tau not in (1, 5, 30) or q not in (0, 40))
    assert "**every q column of every τ row is the same run**" in rep
    # every claim of the yaml has a verdict by a stated rule
    for c in thesis["claims"]:
        assert c["claim"] in rep
    verdicts = re.findall(r"— \*\*(holds|does not hold|unclear|not run)\*\*\.", rep)
    assert len(verdicts) == len(thesis["claims"])
    assert "not run" not in verdicts
    for f in ("table7_1.png", "table7_2_r_avg.png", "kappa_tradeoff.png", "setup3_paths.png"):
        assert (sweeps / "figures" / f).stat().st_size > 1000, f


def _job(summary: dict) -> Job:
    return Job(path=Path("."), summary=summary, overrides=[], flat=flatten(summary["config"]))


def test_thesis_tables_agree_between_paper_and_chapter():
    """Table 3 of the paper is Table 7.2 rounded: no cell differs beyond the rounding."""
    t = load_thesis()
    assert thesis_paper_agreement(t) == []
    assert len(t["table7_2"]["r_avg"]) == 5 and all(len(r) == 6 for r in t["table7_2"]["r_avg"])
    assert {c["id"] for c in t["claims"]} <= set(CLAIMS)


def test_thesis_results_ship_in_the_package():
    from importlib import resources

    assert resources.files("apfcli.report.thesis").joinpath("data.yaml").is_file()


@pytest.mark.parametrize("args, what", [
    (["{tmp}/nope"], "no such directory"),
    (["{tmp}/plain"], "not a run or multirun directory"),
    (["{tmp}"], "a directory of sweeps"),
    (["{tmp}/empty_sweep"], "no complete run summaries"),
    (["--bogus", "{tmp}"], "unrecognized arguments"),
    ([], "give at least one"),
    (["--thesis", "{tmp}"], "none of the preset sweeps"),
])
def test_bad_input_one_line_exit_2(tmp_path, capsys, args, what):
    (tmp_path / "empty_sweep" / "0" / ".hydra").mkdir(parents=True)
    (tmp_path / "empty_sweep" / "multirun.yaml").write_text("hydra: {}\n")
    (tmp_path / "plain").mkdir()
    with pytest.raises(SystemExit) as e:
        report_main([a.format(tmp=tmp_path) for a in args])
    assert e.value.code == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("apf-report: error:") and what in lines[0], err
    assert "Traceback" not in err


@pytest.mark.parametrize("what", ["shared folder", "empty folder", "file"])
def test_not_a_run_or_sweep_is_refused_and_nothing_written(sweeps, tmp_path, capsys, what):
    """A folder that merely holds old runs (a shared temporary folder), an empty folder or a
    file: one line, exit 2, nothing written there (nor in --out)."""
    import shutil

    shared = tmp_path / "shared"
    shared.mkdir()
    if what == "shared folder":  # two old sweep jobs copied in, a whole sweep further below
        for n, job in enumerate(("0", "1")):
            shutil.copytree(sweeps / "setup3" / job, shared / f"old_job_{n}")
        shutil.copytree(sweeps / "setup3", shared / "someone" / "sweep")
        (shared / "notes.txt").write_text("x")
        target = shared
    elif what == "empty folder":
        target = shared
    else:
        target = shared / "summary.json"
        target.write_text("{}")
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    for args in ([str(target)], [str(target), "--out", str(tmp_path / "out")],
                 ["--job-figures", str(target)]):
        with pytest.raises(SystemExit) as e:
            report_main(args)
        assert e.value.code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith(f"apf-report: error: {target}: "), err
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before


def test_bad_input_from_the_console_script(tmp_path):
    r = apf_report(str(tmp_path / "nope"), cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip().count("\n") == 0 and "no such directory" in r.stderr


def test_incomplete_job_is_skipped_with_a_warning(sweeps, tmp_path, capsys):
    import shutil

    d = tmp_path / "sweep"
    shutil.copytree(sweeps / "setup3", d)
    (d / "1" / "summary.json").unlink()  # as a job that was stopped leaves it
    (d / "1" / "interrupted.json").write_text(json.dumps({"complete": False, "reason": "SIGTERM"}))
    report_main([str(d), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "skipping incomplete job" in err and str(d / "1") in err
    jobs = sorted(p.name for p in d.iterdir() if p.is_dir() and p.name.isdigit())
    with open(tmp_path / "out" / "table.csv", newline="") as f:
        assert [row["job"] for row in csv.DictReader(f)] == [j for j in jobs if j != "1"]
