"""`make reproduce-thesis`: run every preset sweep, report each, then write REPORT.md."""
from __future__ import annotations

import importlib
import json
import os
import shutil
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path
from typing import Any, Sequence

from .jobs import ReportError, warn
from .render import write_text
from .sweep import report
from .thesis.context import PRESETS
from .thesis.report import thesis_report


def batched_launcher_available() -> bool:
    """Can Hydra use hydra/launcher=batched here?"""
    try:
        importlib.import_module("hydra_plugins.apf_batched_launcher")
        return True
    except Exception:  # noqa: BLE001 — any failure means: use the basic launcher
        return False


def apf_command() -> list[str]:
    """The `apf` executable beside this Python, or on PATH."""
    exe = Path(sys.executable).parent / "apf"
    if exe.exists():
        return [str(exe)]
    found = shutil.which("apf")
    if found:
        return [found]
    raise ReportError("the `apf` command is not installed (pip install -e .)")


def _clear_sweep(d: Path) -> None:
    if not d.exists():
        return
    if not (d / "multirun.yaml").exists() and any(d.iterdir()):
        raise ReportError(f"{d}: exists and is not a sweep directory; refusing to overwrite it")
    shutil.rmtree(d)


def _start(name: str, base: list[str], root: Path, logs: Path, overrides: Sequence[str],
           launcher: str):
    cmd = base + ["-m", f"+experiment={name}", f"hydra.sweep.dir={root / name}",
                  "progress=false", *overrides]
    if launcher == "batched":
        cmd.append("hydra/launcher=batched")
    log = open(logs / f"{name}.log", "w")
    log.write("$ " + " ".join(cmd) + "\n")
    log.flush()
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT), time.perf_counter(), log


def preset_jobs(name: str) -> int:
    """How many jobs the preset sweeps (the product of its sweeper's value lists)."""
    import yaml
    from importlib import resources

    try:
        text = resources.files("apfcli.conf").joinpath("experiment", f"{name}.yaml").read_text()
        params = (yaml.safe_load(text).get("hydra") or {}).get("sweeper", {}).get("params", {})
    except (OSError, ModuleNotFoundError, AttributeError, yaml.YAMLError):
        return 1
    n = 1
    for v in params.values():
        n *= len(str(v).split(","))
    return n


def _report_in_child(d: Path):
    """The sweep's report in a forked process, so that it overlaps the sweeps still running;
    None where fork is not available (it is then written after the sweeps)."""
    import multiprocessing as mp

    if "fork" not in mp.get_all_start_methods():
        return None
    proc = mp.get_context("fork").Process(target=_report_one, args=(d,), daemon=True)
    proc.start()
    return proc


def _report_one(d: Path) -> None:
    try:
        report([d], quiet=False)
    except ReportError as e:
        warn(str(e))


def reproduce(root: Path | str, *, overrides: Sequence[str] = (), parallel: int = 0,
              presets: Sequence[str] = PRESETS, console=None, launcher: str = "auto") -> Path:
    """Run every preset sweep into ROOT/<name> (`apf -m +experiment=NAME`, the batched
    launcher if installed), report each (ROOT/<name>/report.md) as soon as it is done,
    then ROOT/REPORT.md. `parallel` sweeps run at a time, the largest first; 0 = auto:
    min(2, CPUs) (measured on 2 CPUs with the basic launcher: 619 s one at a time, 412 s two
    at a time; with the batched one, one sweep's training leaves a CPU idle that the other's
    start, training or figures use)."""
    t0 = time.perf_counter()
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    logs = root / "logs"
    logs.mkdir(exist_ok=True)
    if launcher == "auto":
        launcher = "batched" if batched_launcher_available() else "basic"
    elif launcher == "batched" and not batched_launcher_available():
        raise ReportError("--launcher batched: hydra_plugins.apf_batched_launcher is not importable")
    if parallel <= 0:
        parallel = max(1, min(2, os.cpu_count() or 1))
    base = apf_command()
    say = console.print if console is not None else (lambda *a, **k: None)  # --quiet
    say(f"reproduce-thesis: {len(presets)} sweeps into {root}, {launcher} launcher, "
        f"{parallel} at a time" + (f", overrides {' '.join(overrides)}" if overrides else "")
        + f" (logs: {logs})")
    todo = sorted(presets, key=lambda p: -preset_jobs(p))  # the longest first
    for name in todo:
        _clear_sweep(root / name)
    running: dict[str, tuple[subprocess.Popen, float, Any]] = {}
    times: dict[str, float] = {}
    failed: list[str] = []
    reports: dict[str, Any] = {}
    try:
        while todo or running:
            while todo and len(running) < max(1, parallel):
                name = todo.pop(0)
                running[name] = _start(name, base, root, logs, overrides, launcher)
            time.sleep(0.2)
            for name, (proc, ts, log) in list(running.items()):
                if proc.poll() is None:
                    continue
                log.close()
                times[name] = time.perf_counter() - ts
                del running[name]
                if proc.returncode != 0:
                    failed.append(name)
                    say(f"  {name}: FAILED (exit {proc.returncode}) after {times[name]:.0f} s — "
                        f"see {logs / (name + '.log')}")
                else:
                    say(f"  {name}: {times[name]:.0f} s")
                    reports[name] = _report_in_child(root / name)
    finally:
        for proc, _, log in running.values():  # interrupted: stop the sweeps we started
            proc.terminate()
            proc.wait()
            log.close()
        for child in reports.values():
            if child is not None and child.is_alive() and (todo or running):
                child.terminate()
    for name in presets:
        if name in failed:
            continue
        child = reports.get(name)
        if child is None:
            _report_one(root / name)
            continue
        child.join()
        if child.exitcode != 0:
            warn(f"the report of {root / name} failed (exit {child.exitcode}); "
                 f"run apf-report {root / name}")
    timing = {"presets": times, "launcher": launcher, "parallel": parallel,
              "overrides": list(overrides), "cpus": os.cpu_count(),
              "finished": datetime.now().strftime("%Y-%m-%d %H:%M"),
              "total_s": time.perf_counter() - t0}
    write_text(root / "timing.json", json.dumps(timing, indent=2) + "\n")
    out = thesis_report(root, console=console, timing=timing)
    total = time.perf_counter() - t0
    say(f"reproduce-thesis: wrote {out}; wall time {total:.0f} s ({total / 60:.1f} min), "
        f"{launcher} launcher")
    if failed:
        raise RuntimeError(f"sweeps failed: {', '.join(failed)}")
    return out
