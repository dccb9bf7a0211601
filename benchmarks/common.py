"""What the benchmarks share: the machine's line, the Table 7.2 sweep, a checkout of another
commit to measure against, and the writer of a benchmark's console into its docs block.

bench.py, figures_bench.py and pool_bench.py import this module, never each other.
"""
from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# the Table 7.2 sweep (level 3b, tau x q, 4 seeds) that the sweep benchmarks time
SWEEP_GRID = ["level=3b", "tau=1,5,15,20,30", "q=0,1,20,40,60,100", "seeds=4"]


def apf_module(name: str):
    """apf's module `name` ("cli", "config", "training", ...) of whichever tree is on the path:
    apfcli.run.NAME since the run machinery became one sub-package, apfcli.NAME before
    (apfcli.run itself for "training"), so a benchmark measures any commit against this one."""
    import importlib

    try:
        return importlib.import_module(f"apfcli.run.{name}")
    except ModuleNotFoundError:
        return importlib.import_module("apfcli.run" if name == "training" else f"apfcli.{name}")


def train_config(*args, **kwargs):
    """One config trained (apfcli/run/training.py's train_config; `train` before #28)."""
    mod = apf_module("training")
    return (getattr(mod, "train_config", None) or mod.train)(*args, **kwargs)


def train_agents(*args, **kwargs):
    """The trainer's entry point (apfcli.learn.train_agents; `train` before #28)."""
    from apfcli import learn

    return (getattr(learn, "train_agents", None) or learn.train)(*args, **kwargs)


def machine_line() -> str:
    """CPUs, the CPU's model and the Python version: the line under every benchmark."""
    cpu = platform.processor() or "?"
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name:"):
                cpu = line.split(":", 1)[1].strip()
    except OSError:
        pass
    return f"{os.cpu_count()} CPUs, {cpu}; Python {platform.python_version()}"


def write_console_doc(page: str, block: str, script: str, argv, console) -> None:
    """What `console` recorded, as the generated block `block` of `page`, headed by the
    command that made it (script and its arguments), the time and the machine."""
    from apfcli.report.docblock import replace_block

    cmd = " ".join([script, *(argv if argv is not None else sys.argv[1:])])
    text = console.export_text(clear=False)
    replace_block(page, block, f"`{cmd}`, {time.strftime('%Y-%m-%d %H:%M')}, {machine_line()}:\n\n"
                               f"```\n{text.rstrip()}\n```")
    console.print(f"wrote the results into {page}")


def same_sweeps(a: Path, b: Path) -> bool:
    """Every job's summary.json (but for the run times and its digest, which covers them)
    and episodes.npz are the same."""
    import numpy as np

    for job in sorted(p.name for p in a.iterdir() if p.is_dir()):
        sa, sb = (json.loads((d / job / "summary.json").read_text()) for d in (a, b))
        for x in (sa, sb):
            for k in ("wall_time_s", "train_time_s", "summary_sha256"):
                x.pop(k, None)
        if sa != sb:
            return False
        with np.load(a / job / "episodes.npz") as ea, np.load(b / job / "episodes.npz") as eb:
            if sorted(ea.files) != sorted(eb.files) or any(
                    ea[k].tobytes() != eb[k].tobytes() for k in ea.files):
                return False
    return True


SCRIPTS = {  # each console script: where a tree keeps its main (the first that imports)
    "apf": ("apfcli.run.cli", "apfcli.cli"),
    "apf-report": ("apfcli.report.cli",),
    "apf-robustness": ("apfcli.robustness.cli",),
}
_SCRIPT = """#!{python}
import importlib, sys
for name in {modules!r}:
    try:
        main = importlib.import_module(name).main
        break
    except ModuleNotFoundError:
        if name == {last!r}:
            raise
sys.exit(main())
"""


def tree_bin(tree: Path) -> Path:
    """The bin directory whose python and apf scripts run `tree`'s apfcli: this venv's for
    this tree; for another, a venv made once in the tree (this venv's packages on its path,
    apfcli and hydra_plugins from the tree via PYTHONPATH) whose scripts import main from
    where that tree keeps it. A tree's commands start more commands (a reproduction's
    sweeps) from beside their own python, so these must be that tree's too."""
    if tree == ROOT:
        return Path(sys.executable).parent
    import site
    import sysconfig

    venv = tree / ".bench-venv"
    bin_dir = venv / "bin"
    if not (bin_dir / "python").exists():
        subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
        purelib = Path(sysconfig.get_path("purelib", vars={"base": str(venv), "platbase": str(venv)}))
        (purelib / "_apf_bench.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    for name, modules in SCRIPTS.items():
        body = _SCRIPT.format(python=bin_dir / "python", modules=modules, last=modules[-1])
        script = bin_dir / name
        if not script.exists() or script.read_text() != body:
            script.write_text(body)
            script.chmod(0o755)
    return bin_dir


def checkout_tree(rev: str) -> Path:
    """A worktree of commit `rev` (made once, in the system's temp directory), importable
    from source: its conf/ linked where the wheel puts it (apfcli/conf)."""
    import tempfile

    sha = subprocess.run(["git", "rev-parse", "--short", rev], capture_output=True, text=True,
                         cwd=ROOT, check=True).stdout.strip()
    tree = Path(tempfile.gettempdir()) / f"apf-bench-{sha}"
    if not tree.exists():
        subprocess.run(["git", "worktree", "add", "--detach", "-f", str(tree), sha], cwd=ROOT,
                       check=True, capture_output=True)
    link = tree / "apfcli" / "conf"
    if not link.exists():
        link.symlink_to(tree / "conf")
    return tree
