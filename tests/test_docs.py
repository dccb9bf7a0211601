"""The documentation is true: every command in README.md and docs/*.md runs, shrunk.

Each fenced `bash` and `console` block is split into its commands (a `\\` continues a line,
`  # …` is a comment); every command is either run here or listed in EXCLUDED with the
reason it cannot be (it runs for minutes, needs a cluster, a server or the network, or is
the test suite itself). The commands of one page run in order in a scratch directory of
its own (a later command reads what an earlier one wrote, as a reader's would; one test per
page, so the pages run in parallel), with APF_SHRINK set:
apf appends its overrides (few episodes, no run figures) to every command that trains
(apfcli/run/cli.py: shrink; docs/contributing.md). A command must succeed, and where the page
says what it prints or writes, that is checked: a `console` block's `$ command` lines are
followed by exactly what apf prints, and CLAIMS checks the rest (report.md written, the
config printed, ...). Python blocks that stand alone run as they are.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BIN = Path(sys.executable).parent
# a run of 10 episodes, 3 seeds (so intervals exist: docs/model.md), an evaluation every 5, no figures
SHRINK = "episodes=10 seeds=3 eval_every=5 plots=false"
# and for a command whose sweeper has its own size (Optuna's trials)
SHRINK_MORE = {r"apf -m \+experiment=tune_level": "hydra.sweeper.n_trials=3"}
# the files the pages' commands name
FILES = {
    "my_map.txt": "S....\n.#...\n....G\n",
    "bad_map.txt": "S....\n...\n....G\n",
}

# command (a regex matched at its start) -> why it does not run here
EXCLUDED = {
    r"make (run|test|test-portable|lint|wheel-check|bench|reproduce-thesis|robustness|docs-)":
        "a make target: the suite itself, a full-size run, or minutes of work (CI runs them)",
    r"sudo |make (slurm-up|test-slurm|slurm-down)|sinfo|squeue|sacct":
        "needs root and a Slurm cluster",
    r"apf -m hydra/launcher=apf_slurm": "needs a Slurm cluster (tests/test_slurm.py)",
    r"pip install": "installs packages (the venv has them)",
    r"mlflow ui|tensorboard --logdir": "starts a server that runs until stopped",
    r"apf -sc install=fish": "needs fish",
    r"\.venv/bin/python -m pytest": "the slow tests: minutes",
    r"\.venv/bin/python benchmarks/": "benchmarks: minutes of timing",
    r"apf-robustness": "a study of many maps (tests/test_robustness*.py run small ones)",
    r"apf -m (.* )?\+experiment=(beyond|escape|table7_2)\b": "a preset of 30-72 jobs: "
        "tests/test_beyond.py, test_escape.py and test_report.py run them small",
    r"apf -m \+experiment=tune_level\d hydra\.sweeper\.n_trials=200": "200 trials",
    r"apf -m \+experiment=tune_level3": "40 trials like tune_level1, which runs",
    r"apf -m \+experiment=tune_level1 (hydra/launcher=joblib|hydra\.sweeper\.storage=)":
        "tune_level1 again (seconds of Optuna per trial): it runs above, and so does the "
        "joblib launcher (integrations.md's κ sweep)",
    r"make docs-escape|python -m apfcli\.report\.sections\.beyond|apf-report outputs/(beyond|escape)":
        "reads a preset's sweep that is not run here (above)",
    r"apf-report RUN_A|apf-report --job-figures outputs/multirun/<date>": "placeholders",
    r"apf-report --thesis": "reads make reproduce-thesis' outputs",
}

def _tracking_counts(p, cwd: Path) -> bool:
    """tracking.md's generated line counts the parameters and step metrics of each MLflow
    run: the sweep just logged has as many (they depend on the config's keys and the
    seeds, not on the episodes)."""
    page = (ROOT / "docs" / "tracking.md").read_text()
    want = re.search(r"each with (\d+) parameters and (\d+) step metrics", page)
    # tools/ is the repository's, not the wheel's: found from the root
    got = subprocess.run([sys.executable, "-m", "tools.tracking_page", "outputs/kappa"],
                         cwd=cwd, env={**env(), "PYTHONPATH": str(ROOT)}, capture_output=True,
                         text=True, timeout=120)
    have = re.search(r"each with (\d+) parameters and (\d+) step metrics", got.stdout)
    assert want and have, got.stderr[-500:]
    return want.groups() == have.groups() or print("tracking.md:", want.groups(), "now",
                                                   have.groups())


# what the prose says a command prints or writes: regex -> check(proc, cwd)
CLAIMS = {
    r"apf -m level=1 kappa=0,10,20 seeds=3 logger=mlflow hydra\.sweep\.dir=outputs/kappa$":
        _tracking_counts,
    r"apf --cfg job": lambda p, cwd: re.search(r"^kappa: 15\.0$", p.stdout, re.M)
    and "setup:" in p.stdout,
    r"apf --help": lambda p, cwd: "apf-report" in p.stdout and "kappa" in p.stdout,
    r"apf-report outputs/thesis/kappa_tradeoff": lambda p, cwd:
        (cwd / "outputs/thesis/kappa_tradeoff/report.md").is_file(),
    r"apf-report outputs/kappa$": lambda p, cwd: all(
        (cwd / "outputs/kappa" / f).is_file()
        for f in ("report.md", "table.csv", "results.parquet", "episodes.parquet")),
    r"apf setup=3 kappa=12 escape=water": lambda p, cwd: "detections_per_episode" in p.stdout,
    r"python -m apfcli\.report\.pareto": lambda p, cwd: (cwd / "pareto.png").stat().st_size > 0,
    r"APF_SHRINK=": lambda p, cwd: "apf: APF_SHRINK adds episodes=10" in p.stderr,
}


def _damage_job_3(cwd: Path) -> None:
    """troubleshooting.md's apf-report example: job 3's episodes.npz changed after its run."""
    f = cwd / "outputs/multirun/kappa/3/episodes.npz"
    data = bytearray(f.read_bytes())
    data[-30] ^= 1  # the same size, another SHA-256
    f.write_bytes(bytes(data))


# what the prose says happened before a command: regex -> prepare(cwd)
PREPARE = {r"apf-report outputs/multirun/kappa$": _damage_job_3}


@dataclass
class Command:
    page: str
    line: int
    text: str
    expected: list[str] | None = None  # a console block's output lines


def blocks(page: Path) -> list[tuple[int, str, str]]:
    """(line, language, text) of every fenced block."""
    text = page.read_text()
    return [(text[:m.start()].count("\n") + 2, m.group(1), m.group(2))
            for m in re.finditer(r"^```(\w*)\n(.*?)^```", text, re.M | re.S)]


def _strip_comment(line: str) -> str:
    return re.split(r"\s#|^#", line, maxsplit=1)[0].rstrip()


def commands(page: Path) -> list[Command]:
    """The page's commands, in order."""
    out = []
    name = str(page.relative_to(ROOT))
    for start, lang, text in blocks(page):
        lines = text.splitlines()
        if lang == "bash":
            pending, first = "", 0
            for i, ln in enumerate(lines):
                code = _strip_comment(ln)
                if not code.strip():
                    continue
                if not pending:
                    first = start + i
                if code.endswith("\\"):
                    pending += code[:-1].strip() + " "
                    continue
                for part in (pending + code.strip()).split("; "):
                    out.append(Command(name, first, part.strip()))
                pending = ""
        elif lang == "console":
            for i, ln in enumerate(lines):
                if ln.startswith("$ "):
                    out.append(Command(name, start + i, ln[2:].strip(), []))
                elif out and out[-1].expected is not None and out[-1].page == name \
                        and out[-1].line >= start:
                    out[-1].expected.append(ln)
    return out


def excluded(cmd: str) -> str | None:
    return next((why for pattern, why in EXCLUDED.items() if re.match(pattern, cmd)), None)


def env() -> dict[str, str]:
    e = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR", "NO_COLOR",
                                                          "FORCE_COLOR", "APF_NO_PREFLIGHT")}
    return {**e, "APF_SHRINK": SHRINK, "COLUMNS": "100", "PATH": f"{BIN}{os.pathsep}{e['PATH']}"}


def run(cmd: Command, cwd: Path) -> subprocess.CompletedProcess:
    """The command in bash; shrunk unless its output is on the page (a console block's
    commands are refused at once: the overrides appended would change what is refused)."""
    e = env()
    if cmd.expected is not None:
        del e["APF_SHRINK"]
    else:
        e["APF_SHRINK"] += "".join(f" {more}" for pattern, more in SHRINK_MORE.items()
                                   if re.match(pattern, cmd.text))
    return subprocess.run(["bash", "-c", cmd.text], cwd=cwd, env=e, capture_output=True,
                          text=True, timeout=300)


def _shown(p: subprocess.CompletedProcess) -> list[str]:
    """What a console shows of a command, without APF_SHRINK's note."""
    return [ln for ln in (p.stdout + p.stderr).splitlines()
            if not ln.startswith("apf: APF_SHRINK adds")]


# pages whose Python blocks are sketches of code to add, not to run
PYTHON_SKETCHES = {"docs/contributing.md": "sketches of a level, a section, a logger, a figure"}


def python_script(page: Path) -> str:
    """A page's Python blocks as one script, in order (a later block uses what an earlier
    one made); a line followed by `# SomeError: message` must raise just that."""
    out = []
    for _, lang, text in blocks(page):
        if lang != "python":
            continue
        lines = text.splitlines()
        for i, ln in enumerate(lines):
            m = re.match(r"# (\w+Error): (.*)$", lines[i + 1]) if i + 1 < len(lines) else None
            if m:
                out.append(f"_expect(lambda: {ln.split('  #')[0].strip()}, {m.group(1)}, "
                           f"{m.group(2)!r})")
            elif not re.match(r"# \w+Error: ", ln):
                out.append(ln)
    if not out:
        return ""
    return EXPECT + "\n".join(out) + "\n"


EXPECT = """\
def _expect(call, kind, message):
    try:
        call()
    except kind as e:
        assert str(e) == message, (str(e), message)
    else:
        raise AssertionError(f"no {kind.__name__}: {message}")
"""

ALL = [c for page in PAGES for c in commands(page)]


def _run_python(page: str, scripts: dict[str, str], cwd: Path) -> list[str]:
    if not scripts.get(page) or page in PYTHON_SKETCHES:
        return []
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", scripts[page]], cwd=cwd, env=env(),
                       capture_output=True, text=True, timeout=300)
    print(f"{time.perf_counter() - t0:6.2f} s  {page}'s Python blocks")
    return [] if p.returncode == 0 else [f"{page}: its Python blocks fail:\n{p.stderr[-1500:]}"]


def test_the_pages_have_commands():
    assert len(ALL) > 60 and any(c.expected for c in ALL)
    assert commands(ROOT / "docs" / "integrations.md")[-1].expected  # console output read


def test_every_exclusion_is_used():
    unused = [p for p in EXCLUDED if not any(re.match(p, c.text) for c in ALL)]
    assert unused == []


# a page's commands run in order in its own scratch directory, one test per page: the pages
# are independent, so pytest-xdist spreads them over its workers (tests/conftest.py groups
# them by page and starts them first, as the longest tests of the suite), the pages with the
# most sweeps first
def _sweeps(page: Path) -> int:
    return sum(1 for c in commands(page) if not excluded(c.text) and " -m " in f" {c.text}")


RUN_PAGES = [str(p.relative_to(ROOT)) for p in sorted(PAGES, key=_sweeps, reverse=True)
             if any(not excluded(c.text) for c in commands(p)) or python_script(p)]


@pytest.mark.parametrize("page", RUN_PAGES)
def test_the_commands_do_what_the_pages_say(page, tmp_path):
    """The page's commands in order, in one scratch directory; a command the same as one
    run already on the page is not run again; then the page's Python blocks."""
    import resource

    from error_examples import FILES as ERROR_FILES

    def children_cpu() -> float:
        cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
        return cpu.ru_utime + cpu.ru_stime

    cpu0 = children_cpu()
    for name, text in {**ERROR_FILES, **FILES}.items():
        (tmp_path / name).write_text(text)
    failures, ran = [], set()
    for cmd in (c for c in ALL if c.page == page):
        if excluded(cmd.text) or (cmd.text in ran and cmd.expected is None):
            continue
        ran.add(cmd.text)
        for pattern, prepare in PREPARE.items():
            if re.match(pattern, cmd.text):
                prepare(tmp_path)
        t0 = time.perf_counter()
        p = run(cmd, tmp_path)
        print(f"{time.perf_counter() - t0:6.2f} s  {cmd.text}")
        where = f"{cmd.page}:{cmd.line}: {cmd.text}"
        if cmd.expected:
            if _shown(p) != cmd.expected:
                failures.append(f"{where}\n  prints {_shown(p)}\n  page says {cmd.expected}")
            continue
        if p.returncode != 0:
            failures.append(f"{where}\n  exit {p.returncode}: {p.stderr.strip()[-600:]}")
            continue
        for pattern, check in CLAIMS.items():
            if re.match(pattern, cmd.text) and not check(p, tmp_path):
                failures.append(f"{where}\n  does not do what the page says: {p.stdout[-400:]}")
    failures += _run_python(page, {page: python_script(ROOT / page)}, tmp_path)
    print(f"{page}'s commands: {children_cpu() - cpu0:.1f} CPU s")
    assert not failures, "\n\n".join(failures)


def test_what_the_pages_say_of_the_packaging_is_pyproject():
    """The `dev` extra's description (README, integrations.md) and ruff's line length
    (contributing.md) are pyproject.toml's."""
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    extras = project["project"]["optional-dependencies"]
    in_dev = {m for d in extras["dev"] for m in re.findall(r"apf\[([\w,]+)\]", d) for m in
              m.split(",")}
    left_out = sorted(set(extras) - in_dev - {"dev"} - {k for k, v in extras.items() if not v})
    said = f"except `{left_out[0]}` and `{left_out[1]}`" if len(left_out) == 2 else None
    assert said and said in (ROOT / "README.md").read_text()
    assert said in " ".join((ROOT / "docs" / "integrations.md").read_text().split())
    length = project["tool"]["ruff"]["line-length"]
    assert f"line length {length})" in (ROOT / "docs" / "contributing.md").read_text()
