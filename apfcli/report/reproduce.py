"""`make reproduce-thesis`: run every preset sweep, report each, then write REPORT.md.

With the batched launcher (the default where it is installed) every preset's sweep runs as
its own `apf -m +experiment=NAME` — the same run directories, .hydra/ and multirun.yaml as
ever — but none trains alone: all of them start at once, each sends its agents to this
process (apfcli/run/feed.py: serve, the APF_POOL socket), which trains every agent of every
preset in one training pool (an agent several presets share, such as Table 7.1's κ = 15 and
the κ sweep's, once) and sends each sweep every job's results the moment they are done; the
sweeps write their jobs while the pool trains on, block by block (feed.shared_feed), so an
interrupt keeps them and `resume` trains only the rest. Each sweep's report follows its
sweep.

With `robustness_maps` = N the reproduction also measures the claims across N maps of each
setup's family (`apf-robustness family=F maps=N`, docs/robustness.md): those studies are
clients of the same pool, so the sweeps' agents and every study's fill one full-width batch
together (the sweeps alone cannot: their longest agents are 125 000 moves deep however wide
the pool is), and REPORT.md links them when they are done.
"""
from __future__ import annotations

import contextlib
import importlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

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


FAMILIES = ("setup1", "setup2", "setup3")  # conf/mapfamily/: one per setup of the thesis
STUDY = "robustness/"  # a study's name in the running table: robustness/<family>


def _clear_sweep(d: Path) -> None:
    if not d.exists():
        return
    if not (d / "multirun.yaml").exists() and any(d.iterdir()):
        raise ReportError(f"{d}: exists and is not a sweep directory; refusing to overwrite it")
    shutil.rmtree(d)


def _start(name: str, base: list[str], root: Path, logs: Path, overrides: Sequence[str],
           launcher: str, env: dict | None = None):
    cmd = base + ["-m", f"+experiment={name}", f"hydra.sweep.dir={root / name}",
                  "progress=false", *overrides]
    if launcher == "batched":
        cmd.append("hydra/launcher=batched")
    return _launch(cmd, logs / f"{name}.log", env)


def _start_study(family: str, root: Path, logs: Path, maps: int, sets: Sequence[str],
                 env: dict | None = None):
    """`apf-robustness family=F maps=N` into ROOT/robustness/F (resumable), fed by this
    process's pool when `env` points at it."""
    exe = Path(sys.executable).parent / "apf-robustness"
    cmd = [str(exe) if exe.exists() else "apf-robustness", f"family={family}", f"maps={maps}",
           "resume=true", "progress=false", f"out={root / 'robustness' / family}", *sets]
    return _launch(cmd, logs / f"robustness-{family}.log", env)


def _launch(cmd: list[str], log_path: Path, env: dict | None):
    """(process, start time, its open log) of cmd, its output into log_path; with `env`
    (fed by this process's pool) in its own session (a Ctrl-C here is passed on once, by
    the caller's finally) and SIGTERM when this process ends however it ends."""
    log = open(log_path, "w")
    log.write("$ " + " ".join(cmd) + "\n")
    log.flush()
    if env is None:
        return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT), time.perf_counter(), log
    from ..run.feed import die_with_parent

    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env={**os.environ, **env},
                            start_new_session=True,
                            preexec_fn=lambda: die_with_parent(signal.SIGTERM))
    return proc, time.perf_counter(), log


def link_studies(root: Path, families: Sequence[str]) -> None:
    """REPORT.md's robustness section from the studies under ROOT/robustness/ (in a child
    process: the robustness package reads the report's claims, not the other way round)."""
    dirs = [str(root / "robustness" / f) for f in families
            if (root / "robustness" / f / "study.json").exists()]
    if not dirs:
        return
    p = subprocess.run([sys.executable, "-m", "apfcli.robustness.link", "--report",
                        str(root / "REPORT.md"), *dirs], capture_output=True, text=True)
    if p.returncode != 0:
        raise ReportError(f"linking the robustness studies into {root / 'REPORT.md'} failed: "
                          + (p.stderr.strip().splitlines() or ["(no message)"])[-1])


def preset_jobs(name: str) -> int:
    """How many jobs the preset sweeps (the product of its sweeper's value lists)."""
    from importlib import resources

    import yaml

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
    proc = mp.get_context("fork").Process(target=_report_niced, args=(d,), daemon=True)
    proc.start()
    return proc


def _report_niced(d: Path) -> None:
    """_report_one below the pool, which may still be training the other sweeps."""
    with contextlib.suppress(OSError):
        os.nice(10)
    _report_one(d)


def _report_one(d: Path) -> None:
    try:
        report([d], quiet=False)
    except ReportError as e:
        warn(str(e))


def reproduce(root: Path | str, *, overrides: Sequence[str] = (), parallel: int = 0,
              presets: Sequence[str] = PRESETS, console=None, launcher: str = "auto",
              robustness_maps: int = 0, robustness_set: Sequence[str] = (),
              families: Sequence[str] = FAMILIES, resume: bool = False) -> Path:
    """Run every preset sweep into ROOT/<name> (`apf -m +experiment=NAME`, the batched
    launcher if installed), report each (ROOT/<name>/report.md), then ROOT/REPORT.md; with
    robustness_maps = N > 0 also each family's study on N maps into ROOT/robustness/<family>
    (`robustness_set`: extra apf-robustness arguments), linked from REPORT.md. With
    `resume` the sweep directories are kept and each sweep runs with resume=true: an
    interrupted reproduction trains only the jobs it had not finished (the studies always
    resume).

    With the batched launcher all sweeps start at once and every agent of every preset
    trains in one pool of this process, in `parallel` pool processes (0 = one per CPU);
    each job is written by its sweep as soon as its seeds are trained. With the basic
    launcher `parallel` sweeps run at a time, the largest first (0: min(2, CPUs))."""
    t0 = time.perf_counter()
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    logs = root / "logs"
    logs.mkdir(exist_ok=True)
    if launcher == "auto":
        launcher = "batched" if batched_launcher_available() else "basic"
    elif launcher == "batched" and not batched_launcher_available():
        raise ReportError("--launcher batched: hydra_plugins.apf_batched_launcher is not importable")
    pooled = launcher == "batched"
    if parallel <= 0:
        parallel = (os.cpu_count() or 1) if pooled else max(1, min(2, os.cpu_count() or 1))
    base = apf_command()
    say = console.print if console is not None else (lambda *a, **k: None)  # --quiet
    how = (f"one training pool in {parallel} process(es)" if pooled
           else f"{launcher} launcher, {parallel} at a time")
    say(f"reproduce-thesis: {len(presets)} sweeps into {root}, {how}"
        + (f", overrides {' '.join(overrides)}" if overrides else "") + f" (logs: {logs})")
    todo = sorted(presets, key=lambda p: -preset_jobs(p))  # the longest first
    for name in todo:
        if not resume:
            _clear_sweep(root / name)
        elif (root / name).exists() and not (root / name / "multirun.yaml").exists():
            raise ReportError(f"{root / name}: exists and is not a sweep directory; "
                              "refusing to resume into it")
    sweep_sets = [*overrides, "resume=true"] if resume else list(overrides)
    times: dict[str, float] = {}
    failed: list[str] = []
    reports: dict[str, Any] = {}
    pool: dict[str, Any] = {}
    studies = ({f: (robustness_maps, list(robustness_set)) for f in families}
               if robustness_maps > 0 else {})
    if studies:
        say(f"reproduce-thesis: and the claims on {robustness_maps} maps of each of "
            f"{', '.join(studies)} into {root / 'robustness'}")
    if pooled:
        _run_pooled(todo, base, root, logs, sweep_sets, launcher, parallel, say, times, failed,
                    reports, pool, console, studies)
    else:
        _run_one_by_one(todo, base, root, logs, sweep_sets, launcher, parallel, say, times,
                        failed, reports, pool, console)
        for f, (maps, sets) in studies.items():  # each a pool of its own, one after another
            running = {STUDY + f: _start_study(f, root, logs, maps, sets)}
            while running:
                time.sleep(0.2)
                _reap(running, root, say, times, failed, reports, logs)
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
              "overrides": list(overrides), "resumed": resume, "cpus": os.cpu_count(),
              "finished": datetime.now().strftime("%Y-%m-%d %H:%M"),
              "total_s": time.perf_counter() - t0}
    if pool:
        timing["pool"] = pool
    write_text(root / "timing.json", json.dumps(timing, indent=2) + "\n")
    out = thesis_report(root, console=console, timing=timing)
    if studies:
        link_studies(root, [f for f in studies if STUDY + f not in failed])
    total = time.perf_counter() - t0
    say(f"reproduce-thesis: wrote {out}; wall time {total:.0f} s ({total / 60:.1f} min), "
        f"{launcher} launcher")
    if failed:
        raise RuntimeError(f"sweeps or studies failed: {', '.join(failed)}")
    return out


def _ended(name: str, proc, ts: float, log, root: Path, say, times, failed, reports,
           logs: Path, report: bool = True) -> None:
    log.close()
    times[name] = time.perf_counter() - ts
    if proc.returncode != 0:
        failed.append(name)
        say(f"  {name}: FAILED (exit {proc.returncode}) after {times[name]:.0f} s — "
            f"see {logs / (name + '.log')}")
    else:
        say(f"  {name}: {times[name]:.0f} s")
        if report:
            reports[name] = _report_in_child(root / name)


def _reap(running: dict, root, say, times, failed, reports, logs) -> None:
    """Every sweep of `running` that has ended: out of it, through _ended."""
    for name, (proc, ts, log) in list(running.items()):
        if proc.poll() is None:
            continue
        del running[name]
        _ended(name, proc, ts, log, root, say, times, failed, reports, logs,
               report=not name.startswith(STUDY))


def _run_one_by_one(todo, base, root, logs, overrides, launcher, parallel, say, times, failed,
                    reports, pool, console) -> None:
    """`parallel` sweeps at a time, each training alone; each report as its sweep ends."""
    todo = list(todo)
    running: dict[str, tuple[subprocess.Popen, float, Any]] = {}
    try:
        while todo or running:
            while todo and len(running) < max(1, parallel):
                name = todo.pop(0)
                running[name] = _start(name, base, root, logs, overrides, launcher)
            time.sleep(0.2)
            _reap(running, root, say, times, failed, reports, logs)
    finally:
        for proc, _, log in running.values():  # interrupted: stop the sweeps we started
            proc.terminate()
            proc.wait()
            log.close()
        for child in reports.values():
            if child is not None and child.is_alive() and (todo or running):
                child.terminate()


def _run_pooled(todo, base, root, logs, overrides, launcher, parallel, say, times, failed,
                reports, pool, console, studies: dict | None = None) -> None:
    """Every sweep (and study) at once, all their agents in one pool here
    (apfcli.run.feed.serve); each sweep's report once the pool is done and the sweep has
    written its jobs."""
    from ..run.feed import listen, rate_line, serve
    from ..run.ui.console import progress

    sock_dir = Path(tempfile.mkdtemp(prefix="apf-pool-"))
    listener = listen(str(sock_dir / "pool.sock"))
    running: dict[str, tuple[subprocess.Popen, float, Any]] = {}
    try:
        for name in todo:
            running[name] = _start(name, base, root, logs, overrides, launcher, env=listener.env)
        for f, (maps, sets) in (studies or {}).items():
            running[STUDY + f] = _start_study(f, root, logs, maps, sets, env=listener.env)
        procs = [p for p, _, _ in running.values()]
        trained = {"jobs": 0}
        with progress(console if console is not None else _stderr(),
                      enabled=console is not None) as bar:
            what = f"{len(todo)} sweeps" + (f" and {len(studies)} studies" if studies else "")
            line = bar.add_task(f"reproduce-thesis: pool of {what}", total=None,
                                unit="agent-moves")

            def moved(done: float, expected: float) -> None:
                bar.update(line, completed=done, total=max(done, expected, 1.0),
                           description=f"reproduce-thesis: pool of {what} · "
                                       f"{trained['jobs']} jobs and maps trained")

            def job_done(sweep: str, job: Any) -> None:
                trained["jobs"] += 1
            pool.update(serve(listener, procs, workers=parallel, progress=moved,
                              on_unit=job_done, should_stop=None))
        pool["jobs"] = trained["jobs"]
        if pool.get("moves") and pool.get("seconds"):
            pool["ns_per_agent_move"] = pool["seconds"] / pool["moves"] * 1e9
        line = (f"{pool.get('agents', 0)} agents of {pool.get('units', 0)} jobs and maps, "
                + rate_line(pool.get("moves", 0), pool.get("seconds", 0.0),
                           pool.get("pool_processes", 1))
                + (f"; the pool failed: {pool['error']}" if "error" in pool else ""))
        if console is not None:
            say(f"  {line}")
        else:  # --quiet: the pool's figure still, one line
            print(f"reproduce-thesis: {line}", file=sys.stderr)
        while running:
            time.sleep(0.2)
            _reap(running, root, say, times, failed, reports, logs)
    finally:
        listener.close()
        for proc, _, _ in running.values():  # interrupted: each sweep keeps its finished
            with contextlib.suppress(OSError):  # jobs and notes the others
                proc.send_signal(signal.SIGTERM)
        for proc, _, log in running.values():
            proc.wait()
            log.close()
        for child in reports.values():
            if child is not None and child.is_alive() and running:
                child.terminate()
        shutil.rmtree(sock_dir, ignore_errors=True)


def _stderr():
    from ..run.ui.console import make

    return make(stderr=True)
