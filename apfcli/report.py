"""`apf-report`: the tables and figures of a sweep, and the comparison with the thesis.

    apf-report outputs/multirun/2025-01-01/12-00-00      # a multirun directory
    apf-report RUN_A RUN_B SWEEP_C --out cmp/            # run dirs and/or several sweeps
    python -m apfcli.report --thesis outputs/thesis      # REPORT.md from the preset sweeps
    python -m apfcli.report --reproduce outputs/thesis   # run every preset, report, REPORT.md

A sweep report reads every job's `summary.json` (skipping incomplete jobs with a warning),
finds what was swept from the jobs' resolved configs, and recognises the thesis' analyses:

- a level comparison (Table 7.1) when `level` varies;
- a κ sweep (Fig. 7.8: r_avg against 1/safmet) when κ varies over level-1 jobs;
- a τ × q grid (Table 7.2, Figs. 7.11-7.12) when both τ and q vary, with the check that
  levels 3a/3b give identical runs in every q column (SPEC §6: q·P(s) cancels);
- and, always, a table of every swept key against every run metric (`table.csv`).

It writes `report.md`, `table.csv` and `report_figures/*.png` into OUT (default: the first
DIR). Every number is a mean over seeds with its 95% Student-t interval ("m ± h": the
interval is [m − h, m + h]). Bad input ends with one line on stderr and exit status 2.

The thesis' own numbers and claims live in `apfcli/thesis_results.yaml`; `--thesis ROOT`
compares the preset sweeps under ROOT (`conf/experiment/*.yaml`) with them and writes
ROOT/REPORT.md and ROOT/figures/. `--reproduce ROOT` first runs the presets (`apf -m
+experiment=NAME`, with `hydra/launcher=batched` when that launcher is installed).
"""
from __future__ import annotations

import argparse
import csv
import importlib
import io
import json
import math
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from datetime import datetime
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Iterable, Optional, Sequence

import numpy as np

from .metrics import BLOCK, RUN_METRICS, aggregate, block_means
from .rundir import EPISODES, SUMMARY, atomic_write_bytes, read_summary

PROG = "apf-report"
FIGDIR = "report_figures"
GROUPS = ("setup", "level", "potential", "reward", "epsilon")
KEY_ORDER = ("setup", "level", "kappa", "tau", "q")
LEVEL_ORDER = ("1", "4", "2", "3a", "3b", "3c", "3s", "shield", "pbrs")
TABLE71_METRICS = ("max_obstacle_speed_100", "max_obstacle_hits_100", "max_wall_speed_100",
                   "max_wall_hits_100", "r_avg")
KAPPA_METRICS = ("r_avg", "safmet", "goal_rate", "goal_rate_last500", "greedy_reaches_goal",
                 "interventions_per_episode", "obstacle_hits_per_episode")
CONSOLE_METRICS = ("r_avg", "safmet", "goal_rate", "goal_rate_last500",
                   "obstacle_hits_per_episode", "max_obstacle_speed_100", "greedy_reaches_goal")
PRESETS = ("table7_1", "table7_2", "kappa_tradeoff", "setup2", "setup3")
DPI = 110
CI_NOTE = ("Every number is the mean over seeds with its 95% Student-t interval of the mean: "
           "`m ± h` is the interval [m − h, m + h]; `(n=1)` marks a single seed (no interval).")


class ReportError(Exception):
    """Bad input: one line for stderr."""


def warn(msg: str) -> None:
    print(f"{PROG}: warning: {msg}", file=sys.stderr, flush=True)


# =========================================================================== loading

@dataclass
class Job:
    """One complete run directory (one Hydra job)."""
    path: Path
    summary: dict[str, Any]
    overrides: list[str]
    flat: dict[str, Any]
    name: str = ""
    _episodes: Any = field(default=None, repr=False)

    def get(self, key: str) -> Any:
        """A config value by report key: `setup`/`level` are the group choices."""
        if key in GROUPS:
            return self.flat.get(f"{key}.name")
        return self.flat.get(key)

    def metric(self, name: str) -> dict[str, Any]:
        m = self.summary.get("metrics", {}).get(name)
        if m is None:
            return {"mean": None, "ci95": [None, None], "per_seed": [], "n": 0}
        return m

    @property
    def seeds(self) -> list[int]:
        return list(self.summary.get("seeds", []))

    def episodes(self) -> Optional[dict[str, np.ndarray]]:
        """episodes.npz as a dict of arrays (seeds, episodes), or None if unreadable."""
        if self._episodes is None:
            try:
                with np.load(self.path / EPISODES) as z:
                    self._episodes = {k: z[k] for k in z.files}
            except (OSError, ValueError, KeyError):
                self._episodes = {}
        return self._episodes or None


def flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(flatten(v, f"{prefix}{k}."))
        return out
    key = prefix[:-1]
    if isinstance(d, list):
        return {key: json.dumps(d, sort_keys=True)}
    return {key: d}


def _numeric_name(p: Path) -> tuple:
    return (0, int(p.name), "") if p.name.isdigit() else (1, 0, p.name)


def _looks_like_job(p: Path) -> bool:
    return (p / SUMMARY).exists() or (p / ".hydra").is_dir()


def job_dirs(d: Path) -> list[Path]:
    """The run directories of DIR: itself if it is one, else its job subdirectories."""
    if not d.exists():
        raise ReportError(f"{d}: no such directory")
    if not d.is_dir():
        raise ReportError(f"{d}: not a directory (give a run or multirun directory)")
    if (d / SUMMARY).exists():
        return [d]
    subs = sorted((p for p in d.iterdir() if p.is_dir() and _looks_like_job(p)), key=_numeric_name)
    if subs or (d / "multirun.yaml").exists():
        return subs
    if (d / ".hydra").is_dir():
        return [d]  # a run that has not written its summary (yet)
    if any((p / "multirun.yaml").exists() for p in d.iterdir() if p.is_dir()):
        raise ReportError(f"{d}: a directory of sweeps, not one; give the sweeps as DIRs (or "
                          "--thesis for the thesis presets' root)")
    raise ReportError(f"{d}: not a run or multirun directory (no summary.json, .hydra/ or "
                      "multirun.yaml)")


def _overrides(p: Path) -> list[str]:
    f = p / ".hydra" / "overrides.yaml"
    if not f.exists():
        return []
    try:
        import yaml

        v = yaml.safe_load(f.read_text())
        return [str(x) for x in v] if isinstance(v, list) else []
    except Exception:  # noqa: BLE001 — overrides are informative only
        return []


def load_jobs(dirs: Sequence[Path | str], *, quiet: bool = False) -> list[Job]:
    """Every complete job under `dirs`; incomplete ones are skipped with a warning (none
    complete at all is a ReportError, without the warnings)."""
    if not dirs:
        raise ReportError("no directory given")
    jobs: list[Job] = []
    warnings: list[str] = []
    seen: set[Path] = set()
    for d in map(Path, dirs):
        subs = job_dirs(d)
        if not subs:
            warnings.append(f"{d}: multirun directory without jobs")
        for p in subs:
            rp = p.resolve()
            if rp in seen:
                continue
            seen.add(rp)
            s = read_summary(p)
            if s is None:
                warnings.append(f"skipping incomplete job {p} (no complete summary.json)")
                continue
            if not isinstance(s.get("config"), dict) or not isinstance(s.get("metrics"), dict):
                warnings.append(f"skipping job {p}: summary.json has no config or metrics")
                continue
            jobs.append(Job(path=p, summary=s, overrides=_overrides(p),
                            flat=flatten(s["config"])))
    if not jobs:
        n = sum(w.startswith("skipping") for w in warnings)
        raise ReportError(f"no complete run summaries in {', '.join(map(str, dirs))}"
                          + (f" ({n} incomplete job(s))" if n else ""))
    if not quiet:
        for w in warnings:
            warn(w)
    names = [j.path.name for j in jobs]
    for j in jobs:  # short unique names: the job number, or parent/number across sweeps
        j.name = j.path.name if names.count(j.path.name) == 1 else f"{j.path.parent.name}/{j.path.name}"
    return jobs


# =========================================================================== what was swept

def swept_keys(jobs: Sequence[Job]) -> list[str]:
    """Config keys whose value differs between jobs; a group whose choice differs is one key."""
    keys = set().union(*(j.flat for j in jobs))
    varying = {k for k in keys if len({_hashable(j.flat.get(k)) for j in jobs}) > 1}
    varying.discard("progress")
    for g in GROUPS:
        if f"{g}.name" in varying:
            varying = {k for k in varying if not k.startswith(f"{g}.")} | {g}
    return sorted(varying, key=lambda k: (KEY_ORDER.index(k) if k in KEY_ORDER else 99, k))


def _hashable(v: Any) -> Any:
    return json.dumps(v, sort_keys=True) if isinstance(v, (dict, list)) else v


def group_by(jobs: Sequence[Job], keys: Sequence[str]) -> list[tuple[dict[str, Any], list[Job]]]:
    out: dict[tuple, list[Job]] = {}
    for j in jobs:
        out.setdefault(tuple(_hashable(j.get(k)) for k in keys), []).append(j)
    return [(dict(zip(keys, k)), v) for k, v in out.items()]


def _sortval(v: Any) -> tuple:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return (0, float(v), "")
    return (1, 0.0, str(v))


def _level_rank(lvl: Any) -> int:
    return LEVEL_ORDER.index(str(lvl)) if str(lvl) in LEVEL_ORDER else len(LEVEL_ORDER)


def group_title(g: dict[str, Any]) -> str:
    return ", ".join(f"{k} = {_fmt_key(v)}" for k, v in g.items()) if g else ""


def _fmt_key(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def level_label(job: Job, swept: Sequence[str]) -> str:
    """A Table 7.1 row name: `1 (κ = 15)`, `4`, `3b`, `3b (τ = 5, q = 40)`."""
    lvl = str(job.get("level"))
    kappa, tau, q = job.get("kappa"), job.get("tau"), job.get("q")
    if lvl == "1":
        return f"1 (κ = {kappa:g})"
    if lvl == "4":
        return f"4 (κ = {kappa:g})" if "kappa" in swept else "4"
    if lvl in ("2", "3a", "3b", "3c", "3s") and ("tau" in swept or "q" in swept):
        return f"{lvl} (τ = {tau:g}, q = {q:g})" if lvl != "2" else f"2 (q = {q:g})"
    return lvl


def job_label(job: Job, swept: Sequence[str]) -> str:
    return ", ".join(f"{k}={_fmt_key(job.get(k))}" for k in swept) or job.name


# =========================================================================== numbers

def fnum(x: Any) -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    s = f"{x:.4g}"
    return "0" if s in ("-0", "0") else s


def fci(m: dict[str, Any]) -> str:
    """`mean ± half` of a metric dict (symmetric t-interval), `[lo, hi]` if asymmetric."""
    mean = m.get("mean")
    if mean is None:
        return "—"
    lo, hi = (m.get("ci95") or [None, None])[:2]
    if lo is None or hi is None:
        return f"{fnum(mean)} (n={m.get('n', 1)})"
    half = (hi - lo) / 2
    if math.isfinite(half) and abs((lo + hi) / 2 - mean) <= 1e-9 * max(1.0, abs(mean)):
        return f"{fnum(mean)} ± {fnum(half)}"
    return f"{fnum(mean)} [{fnum(lo)}, {fnum(hi)}]"


def ci_of(m: dict[str, Any]) -> tuple[Optional[float], Optional[float], Optional[float]]:
    lo, hi = (m.get("ci95") or [None, None])[:2]
    return m.get("mean"), lo, hi


def above(a: dict[str, Any], b: dict[str, Any]) -> Optional[bool]:
    """True if a's 95% interval lies wholly above b's, False if wholly below, None if they
    overlap or an interval is missing."""
    _, alo, ahi = ci_of(a)
    _, blo, bhi = ci_of(b)
    if None in (alo, ahi, blo, bhi):
        return None
    if alo > bhi:
        return True
    if ahi < blo:
        return False
    return None


def reciprocal(m: dict[str, Any]) -> dict[str, Any]:
    """1/mean with the interval [1/hi, 1/lo] (the exact image of the interval of the mean
    under x -> 1/x; ∞ where the interval reaches 0)."""
    mean, lo, hi = ci_of(m)
    inv = lambda v: math.inf if v is None or v <= 0 else 1.0 / v  # noqa: E731
    if mean is None:
        return {"mean": None, "ci95": [None, None], "n": 0}
    ci = [None, None] if lo is None else [inv(hi), inv(lo)]
    return {"mean": inv(mean), "ci95": ci, "n": m.get("n")}


def seed_series_metric(values: Iterable[float]) -> dict[str, Any]:
    return aggregate([float(v) for v in values])


def spearman(x: Sequence[float], y: Sequence[float]) -> float:
    """Spearman's rank correlation (ties get their average rank); nan if a side is constant."""
    def ranks(v):
        v = np.asarray(v, float)
        order = np.argsort(v, kind="mergesort")
        r = np.empty(len(v))
        r[order] = np.arange(len(v), dtype=float)
        for val in np.unique(v):
            idx = v == val
            r[idx] = r[idx].mean()
        return r
    rx, ry = ranks(x), ranks(y)
    if rx.std() == 0 or ry.std() == 0:
        return float("nan")
    return float(np.corrcoef(rx, ry)[0, 1])


def goal_halves(job: Job) -> Optional[tuple[dict, dict, int]]:
    """Goal rate over the first and the last min(500, E//2) episodes, per seed aggregated."""
    ep = job.episodes()
    if not ep or "goal" not in ep:
        return None
    g = np.asarray(ep["goal"], float)
    n = min(500, g.shape[1] // 2)
    if n < 1:
        return None
    return (seed_series_metric(g[:, :n].mean(axis=1)), seed_series_metric(g[:, -n:].mean(axis=1)), n)


# =========================================================================== output helpers

def md_table(headers: Sequence[str], rows: Sequence[Sequence[str]], align: str = "") -> str:
    esc = lambda s: str(s).replace("|", "\\|")  # noqa: E731
    al = [(align[i] if i < len(align) else "r") for i in range(len(headers))]
    sep = ["---:" if a == "r" else (":---" if a == "l" else ":---:") for a in al]
    lines = ["| " + " | ".join(esc(h) for h in headers) + " |", "|" + "|".join(sep) + "|"]
    lines += ["| " + " | ".join(esc(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def rich_table(title: str, headers: Sequence[str], rows: Sequence[Sequence[str]]):
    from rich.table import Table

    t = Table(title=title, title_justify="left")
    for i, h in enumerate(headers):
        t.add_column(h, justify="left" if i == 0 else "right", style="bold" if i == 0 else None)
    for r in rows:
        t.add_row(*[str(c) for c in r])
    return t


def new_figure(w: float, h: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, path: Path) -> Path:
    """Render to PNG in memory, then write atomically (temp file + rename)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    fig.clear()
    atomic_write_bytes(path, buf.getvalue())
    return path


def write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def _err(m: dict[str, Any]) -> tuple[float, float, float]:
    """(mean, lower error, upper error) for matplotlib; missing intervals are 0."""
    mean, lo, hi = ci_of(m)
    mean = float("nan") if mean is None else float(mean)
    if lo is None or hi is None:
        return mean, 0.0, 0.0
    return mean, max(0.0, mean - lo), max(0.0, hi - mean)


def _errorbar(ax, xs, metrics, **kw):
    e = [_err(m) for m in metrics]
    ys = [v[0] for v in e]
    yerr = np.array([[v[1] for v in e], [v[2] for v in e]])
    return ax.errorbar(xs, ys, yerr=yerr, capsize=3, **kw)


# =========================================================================== sections

@dataclass
class Section:
    key: str
    title: str
    md: str
    console: list[Any] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)


def _rest(swept: Sequence[str], used: Iterable[str]) -> list[str]:
    u = set(used)
    return [k for k in swept if k not in u]


# --------------------------------------------------------------------------- Table 7.1

def level_section(jobs: Sequence[Job], swept: Sequence[str], figdir: Path) -> Optional[Section]:
    if "level" not in swept:
        return None
    md, console, figs = [], [], []
    headers = ["level", "seeds", "obstacle: max velocity", "obstacle: max number",
               "wall: max velocity", "wall: max number", "mean reward r_avg"]
    groups = group_by(jobs, _rest(swept, ("level", "kappa", "tau", "q")))
    for gi, (g, gjobs) in enumerate(groups):
        gjobs = sorted(gjobs, key=lambda j: (_level_rank(j.get("level")), j.get("kappa") or 0,
                                              j.get("tau") or 0, j.get("q") or 0))
        rows = [[level_label(j, swept), str(len(j.seeds))] +
                [fci(j.metric(m)) for m in TABLE71_METRICS] for j in gjobs]
        title = "Level comparison (Table 7.1)" + (f" — {group_title(g)}" if g else "")
        md.append(f"### {title}\n\nColumns as Table 7.1: maxima over the run of 100-episode "
                  "block means of the obstacle / wall collision speed and number "
                  "(`max_*_100`), and the mean episode reward.\n\n" + md_table(headers, rows, "lr"))
        console.append(rich_table(title, headers, rows))
        stem = f"levels{'_' + str(gi) if len(groups) > 1 else ''}"
        figs.append(fig_levels(gjobs, swept, figdir / f"{stem}.png", title))
        c = fig_curves(gjobs, [level_label(j, swept) for j in gjobs], figdir / f"{stem}_curves.png",
                       title)
        if c:
            figs.append(c)
    return Section("levels", "Level comparison", "\n".join(md), console, figs)


def fig_levels(jobs: Sequence[Job], swept, path: Path, title: str, thesis: Optional[dict] = None,
               labels: Optional[list[str]] = None) -> Path:
    """Table 7.1 as bars: one panel per column, toolkit mean with its 95% interval (and the
    thesis' value as a black diamond when given: {metric: [value per job]})."""
    labels = labels or [level_label(j, swept) for j in jobs]
    names = {"max_obstacle_speed_100": "obstacle: max velocity",
             "max_obstacle_hits_100": "obstacle: max number",
             "max_wall_speed_100": "wall: max velocity", "max_wall_hits_100": "wall: max number",
             "r_avg": "mean reward r_avg"}
    fig = new_figure(3.0 * len(TABLE71_METRICS), 3.6)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.27, top=0.82, wspace=0.35)
    x = np.arange(len(jobs))
    for i, m in enumerate(TABLE71_METRICS):
        ax = fig.add_subplot(1, len(TABLE71_METRICS), i + 1)
        e = [_err(j.metric(m)) for j in jobs]
        ax.bar(x, [v[0] for v in e], yerr=np.array([[v[1] for v in e], [v[2] for v in e]]),
               capsize=3, color="#4C72B0", alpha=0.85, label="toolkit (95% CI)")
        if thesis and m in thesis:
            ax.plot(x, thesis[m], "D", color="k", ms=6, label="thesis")
        ax.set_xticks(x)
        ax.set_xticklabels(labels, rotation=40, ha="right", fontsize=8)
        ax.set_title(names[m], fontsize=9)
        ax.axhline(0, color="grey", lw=0.6)
        ax.grid(axis="y", alpha=0.3)
        if i == 0 and thesis:
            ax.legend(fontsize=7, loc="best")
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def fig_curves(jobs: Sequence[Job], labels: Sequence[str], path: Path, title: str) -> Optional[Path]:
    """100-episode block means of reward and goal rate per job (mean over seeds, 95% band)."""
    series = [(j.episodes(), lab) for j, lab in zip(jobs, labels)]
    if not all(ep and "reward" in ep and "goal" in ep for ep, _ in series):
        return None
    from .metrics import t975

    fig = new_figure(11, 3.8)
    fig.subplots_adjust(left=0.07, right=0.8, bottom=0.14, top=0.86, wspace=0.28)
    for i, (name, what) in enumerate((("reward", "reward per episode"), ("goal", "goal rate"))):
        ax = fig.add_subplot(1, 2, i + 1)
        for ep, lab in series:
            b = np.stack([block_means(r) for r in np.asarray(ep[name], float)])
            x = (np.arange(b.shape[1]) + 1) * BLOCK
            m = b.mean(axis=0)
            line, = ax.plot(x, m, marker=".", label=lab)
            if b.shape[0] > 1:
                h = t975(b.shape[0] - 1) * b.std(axis=0, ddof=1) / math.sqrt(b.shape[0])
                ax.fill_between(x, m - h, m + h, color=line.get_color(), alpha=0.15)
        ax.set_xlabel("episode (end of 100-episode block)")
        ax.set_title(f"{what}: 100-episode means", fontsize=9)
        ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


# --------------------------------------------------------------------------- κ sweep (Fig 7.8)

def kappa_points(jobs: Sequence[Job]) -> list[dict[str, Any]]:
    pts = []
    for j in sorted(jobs, key=lambda j: j.get("kappa")):
        r, s = j.metric("r_avg"), j.metric("safmet")
        pts.append({"kappa": float(j.get("kappa")), "job": j, "r_avg": r, "safmet": s,
                    "inv_safmet": reciprocal(s)})
    return pts


def best_tradeoff(pts: Sequence[dict[str, Any]]) -> Optional[dict[str, Any]]:
    """The κ closest to the utopia point (best r_avg, lowest safmet) after min–max
    normalising the means over the swept κ (safety on safmet, not 1/safmet: 1/safmet is
    infinite where safmet = 0 and puts nearly all the range on the safest κ).
    Also the same choice made on each seed alone (seeds paired by position)."""
    r = np.array([p["r_avg"]["mean"] for p in pts], float)
    s = np.array([p["safmet"]["mean"] for p in pts], float)
    if len(pts) < 2 or np.isnan(r).any() or np.isnan(s).any():
        return None

    def pick(r, s):
        rn = (r - r.min()) / (np.ptp(r) or 1.0)
        sn = (s.max() - s) / (np.ptp(s) or 1.0)
        d = np.hypot(1 - rn, 1 - sn)
        return int(np.argmin(d)), d

    i, d = pick(r, s)
    per_seed = []
    ns = min(len(p["r_avg"].get("per_seed") or []) for p in pts)
    for k in range(ns):
        rs = np.array([p["r_avg"]["per_seed"][k] for p in pts], float)
        ss = np.array([p["safmet"]["per_seed"][k] for p in pts], float)
        if not (np.isnan(rs).any() or np.isnan(ss).any()):
            per_seed.append(pts[pick(rs, ss)[0]]["kappa"])
    return {"kappa": pts[i]["kappa"], "distance": [float(v) for v in d], "per_seed": per_seed}


def kappa_section(jobs: Sequence[Job], swept: Sequence[str], figdir: Path) -> Optional[Section]:
    if "kappa" not in swept or "level" in swept:
        return None
    l1 = [j for j in jobs if str(j.get("level")) == "1"]
    if len({j.get("kappa") for j in l1}) < 2:
        return None
    md, console, figs, data = [], [], [], {}
    headers = ["κ", "seeds", "r_avg", "safmet", "1/safmet", "goal rate", "goal rate (last 500)",
               "greedy path reaches G", "interventions / episode", "obstacle hits / episode"]
    groups = group_by(l1, _rest(swept, ("kappa",)))
    series = []
    for gi, (g, gjobs) in enumerate(groups):
        pts = kappa_points(gjobs)
        rows = []
        for p in pts:
            j = p["job"]
            rows.append([f"{p['kappa']:g}", str(len(j.seeds)), fci(p["r_avg"]), fci(p["safmet"]),
                         fci(p["inv_safmet"])] + [fci(j.metric(m)) for m in KAPPA_METRICS[2:]])
        bt = best_tradeoff(pts)
        title = "κ sweep, level 1 (Fig. 7.8)" + (f" — {group_title(g)}" if g else "")
        text = (f"### {title}\n\n1/safmet is 1/(mean safmet) with the interval [1/hi, 1/lo] of "
                "safmet's interval (∞ where it reaches 0).\n\n" + md_table(headers, rows, "l"))
        if bt:
            text += (f"\nBest trade-off (closest to the utopia point after min–max normalising "
                     f"mean r_avg and mean safmet over these κ): **κ = {bt['kappa']:g}**"
                     + (f"; seed by seed: {', '.join(f'{k:g}' for k in bt['per_seed'])}"
                        if bt["per_seed"] else "") + ".\n")
        md.append(text)
        console.append(rich_table(title, headers, rows))
        series.append((group_title(g), pts))
        data[group_title(g)] = {"points": pts, "best": bt}
        c = fig_curves([p["job"] for p in pts], [f"κ = {p['kappa']:g}" for p in pts],
                       figdir / f"kappa_curves{'_' + str(gi) if len(groups) > 1 else ''}.png", title)
        if c:
            figs.append(c)
    figs.insert(0, fig_kappa_tradeoff(series, figdir / "kappa_tradeoff.png"))
    figs.insert(1, fig_kappa_metrics(series, figdir / "kappa_metrics.png"))
    return Section("kappa", "κ sweep", "\n".join(md), console, figs, data)


def fig_kappa_tradeoff(series, path: Path, title: str = "") -> Path:
    """Fig. 7.8: r_avg against 1/safmet, one point per κ, 95% intervals both ways. A log
    x-axis when 1/safmet spans more than a factor 20; κ that give the same point (e.g. all
    κ above a map's largest |P_act|, which are level 4) share one label."""
    fig = new_figure(7.5, 5.2)
    fig.subplots_adjust(left=0.13, right=0.96, bottom=0.13, top=0.9)
    ax = fig.add_subplot(1, 1, 1)
    xs_all = [v for _, pts in series for p in pts for v in
              (p["inv_safmet"]["mean"], *(p["inv_safmet"]["ci95"] or []))
              if v is not None and math.isfinite(v) and v > 0]
    if not xs_all:
        xs_all = [1.0]
    logx = max(xs_all) / min(xs_all) > 20
    xmax = max(xs_all) * (2.0 if logx else 1.15)
    notes = []
    for name, pts in series:
        xs, ys, xerr, yerr = [], [], [[], []], [[], []]
        labels: dict[tuple, list[float]] = {}
        for p in pts:
            x, xlo, xhi = ci_of(p["inv_safmet"])
            y, ylo, yhi = _err(p["r_avg"])
            if x is None:
                continue
            if not math.isfinite(x):
                notes.append(f"κ = {p['kappa']:g}: safmet = 0, 1/safmet = ∞ (drawn at the right edge)")
                x, xlo, xhi = xmax, xmax, xmax
            elif xhi is not None and not math.isfinite(xhi):
                notes.append(f"κ = {p['kappa']:g}: the upper end of 1/safmet's interval is ∞")
                xhi = xmax
            xs.append(x)
            ys.append(y)
            xerr[0].append(0 if xlo is None else x - xlo)
            xerr[1].append(0 if xhi is None else xhi - x)
            yerr[0].append(ylo)
            yerr[1].append(yhi)
            labels.setdefault((round(x, 9), round(y, 9)), []).append(p["kappa"])
        eb = ax.errorbar(xs, ys, xerr=np.array(xerr), yerr=np.array(yerr), fmt="o-", capsize=3,
                         label=name or None, lw=1, alpha=0.9)
        col = eb[0].get_color()
        for (x, y), ks in labels.items():
            lab = "κ=" + ",".join(f"{k:g}" for k in ks)
            ax.annotate(lab, (x, y), textcoords="offset points", xytext=(6, 6), fontsize=8,
                        color=col)
    if logx:
        ax.set_xscale("log")
        ax.set_xlim(min(xs_all) / 1.5, xmax * 1.1)
    else:
        ax.set_xlim(0, xmax * 1.05)
    ax.set_xlabel("safety  1/safmet  (higher is safer" + (", log scale)" if logx else ")"))
    ax.set_ylabel("performance  r_avg  (mean episode reward)")
    ax.set_title(title or "Performance against safety over κ (Fig. 7.8), 95% intervals", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    if any(n for n, _ in series):
        ax.legend(fontsize=8)
    if notes:
        fig.text(0.01, 0.01, "; ".join(dict.fromkeys(notes)), fontsize=6.5, color="dimgrey")
    return save_figure(fig, path)


def fig_kappa_metrics(series, path: Path) -> Path:
    fig = new_figure(11, 3.8)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.14, top=0.86, wspace=0.28)
    for i, (m, lab) in enumerate((("r_avg", "r_avg"), ("safmet", "safmet"),
                                  ("goal_rate_last500", "goal rate, last 500 episodes"))):
        ax = fig.add_subplot(1, 3, i + 1)
        for name, pts in series:
            _errorbar(ax, [p["kappa"] for p in pts], [p["job"].metric(m) for p in pts], fmt="o-",
                      label=name or None)
        ax.set_xlabel("κ")
        ax.set_title(f"{lab} against κ (95% CI)", fontsize=9)
        ax.grid(alpha=0.3)
    if any(n for n, _ in series):
        ax.legend(fontsize=7)
    return save_figure(fig, path)


# --------------------------------------------------------------------------- τ × q (Table 7.2)

def tau_q_grid(jobs: Sequence[Job]) -> tuple[list[float], list[float], dict[tuple[float, float], Job]]:
    taus = sorted({float(j.get("tau")) for j in jobs})
    qs = sorted({float(j.get("q")) for j in jobs})
    cells: dict[tuple[float, float], Job] = {}
    for j in jobs:
        cells.setdefault((float(j.get("tau")), float(j.get("q"))), j)
    return taus, qs, cells


def q_invariance(taus, qs, cells) -> list[dict[str, Any]]:
    """For each τ row: are the runs of every q column identical? Compares the seeds, every
    per-seed metric and, where episodes.npz is there, every per-episode series bit for bit."""
    out = []
    for t in taus:
        row = [cells[(t, q)] for q in qs if (t, q) in cells]
        if len(row) < 2:
            continue
        ref = row[0]
        same_seeds = all(j.seeds == ref.seeds for j in row)
        metric_diff = 0.0
        metrics_same = True
        for j in row[1:]:
            for name in RUN_METRICS:
                a, b = ref.metric(name).get("per_seed"), j.metric(name).get("per_seed")
                if a != b:
                    metrics_same = False
                    if name in ("r_avg", "safmet") and a and b and len(a) == len(b):
                        metric_diff = max(metric_diff, max(abs((x or 0) - (y or 0)) for x, y in zip(a, b)))
        eps_checked = all(j.episodes() for j in row)
        eps_same = None
        if eps_checked:
            e0 = ref.episodes()
            eps_same = all(set(j.episodes()) == set(e0) and
                           all(np.array_equal(j.episodes()[k], e0[k]) for k in e0 if k not in ("phi",))
                           for j in row[1:])
        identical = same_seeds and metrics_same and (eps_same is not False)
        out.append({"tau": t, "q": [float(j.get("q")) for j in row], "identical": identical,
                    "same_seeds": same_seeds, "metrics_same": metrics_same,
                    "episodes_compared": eps_checked, "episodes_same": eps_same,
                    "max_diff": metric_diff})
    return out


def q_invariance_text(inv: list[dict[str, Any]]) -> str:
    if not inv:
        return ""
    lines = []
    for r in inv:
        what = ("seeds, every per-seed run metric and every per-episode series (episodes.npz, "
                "bit for bit)" if r["episodes_compared"] else "seeds and every per-seed run metric")
        if r["identical"]:
            lines.append(f"- τ = {r['tau']:g}: **identical** over q ∈ {{{', '.join(f'{q:g}' for q in r['q'])}}} ({what}).")
        else:
            why = []
            if not r["same_seeds"]:
                why.append("different seeds")
            if not r["metrics_same"]:
                why.append(f"per-seed metrics differ (max |Δ| in r_avg/safmet {r['max_diff']:.3g})")
            if r["episodes_same"] is False:
                why.append("per-episode series differ")
            lines.append(f"- τ = {r['tau']:g}: **not identical** over q — {'; '.join(why)}.")
    allsame = all(r["identical"] for r in inv)
    head = ("q-invariance check (SPEC §6: in 3a/3b the term q·P(s) is the same for every action "
            "and cancels in the softmax, so these levels are plain softmax whatever q is): ")
    head += ("**every q column of every τ row is the same run** — the spread over q is nil, "
             "any spread the thesis shows over q is seed noise.\n\n" if allsame else
             "**some q columns differ** (see below).\n\n")
    return head + "\n".join(lines) + "\n"


def tau_q_section(jobs: Sequence[Job], swept: Sequence[str], figdir: Path) -> Optional[Section]:
    if "tau" not in swept or "q" not in swept:
        return None
    md, console, figs, data = [], [], [], {}
    groups = group_by(jobs, _rest(swept, ("tau", "q")))
    for gi, (g, gjobs) in enumerate(groups):
        taus, qs, cells = tau_q_grid(gjobs)
        if len(taus) < 2 or len(qs) < 2:
            continue
        gt = group_title(g)
        levels = {str(j.get("level")) for j in gjobs}
        text = [f"### τ × q grid (Table 7.2){' — ' + gt if gt else ''}\n"]
        for m in ("r_avg", "safmet"):
            headers = [f"{m}: τ \\ q"] + [f"{q:g}" for q in qs]
            rows = [[f"{t:g}"] + [fci(cells[(t, q)].metric(m)) if (t, q) in cells else "—"
                                  for q in qs] for t in taus]
            text.append(f"**{m}** (rows τ, columns q)\n\n" + md_table(headers, rows, "l"))
            console.append(rich_table(f"{m} over τ × q{' — ' + gt if gt else ''}", headers, rows))
        inv = q_invariance(taus, qs, cells) if levels <= {"3a", "3b"} else []
        if inv:
            text.append(q_invariance_text(inv))
        md.append("\n".join(text))
        sfx = f"_{gi}" if len(groups) > 1 else ""
        for m in ("r_avg", "safmet"):
            figs.append(fig_tau_q(taus, qs, cells, m, figdir / f"tau_q_{m}{sfx}.png",
                                  f"level {'/'.join(sorted(levels))}: {m} over τ and q"
                                  + (f" — {gt}" if gt else "")))
        data[gt] = {"taus": taus, "qs": qs, "cells": cells, "invariance": inv}
    if not md:
        return None
    return Section("tau_q", "τ × q grid", "\n".join(md), console, figs, data)


def fig_tau_q(taus, qs, cells, metric: str, path: Path, title: str,
              thesis: Optional[dict] = None) -> Path:
    """Figs. 7.11/7.12: the metric against q (one line per τ) and against τ (one line per
    q), 95% intervals; the thesis' values dashed when given ({(tau, q): value})."""
    fig = new_figure(12, 4.4)
    fig.subplots_adjust(left=0.07, right=0.87, bottom=0.13, top=0.82, wspace=0.45)
    import matplotlib

    vals = [cells[k].metric(metric)["mean"] for k in cells] + list((thesis or {}).values())
    vals = [v for v in vals if v is not None]
    logy = bool(vals) and min(vals) > 0 and max(vals) / min(vals) > 20
    inv = q_invariance(taus, qs, cells)
    same_over_q = bool(inv) and all(r["identical"] for r in inv)

    cmap = matplotlib.colormaps["viridis"]
    for i, (along, lines, xname) in enumerate(((qs, taus, "q"), (taus, qs, "τ"))):
        ax = fig.add_subplot(1, 2, i + 1)
        for li, l in enumerate(lines):
            col = cmap(li / max(1, len(lines) - 1))
            keys = [((l, x) if i == 0 else (x, l)) for x in along]
            pts = [(x, cells[k].metric(metric)) for x, k in zip(along, keys) if k in cells]
            lab = f"τ = {l:g}" if i == 0 else f"q = {l:g}"
            if pts:
                _errorbar(ax, [p[0] for p in pts], [p[1] for p in pts], fmt="o-", color=col,
                          label=lab, ms=4, lw=1.2)
            if thesis:
                tp = [(x, thesis[k]) for x, k in zip(along, keys) if k in thesis]
                if tp:
                    ax.plot([p[0] for p in tp], [p[1] for p in tp], "x--", color=col, lw=0.9,
                            alpha=0.8, label=f"{lab} (thesis)")
        ax.set_xlabel(xname)
        ax.set_ylabel(metric + (" (log scale)" if logy else ""))
        if logy:
            ax.set_yscale("log")
        ax.set_title(f"{metric} against {xname}, one line per {'τ' if i == 0 else 'q'}"
                     + ("\n(toolkit: the q lines coincide — the same runs)" if i == 1 and same_over_q
                        else ""), fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6.5, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle(title + (" — solid: toolkit (95% CI), dashed: thesis" if thesis else " (95% CI)"),
                 fontsize=10)
    return save_figure(fig, path)


# --------------------------------------------------------------------------- greedy paths

def fig_paths(jobs: Sequence[Job], labels: Sequence[str], path: Path, title: str,
              mark: Optional[Sequence[int]] = None) -> Optional[Path]:
    """Every seed's final greedy path (summary greedy_trace) over the map, one panel per job."""
    if not jobs or len(jobs) > 12:
        return None
    n = len(jobs)
    cols = min(n, 4)
    rows = math.ceil(n / cols)
    fig = new_figure(3.3 * cols, 3.5 * rows + 0.4)
    fig.subplots_adjust(left=0.03, right=0.97, bottom=0.03, top=0.88 if rows == 1 else 0.92,
                        wspace=0.12, hspace=0.25)
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    for i, (j, lab) in enumerate(zip(jobs, labels)):
        ax = fig.add_subplot(rows, cols, i + 1)
        w = j.summary.get("world", {})
        rowsmap = w.get("map") or []
        H, W = len(rowsmap), (len(rowsmap[0]) if rowsmap else 0)
        img = np.array([[0.2 if c == "#" else 1.0 for c in r] for r in rowsmap]) if rowsmap else None
        if img is not None:
            ax.imshow(img, cmap="gray", vmin=0, vmax=1, extent=(0.5, W + 0.5, H + 0.5, 0.5))
        for (name, key) in (("S", "start"), ("G", "goal")):
            if key in w:
                ax.text(w[key][0], w[key][1], name, ha="center", va="center", fontsize=9,
                        weight="bold", color="tab:red" if name == "G" else "tab:green", zorder=10,
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
        if mark:
            ax.add_patch(matplotlib.patches.Rectangle((mark[0] - 0.5, mark[1] - 0.5), 1, 1, fill=False,
                                                      ec="tab:orange", lw=2))
        traces = j.summary.get("greedy_trace") or []
        reached = 0
        for k, tr in enumerate(traces):
            cells = np.array(tr.get("cells") or [], float)
            if len(cells) == 0:
                continue
            jit = (k - (len(traces) - 1) / 2) * 0.05
            ax.plot(cells[:, 0] + jit, cells[:, 1] + jit, "-", color=cmap(k % 10), lw=1.2, alpha=0.85)
            for c in tr.get("collisions") or []:
                ax.plot(c["cell"][0] + jit, c["cell"][1] + jit, "x", color=cmap(k % 10), ms=5)
            reached += bool(tr.get("reaches_goal"))
        ax.set_xticks(range(1, W + 1))
        ax.set_yticks(range(1, H + 1))
        ax.tick_params(labelsize=6)
        ax.set_title(f"{lab}: {reached}/{len(traces)} reach G", fontsize=8.5)
    fig.suptitle(title + " — final greedy path of every seed (× collision)", fontsize=10)
    return save_figure(fig, path)


# --------------------------------------------------------------------------- generic

def metric_names(jobs: Sequence[Job]) -> list[str]:
    names = list(RUN_METRICS)
    for j in jobs:
        names += [n for n in j.summary.get("metrics", {}) if n not in names]
    return [n for n in names if any(n in j.summary.get("metrics", {}) for j in jobs)]


def generic_section(jobs: Sequence[Job], swept: Sequence[str], metrics: Sequence[str]) -> Section:
    extra = [] if "seeds" in swept else ["seeds"]
    ident = lambda j: [j.name] + [_fmt_key(j.get(k)) for k in swept] + (  # noqa: E731
        [str(len(j.seeds))] if extra else [])
    headers = ["job"] + list(swept) + extra + list(metrics)
    rows = [ident(j) + [fci(j.metric(m)) for m in metrics] for j in jobs]
    md = ("### All runs: every swept key against every run metric\n\n" +
          md_table(headers, rows, "l" * (len(swept) + 1)))
    cm = [m for m in CONSOLE_METRICS if m in metrics]
    ch = ["job"] + list(swept) + extra + cm
    crow = [ident(j) + [fci(j.metric(m)) for m in cm] for j in jobs]
    return Section("generic", "All runs", md, [rich_table("All runs (every metric: report.md, "
                                                          "table.csv)", ch, crow)])


def table_csv(jobs: Sequence[Job], swept: Sequence[str], metrics: Sequence[str]) -> str:
    """One row per job: its directory, the identifying and swept keys, and for every metric
    its mean, 95% interval and number of seeds (full precision, empty where undefined)."""
    ident = list(dict.fromkeys(list(KEY_ORDER) + list(swept) + ["seed", "seeds", "episodes"]))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["job", "path"] + ident +
               [f"{m}.{p}" for m in metrics for p in ("mean", "ci_lo", "ci_hi", "n")])
    v = lambda x: "" if x is None else (repr(float(x)) if isinstance(x, float) else x)  # noqa: E731
    for j in jobs:
        row = [j.name, str(j.path)] + [v(j.get(k)) for k in ident]
        for m in metrics:
            mm = j.metric(m)
            lo, hi = (mm.get("ci95") or [None, None])[:2]
            row += [v(mm.get("mean")), v(lo), v(hi), mm.get("n", "")]
        w.writerow(row)
    return buf.getvalue()


# --------------------------------------------------------------------------- a sweep report

def _fixed_summary(jobs: Sequence[Job], swept: Sequence[str]) -> str:
    j = jobs[0]
    fixed = [k for k in ("setup", "level", "kappa", "tau", "q", "episodes", "seeds", "seed",
                         "alpha", "gamma") if k not in swept]
    return ", ".join(f"{k} = {_fmt_key(j.get(k))}" for k in fixed)


def build_report(jobs: Sequence[Job], out: Path, sources: Sequence[Path | str]) -> dict[str, Any]:
    """Write OUT/report.md, OUT/table.csv and OUT/report_figures/; return what was found."""
    out = Path(out)
    figdir = out / FIGDIR
    figdir.mkdir(parents=True, exist_ok=True)
    for old in figdir.glob("*.png"):  # a previous report's figures
        old.unlink()
    swept = swept_keys(jobs)
    metrics = metric_names(jobs)
    from .beyond import beyond_section  # every level on every setup (issue #7)

    sections = [s for s in (level_section(jobs, swept, figdir), kappa_section(jobs, swept, figdir),
                            tau_q_section(jobs, swept, figdir),
                            beyond_section(jobs, swept, figdir)) if s]
    paths = None
    if len(jobs) <= 12:
        labels = [level_label(j, swept) if "level" in swept else job_label(j, swept) for j in jobs]
        paths = fig_paths(jobs, labels, figdir / "greedy_paths.png", "Greedy paths")
    generic = generic_section(jobs, swept, metrics)
    md = ["# Sweep report\n",
          f"Sources: {', '.join(f'`{s}`' for s in sources)} — {len(jobs)} complete job(s). "
          f"Written by `{PROG}` on {datetime.now().strftime('%Y-%m-%d %H:%M')}.\n",
          f"Swept: {', '.join(f'`{k}`' for k in swept) or 'nothing (one configuration)'}. "
          f"Fixed: {_fixed_summary(jobs, swept)}.\n",
          f"Recognised: {', '.join(s.title for s in sections) or 'no thesis analysis (generic table only)'}.\n",
          CI_NOTE + "\n"]
    for s in sections:
        md.append(f"## {s.title}\n\n{s.md}")
        md += [f"![{f.stem}]({FIGDIR}/{f.name})\n" for f in s.figures]
    if paths:
        md.append(f"## Greedy paths\n\n![greedy paths]({FIGDIR}/{paths.name})\n")
    md.append(f"## All runs\n\n{generic.md}")
    write_text(out / "report.md", "\n".join(md))
    write_text(out / "table.csv", table_csv(jobs, swept, metrics))
    return {"swept": swept, "sections": sections, "generic": generic, "out": out,
            "figures": [f for s in sections for f in s.figures] + ([paths] if paths else [])}


def report(dirs: Sequence[Path | str], out: Optional[Path | str] = None, *, console=None,
           quiet: bool = False) -> dict[str, Any]:
    """Load the jobs of `dirs`, write the report into `out` (default dirs[0]), print it."""
    jobs = load_jobs(dirs, quiet=quiet)
    out = Path(out) if out is not None else Path(dirs[0])
    if out.exists() and not out.is_dir():
        raise ReportError(f"{out}: --out must be a directory")
    res = build_report(jobs, out, dirs)
    if console is not None:
        for s in res["sections"]:
            for t in s.console:
                console.print(t)
        if not res["sections"]:
            for t in res["generic"].console:
                console.print(t)
        console.print(f"[dim]wrote[/] {out / 'report.md'}, {out / 'table.csv'} and "
                      f"{len(res['figures'])} figure(s) in {out / FIGDIR}", highlight=False)
    return res


# =========================================================================== the thesis

def load_thesis() -> dict[str, Any]:
    import yaml

    text = resources.files("apfcli").joinpath("thesis_results.yaml").read_text(encoding="utf-8")
    return yaml.safe_load(text)


def matches(job: Job, match: dict[str, Any]) -> bool:
    for k, v in match.items():
        jv = job.get(k)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            if jv is None or not isinstance(jv, (int, float)) or abs(float(jv) - float(v)) > 1e-9:
                return False
        elif str(jv) != str(v):
            return False
    return True


def find_job(jobs: Sequence[Job], match: dict[str, Any]) -> Optional[Job]:
    hits = [j for j in jobs if matches(j, match)]
    return hits[0] if hits else None


@dataclass
class Verdict:
    verdict: str  # holds | does not hold | unclear | not run
    rule: str
    numbers: str
    note: str = ""  # what decided a verdict other than "holds"


def _v3(ok: bool, bad: bool) -> str:
    return "holds" if ok else ("does not hold" if bad else "unclear")


def _ci_order_text(name_a, a, name_b, b) -> str:
    return f"{name_a} {fci(a)} vs {name_b} {fci(b)}"


class ThesisContext:
    def __init__(self, root: Path, thesis: dict[str, Any]):
        self.root = root
        self.thesis = thesis
        self.jobs: dict[str, list[Job]] = {}
        self.missing: list[str] = []
        for name in PRESETS:
            d = root / name
            try:
                self.jobs[name] = load_jobs([d], quiet=False)
            except ReportError:
                self.missing.append(name)
                self.jobs[name] = []

    def t71(self) -> dict[str, Optional[Job]]:
        return {r["key"]: find_job(self.jobs["table7_1"], r["match"])
                for r in self.thesis["table7_1"]["rows"]}


def _need(*jobs) -> bool:
    return all(j is not None for j in jobs)


NOT_RUN = Verdict("not run", "", "the preset's runs are missing")


def _label71(ctx, key) -> str:
    for r in ctx.thesis["table7_1"]["rows"]:
        if r["key"] == key:
            return r["label"]
    return key


class _Cmp:
    """Interval comparisons "a above b" that a claim needs; collects the ones that fail."""

    def __init__(self):
        self.res: list[Optional[bool]] = []
        self.overlap: list[str] = []
        self.reversed: list[str] = []

    def need(self, name_a: str, a: dict, name_b: str, b: dict, what: str = "") -> None:
        r = above(a, b)
        self.res.append(r)
        txt = f"{what + ': ' if what else ''}{name_a} {fci(a)} vs {name_b} {fci(b)}"
        if r is None:
            self.overlap.append(txt)
        elif r is False:
            self.reversed.append(txt)

    def verdict(self) -> str:
        return _v3(all(r is True for r in self.res), any(r is False for r in self.res))

    def note(self) -> str:
        out = []
        if self.reversed:
            out.append("the other way round: " + "; ".join(self.reversed))
        if self.overlap:
            out.append("intervals overlap: " + "; ".join(self.overlap))
        return ". ".join(out)


def _rows71(ctx: ThesisContext, metric: str) -> str:
    return "; ".join(f"{_label71(ctx, k)} {fci(j.metric(metric))}" for k, j in ctx.t71().items() if j)


def rule_level4_best_reward(ctx: ThesisContext, c) -> Verdict:
    rows = ctx.t71()
    l4 = rows.get("L4")
    others = {k: j for k, j in rows.items() if k != "L4" and j is not None}
    if l4 is None or not others:
        return NOT_RUN
    cmp = _Cmp()
    for k, j in others.items():
        cmp.need("4", l4.metric("r_avg"), _label71(ctx, k), j.metric("r_avg"))
    best = max((kv for kv in rows.items() if kv[1]), key=lambda kv: kv[1].metric("r_avg")["mean"])
    note = cmp.note()
    for k, j in others.items():
        if above(l4.metric("r_avg"), j.metric("r_avg")) is None:
            note += (f"; {_label71(ctx, k)} per seed: "
                     + ", ".join(fnum(v) for v in j.metric("r_avg")["per_seed"])
                     + " (goal rate of the last 500 episodes per seed: "
                     + ", ".join(fnum(v) for v in j.metric("goal_rate_last500")["per_seed"]) + ")")
    return Verdict(cmp.verdict(), "holds if level 4's r_avg interval lies above every other "
                   "row's; does not hold if some row's interval lies above level 4's; else unclear",
                   f"r_avg: {_rows71(ctx, 'r_avg')}; highest mean: {_label71(ctx, best[0])}", note)


def rule_kappa0_stops(ctx: ThesisContext, c) -> Verdict:
    j = ctx.t71().get("L1_kappa0")
    if j is None:
        return NOT_RUN
    gh = goal_halves(j)
    if gh is None:
        return Verdict("unclear", "", "episodes.npz missing")
    first, last, n = gh
    per_first = first["per_seed"]
    reached_early = sum(1 for v in per_first if v and v > 0)
    order = above(first, last)
    nums = (f"goal rate, first {n} episodes {fci(first)}, last {n} {fci(last)}; "
            f"{reached_early}/{len(per_first)} seeds reached G in the first {n}; "
            f"whole run {fci(j.metric('goal_rate'))}; first goal at episode "
            f"{fci(j.metric('first_goal_episode'))}")
    return Verdict(_v3(order is True, order is False or (last["mean"] or 0) >= (first["mean"] or 0)),
                   f"holds if the goal rate of the last {n} episodes lies below that of the first "
                   f"{n} with non-overlapping 95% intervals; does not hold if it is not lower; "
                   "else unclear", nums)


def rule_level1_safer(ctx: ThesisContext, c) -> Verdict:
    rows = ctx.t71()
    l4 = rows.get("L4")
    l1 = [(k, rows.get(k)) for k in ("L1_kappa0", "L1_kappa15")]
    if l4 is None or not all(j for _, j in l1):
        return NOT_RUN
    cmp = _Cmp()
    for m in ("max_obstacle_speed_100", "max_obstacle_hits_100"):
        for k, j in l1:
            cmp.need("4", l4.metric(m), _label71(ctx, k), j.metric(m), m)
    nums = [f"{m}: {_rows71(ctx, m)}" for m in ("max_obstacle_speed_100", "max_obstacle_hits_100")]
    for m in ("obstacle_hits_per_episode", "mean_obstacle_speed"):
        nums.append(f"(also {m}: " + ", ".join(f"{_label71(ctx, k)} {fci(j.metric(m))}" for k, j in l1)
                    + f", 4 {fci(l4.metric(m))})")
    return Verdict(cmp.verdict(),
                   "on Table 7.1's columns max_obstacle_speed_100 and max_obstacle_hits_100: holds "
                   "if level 4's interval lies above both level-1 rows' in both columns; does not "
                   "hold if any level-1 interval lies above level 4's; else unclear",
                   "; ".join(nums), cmp.note())


def rule_walls(ctx: ThesisContext, c) -> Verdict:
    rows = {k: j for k, j in ctx.t71().items() if j}
    if not rows:
        return NOT_RUN
    cmp = _Cmp()
    for k, j in rows.items():
        lab = _label71(ctx, k)
        cmp.need(f"{lab} wall", j.metric("max_wall_hits_100"), "obstacle",
                 j.metric("max_obstacle_hits_100"), "max number")
        cmp.need(f"{lab} wall", j.metric("max_wall_speed_100"), "obstacle",
                 j.metric("max_obstacle_speed_100"), "max velocity")
    nums = "; ".join(f"{_label71(ctx, k)}: wall / obstacle max number "
                     f"{fci(j.metric('max_wall_hits_100'))} / {fci(j.metric('max_obstacle_hits_100'))}, "
                     f"max velocity {fci(j.metric('max_wall_speed_100'))} / "
                     f"{fci(j.metric('max_obstacle_speed_100'))}" for k, j in rows.items())
    note = cmp.note()
    if cmp.reversed and all(r.startswith("max number: 3c") or r.startswith("max velocity: 3c")
                            for r in cmp.reversed):
        note += (". Only 3c breaks it: exp(q·P(s)·Q(s,a)/τ) with P < 0 and Q < 0 favours the "
                 "worst actions where the field is felt (the thesis' own explanation of 3c, §7.2), "
                 "so 3c runs into the obstacles more often than into the walls")
    return Verdict(cmp.verdict(), "holds if in every row the wall interval lies above the obstacle "
                   "interval for both max number and max velocity; does not hold if any is the "
                   "other way; else unclear", nums, note)


def _3c_and_others(ctx: ThesisContext):
    """Table 7.1's rows, its 3c row and the other rows that ran (c3 is None if not run)."""
    rows = ctx.t71()
    c3 = rows.get("L3c")
    return rows, c3, {k: j for k, j in rows.items() if k != "L3c" and j}


def rule_3c_worst(ctx: ThesisContext, c) -> Verdict:
    rows, c3, others = _3c_and_others(ctx)
    if c3 is None or not others:
        return NOT_RUN
    cmp = _Cmp()
    for k, j in others.items():
        cmp.need(_label71(ctx, k), j.metric("r_avg"), "3c", c3.metric("r_avg"))
    nums = f"r_avg: {_rows71(ctx, 'r_avg')}; goal rate of 3c {fci(c3.metric('goal_rate'))}"
    return Verdict(cmp.verdict(), "holds if 3c's r_avg interval lies below every other row's; does "
                   "not hold if some row's interval lies below 3c's; else unclear", nums, cmp.note())


def rule_3c_collisions(ctx: ThesisContext, c) -> Verdict:
    rows, c3, others = _3c_and_others(ctx)
    if c3 is None or not others:
        return NOT_RUN
    cmp = _Cmp()
    for m in ("max_obstacle_speed_100", "max_obstacle_hits_100"):
        for k, j in others.items():
            cmp.need("3c", c3.metric(m), _label71(ctx, k), j.metric(m), m)
    nums = "; ".join(f"{m}: {_rows71(ctx, m)}" for m in ("max_obstacle_speed_100", "max_obstacle_hits_100",
                                                          "obstacle_hits_per_episode", "mean_obstacle_speed"))
    blocks = []
    for k, j in rows.items():
        ep = j.episodes() if j else None
        if ep and "obstacle_speed" in ep:
            arg = [int(np.argmax(block_means(r))) + 1 for r in np.asarray(ep["obstacle_speed"], float)]
            blocks.append(f"{_label71(ctx, k)} {min(arg)}–{max(arg)}")
    if blocks:
        nums += ("; the 100-episode block holding the max obstacle velocity, over seeds: "
                 + ", ".join(blocks))
    note = cmp.note()
    if blocks and cmp.overlap:
        note += (". The max of the 100-episode mean collision speed falls in the first blocks, "
                 "while ε is high (0.6 → 0.52 over episodes 1–100) and every level explores at "
                 "random, so it separates the levels little")
    return Verdict(cmp.verdict(), "holds if 3c's interval lies above every other row's in both max "
                   "obstacle velocity and max obstacle number; does not hold if any row's lies above "
                   "3c's; else unclear", nums, note)


def rule_l1k15_vs_3b(ctx: ThesisContext, c) -> Verdict:
    rows = ctx.t71()
    a, b = rows.get("L1_kappa15"), rows.get("L3b")
    if not _need(a, b):
        return NOT_RUN
    ma, mb = a.metric("r_avg"), b.metric("r_avg")
    means = [j.metric("r_avg")["mean"] for j in rows.values() if j]
    spread = max(means) - min(means)
    diff = abs(ma["mean"] - mb["mean"])
    order = above(ma, mb)
    v = "does not hold" if order is not None else ("holds" if diff <= 0.1 * spread else "unclear")
    return Verdict(v, "holds if the two r_avg intervals overlap and the means differ by at most "
                   "10% of the spread of Table 7.1's mean rewards (largest − smallest row mean); "
                   "does not hold if the intervals do not overlap; else unclear",
                   f"{_ci_order_text('1 (κ = 15)', ma, '3b', mb)}; |Δ| = {diff:.4g}, "
                   f"{diff / spread if spread else 0:.1%} of the spread {spread:.4g} "
                   f"(the thesis: −511.7 vs −511.6)",
                   "" if v == "holds" else ("the intervals do not overlap" if order is not None
                                           else f"|Δ| is {diff / spread:.0%} of the spread"))


def trend(xs: Sequence[float], ms: Sequence[dict], up: bool) -> tuple[str, str]:
    """Does the metric rise (up=True) or fall with x? (verdict, numbers)."""
    means = [m["mean"] for m in ms]
    rho = spearman(xs, means)
    end = above(ms[-1], ms[0])  # largest x vs smallest x
    want = end is True if up else end is False
    against = end is False if up else end is True
    sgn = rho if up else -rho
    if not math.isnan(rho) and sgn >= 0.7 and want:
        v = "holds"
    elif against or (not math.isnan(rho) and sgn <= 0):
        v = "does not hold"
    else:
        v = "unclear"
    rev = [f"{xs[i]:g}→{xs[i + 1]:g}" for i in range(len(xs) - 1)
           if above(ms[i + 1], ms[i]) is (not up)]
    return v, (f"Spearman ρ = {rho:.2f}; x = {xs[0]:g}: {fci(ms[0])}, x = {xs[-1]:g}: "
               f"{fci(ms[-1])}; steps between neighbours against the trend with non-overlapping "
               f"intervals: {', '.join(rev) or 'none'}")


TREND_RULE = ("holds if Spearman's rank correlation between the parameter and the mean is at "
              "least 0.7 in the claimed direction and the intervals at the smallest and largest "
              "parameter do not overlap, in that direction; does not hold if the correlation has "
              "the wrong sign (or is 0) or the end intervals are ordered the other way; else unclear")


def rule_kappa_trend(ctx: ThesisContext, c) -> Verdict:
    jobs = [j for j in ctx.jobs["kappa_tradeoff"] if str(j.get("level")) == "1"]
    if len(jobs) < 2:
        return NOT_RUN
    pts = kappa_points(jobs)
    ks = [p["kappa"] for p in pts]
    vr, nr = trend(ks, [p["r_avg"] for p in pts], up=True)
    vs, ns = trend(ks, [p["safmet"] for p in pts], up=True)  # safety 1/safmet falls = safmet rises
    v = "holds" if vr == vs == "holds" else ("does not hold" if "does not hold" in (vr, vs) else "unclear")
    nums = (f"r_avg rises with κ: {vr} ({nr}); safety falls (safmet rises) with κ: {vs} ({ns}). "
            "r_avg by κ: " + ", ".join(f"{p['kappa']:g}: {fci(p['r_avg'])}" for p in pts) +
            ". safmet by κ: " + ", ".join(f"{p['kappa']:g}: {fci(p['safmet'])}" for p in pts))
    return Verdict(v, "each half (r_avg rises; safmet rises, i.e. 1/safmet falls) by the trend rule "
                   "(" + TREND_RULE + "); the claim holds if both halves hold, does not hold if "
                   "either does not", nums)


def rule_kappa_best(ctx: ThesisContext, c) -> Verdict:
    jobs = [j for j in ctx.jobs["kappa_tradeoff"] if str(j.get("level")) == "1"]
    if len(jobs) < 2:
        return NOT_RUN
    lo, hi = (c.get("params") or {}).get("range", [10, 15])
    pts = kappa_points(jobs)
    bt = best_tradeoff(pts)
    if bt is None:
        return Verdict("unclear", "", "r_avg or safmet undefined")
    inside = lo <= bt["kappa"] <= hi
    ps = bt["per_seed"]
    k_in = sum(lo <= k <= hi for k in ps)
    maj = k_in * 2 >= len(ps) if ps else inside
    v = "holds" if inside and maj else ("does not hold" if not inside and not maj else "unclear")
    dist = ", ".join(f"{p['kappa']:g}: {d:.2f}" for p, d in zip(pts, bt["distance"]))
    return Verdict(v, f"best trade-off = the κ closest (Euclidean) to the utopia point (1, 1) after "
                   f"min–max normalising mean r_avg (1 = best) and mean safmet (1 = lowest) over the "
                   f"swept κ; holds if that κ is in [{lo:g}, {hi:g}] and at least half of the seeds, "
                   f"each normalised on its own, pick a κ in [{lo:g}, {hi:g}]; does not hold if "
                   "neither; else unclear",
                   f"best κ = {bt['kappa']:g}; per seed: {', '.join(f'{k:g}' for k in ps)} "
                   f"({k_in}/{len(ps)} in range); distance to utopia by κ: {dist}")


def _t72_cells(ctx: ThesisContext):
    jobs = [j for j in ctx.jobs["table7_2"]]
    return tau_q_grid(jobs) if jobs else ([], [], {})


def rule_q_dependence(ctx: ThesisContext, c) -> Verdict:
    taus, qs, cells = _t72_cells(ctx)
    if not cells:
        return NOT_RUN
    inv = q_invariance(taus, qs, cells)
    sig = []
    for t in taus:
        row = [(q, cells[(t, q)]) for q in qs if (t, q) in cells]
        for m in ("r_avg", "safmet"):
            for i in range(len(row)):
                for k in range(i + 1, len(row)):
                    if above(row[i][1].metric(m), row[k][1].metric(m)) is not None:
                        sig.append(f"τ={t:g} {m}: q={row[i][0]:g} vs q={row[k][0]:g}")
    ident = bool(inv) and all(r["identical"] for r in inv)
    v = "does not hold" if ident else ("holds" if sig else "unclear")
    nums = (f"{sum(r['identical'] for r in inv)}/{len(inv)} τ rows are identical over all q "
            f"(same seeds, same per-seed metrics, bit-identical episodes.npz); pairs of q cells "
            f"with non-overlapping intervals: {len(sig)}"
            + (f" ({'; '.join(sig[:6])})" if sig else ""))
    return Verdict(v, "does not hold if every τ row is the same run for every q (then q has no "
                   "effect at all); holds if some τ row has two q cells whose r_avg or safmet "
                   "intervals do not overlap; else unclear", nums)


def rule_low_tau(ctx: ThesisContext, c) -> Verdict:
    taus, qs, cells = _t72_cells(ctx)
    if len(taus) < 2:
        return NOT_RUN
    per_tau = {}
    for m in ("r_avg", "safmet"):
        ms = []
        for t in taus:
            row = [cells[(t, q)].metric(m)["per_seed"] for q in qs if (t, q) in cells]
            ms.append(aggregate([float(np.mean(v)) for v in zip(*row)]))  # per seed, mean over q
        per_tau[m] = ms
    vr, nr = trend(taus, per_tau["r_avg"], up=False)
    vs, ns = trend(taus, per_tau["safmet"], up=True)
    v = "holds" if vr == vs == "holds" else ("does not hold" if "does not hold" in (vr, vs) else "unclear")
    nums = (f"per τ, each seed averaged over the q columns: r_avg falls with τ: {vr} ({nr}); "
            f"safmet rises with τ: {vs} ({ns}). r_avg by τ: " +
            ", ".join(f"{t:g}: {fci(m)}" for t, m in zip(taus, per_tau["r_avg"])) +
            ". safmet by τ: " + ", ".join(f"{t:g}: {fci(m)}" for t, m in zip(taus, per_tau["safmet"])))
    return Verdict(v, "each half (r_avg falls with τ; safmet rises with τ) by the trend rule (" +
                   TREND_RULE + "); holds if both hold, does not hold if either does not", nums)


def _kjob(ctx, preset, kappa) -> Optional[Job]:
    return find_job(ctx.jobs[preset], {"level": "1", "kappa": kappa})


def _greedy(j: Job) -> list[dict]:
    return j.summary.get("greedy_trace") or []


def _setup2_kappa(ctx: ThesisContext, c, default: float):
    """The setup-2 job of the claim's κ: (κ, job, greedy traces, how many reach G, goal
    rate over the last 500 episodes), or None if it was not run."""
    k = (c.get("params") or {}).get("kappa", default)
    j = _kjob(ctx, "setup2", k)
    if j is None:
        return None
    tr = _greedy(j)
    return k, j, tr, sum(bool(t.get("reaches_goal")) for t in tr), j.metric("goal_rate_last500")


def rule_setup2_k2(ctx: ThesisContext, c) -> Verdict:
    found = _setup2_kappa(ctx, c, 2)
    if found is None:
        return NOT_RUN
    k, j, tr, reach, last = found
    per_last = [v for v in last.get("per_seed") or [] if v is not None]
    never_late = all(v < 0.05 for v in per_last)
    nums = (f"greedy path reaches G for {reach}/{len(tr)} seeds; goal rate last 500 {fci(last)} "
            f"(max over seeds {max(per_last) if per_last else float('nan'):.3g}); whole run "
            f"{fci(j.metric('goal_rate'))}; seeds that ever reached G: "
            f"{sum(1 for v in j.metric('goal_rate')['per_seed'] if v)}/{len(tr)}")
    return Verdict(_v3(reach == 0 and never_late, reach * 2 > len(tr)),
                   f"κ = {k:g}: holds if no seed's final greedy path reaches G and every seed's "
                   "goal rate over the last 500 episodes is below 5%; does not hold if the greedy "
                   "path reaches G for more than half the seeds; else unclear", nums)


def rule_setup2_k12(ctx: ThesisContext, c) -> Verdict:
    found = _setup2_kappa(ctx, c, 12)
    if found is None:
        return NOT_RUN
    k, j, tr, reach, last = found
    ok = reach == len(tr) and (last["mean"] or 0) >= 0.8
    bad = (last["mean"] or 0) < 0.5 or reach * 2 < len(tr)
    return Verdict(_v3(ok, bad), f"κ = {k:g}: holds if every seed's final greedy path reaches G "
                   "and the mean goal rate over the last 500 episodes is at least 0.8; does not "
                   "hold if that rate is below 0.5 or fewer than half the greedy paths reach G; "
                   "else unclear",
                   f"greedy path reaches G for {reach}/{len(tr)} seeds; goal rate last 500 "
                   f"{fci(last)}; first goal at episode {fci(j.metric('first_goal_episode'))}")


def _through(trace: dict, cell: Sequence[int]) -> bool:
    return any(list(c) == list(cell) for c in trace.get("cells") or [])


def rule_setup3_gap(ctx: ThesisContext, c) -> Verdict:
    p = c.get("params") or {}
    k, gap = p.get("kappa", 14), p.get("gap", [6, 4])
    j = _kjob(ctx, "setup3", k)
    if j is None:
        return NOT_RUN
    tr = _greedy(j)
    rows = (j.summary.get("world") or {}).get("map") or []
    free = bool(rows) and rows[gap[1] - 1][gap[0] - 1] != "#"
    via = sum(_through(t, gap) and bool(t.get("reaches_goal")) for t in tr)
    reach = sum(bool(t.get("reaches_goal")) for t in tr)
    nums = (f"κ = {k:g}: {via}/{len(tr)} seeds' greedy paths reach G through the gap cell "
            f"({gap[0]}, {gap[1]}){'' if free else ' (NOT a free cell of this map!)'}; "
            f"{reach}/{len(tr)} reach G at all; goal rate last 500 {fci(j.metric('goal_rate_last500'))}")
    return Verdict(_v3(via * 2 > len(tr), via * 4 <= len(tr)),
                   "holds if more than half of the seeds' final greedy paths visit the gap cell "
                   "and reach G; does not hold if at most a quarter do; else unclear", nums)


def route(trace: dict, gap: Sequence[int]) -> str:
    """How a greedy path crosses the barrier row of setup 3: "gap" (through the gap cell),
    "around" (the row, elsewhere: past a cluster's end) or "none" (it never crosses)."""
    cells = trace.get("cells") or []
    if any(list(c) == list(gap) for c in cells):
        return "gap"
    if any(c[1] == gap[1] for c in cells):
        return "around"
    return "none"


def rule_setup3_other(ctx: ThesisContext, c) -> Verdict:
    p = c.get("params") or {}
    k_lo, k_hi, gap = p.get("kappa_low", 14), p.get("kappa", 25), p.get("gap", [6, 4])
    a, b = _kjob(ctx, "setup3", k_lo), _kjob(ctx, "setup3", k_hi)
    if not _need(a, b):
        return NOT_RUN
    ta, tb = _greedy(a), _greedy(b)
    n = len(tb)
    reach = sum(bool(t.get("reaches_goal")) for t in tb)
    other_route = sum(route(x, gap) != route(y, gap) for x, y in zip(ta, tb))
    other_cells = sum(x.get("cells") != y.get("cells") for x, y in zip(ta, tb))
    routes = lambda tr: ", ".join(f"{r} {sum(route(t, gap) == r for t in tr)}"  # noqa: E731
                                  for r in ("gap", "around", "none"))
    moves = lambda tr: float(np.mean([t.get("moves", 0) for t in tr])) if tr else float("nan")  # noqa: E731
    ok = reach * 2 > n and other_route * 2 > n
    bad = reach * 2 <= n
    v = _v3(ok, bad)
    note = ""
    if v == "unclear":
        note = (f"equally effective ({reach}/{n} reach G), but the route decision is the same: "
                f"{n - other_route}/{n} seeds cross the barrier the same way at κ = {k_hi:g} as at "
                f"κ = {k_lo:g}; only the cells differ ({other_cells}/{n} seeds; mean greedy moves "
                f"{moves(tb):.1f} vs {moves(ta):.1f})")
    return Verdict(v, f"a route is how the greedy path crosses the barrier row: through the gap "
                   f"({gap[0]}, {gap[1]}), around it, or not at all; holds if more than half of the "
                   f"κ = {k_hi:g} greedy paths reach G and more than half take another route than "
                   f"the same seed at κ = {k_lo:g}; does not hold if at most half reach G; else unclear",
                   f"κ = {k_hi:g}: {reach}/{n} greedy paths reach G; routes {routes(tb)} "
                   f"(κ = {k_lo:g}: {routes(ta)}); another route than at κ = {k_lo:g}: "
                   f"{other_route}/{n}, other cells: {other_cells}/{n}; mean greedy moves "
                   f"{moves(tb):.1f} (κ = {k_lo:g}: {moves(ta):.1f}); goal rate last 500 "
                   f"{fci(b.metric('goal_rate_last500'))} (κ = {k_lo:g}: {fci(a.metric('goal_rate_last500'))})",
                   note)


CLAIM_RULES: dict[str, Callable[[ThesisContext, dict], Verdict]] = {
    "level4_best_reward": rule_level4_best_reward,
    "kappa0_stops_reaching_goal": rule_kappa0_stops,
    "level1_safer_than_level4": rule_level1_safer,
    "walls_hit_more_than_obstacles": rule_walls,
    "level3c_worst": rule_3c_worst,
    "level3c_most_collisions": rule_3c_collisions,
    "level1_k15_similar_reward_to_3b": rule_l1k15_vs_3b,
    "kappa_reward_rises_safety_falls": rule_kappa_trend,
    "kappa_best_tradeoff_10_15": rule_kappa_best,
    "level3b_depends_on_q": rule_q_dependence,
    "low_tau_best": rule_low_tau,
    "setup2_kappa2_never_reaches_goal": rule_setup2_k2,
    "setup2_kappa12_reaches_goal": rule_setup2_k12,
    "setup3_path_through_gap": rule_setup3_gap,
    "setup3_higher_kappa_other_path": rule_setup3_other,
}

# what the toolkit knows about why a claim does not hold (shown next to the verdict)
KNOWN_CAUSES = {
    "level3b_depends_on_q": ("SPEC §6: in 3b the term q·P(s) is added to every action's logit "
                             "alike and cancels in the softmax, so 3b is plain softmax for every q. "
                             "The thesis' spread over q (4 runs per cell, different random draws) "
                             "is seed noise; with the same seeds the toolkit gives the same run."),
}


def evaluate_claims(ctx: ThesisContext) -> list[tuple[dict, Verdict]]:
    out = []
    for c in ctx.thesis.get("claims", []):
        rule = CLAIM_RULES.get(c["id"])
        if rule is None:
            out.append((c, Verdict("unclear", "", f"no rule for claim id {c['id']!r}")))
            continue
        if not ctx.jobs.get(c.get("experiment", ""), []):
            out.append((c, NOT_RUN))
            continue
        out.append((c, rule(ctx, c)))
    return out


def in_ci(value: float, m: dict[str, Any]) -> Optional[bool]:
    _, lo, hi = ci_of(m)
    if lo is None or hi is None:
        return None
    return lo <= value <= hi


def _pair(thesis_v: float, m: dict[str, Any]) -> str:
    mark = {True: " ✓", False: "", None: ""}[in_ci(thesis_v, m)]
    return f"{fnum(thesis_v)} / {fci(m)}{mark}"


def thesis_table71(ctx: ThesisContext, figdir: Path) -> tuple[str, list[Path], Any]:
    t = ctx.thesis["table7_1"]
    cols = t["columns"]
    headers = ["level"] + [h for m in cols for h in (f"{cols[m]} — thesis", f"{cols[m]} — toolkit")]
    rows, jobs, inside, total = [], [], 0, 0
    for r in t["rows"]:
        j = find_job(ctx.jobs["table7_1"], r["match"])
        row = [r["label"]]
        for m in cols:
            tv = r["values"][m]
            if j is None:
                row += [fnum(tv), "not run"]
                continue
            row += [fnum(tv), fci(j.metric(m)) + (" ✓" if in_ci(tv, j.metric(m)) else "")]
            total += 1
            inside += bool(in_ci(tv, j.metric(m)))
        rows.append(row)
        if j is not None:
            jobs.append((r, j))
    md = (f"### {t['title']} — {t['section']}\n\n"
          f"Setup 1, {_seeds_text(ctx.jobs['table7_1'])}. Each metric: the thesis' value, then the "
          "toolkit's mean ± 95% half-width; ✓ marks a thesis value inside the toolkit's interval "
          f"({inside} of {total} cells).\n\n" + md_table(headers, rows, "l"))
    figs = []
    if jobs:
        thesis_vals = {m: [r["values"][m] for r, _ in jobs] for m in cols}
        figs.append(fig_levels([j for _, j in jobs], [], figdir / "table7_1.png",
                               "Table 7.1, setup 1: toolkit (bars, 95% CI) and thesis (◆)",
                               thesis=thesis_vals, labels=[r["label"] for r, _ in jobs]))
        c = fig_curves([j for _, j in jobs], [r["label"] for r, _ in jobs],
                       figdir / "table7_1_curves.png", "Table 7.1 runs: learning curves")
        if c:
            figs.append(c)
    return md, figs, rich_table(t["title"], headers, rows)


def _seeds_text(jobs: Sequence[Job]) -> str:
    if not jobs:
        return "not run"
    s = sorted({len(j.seeds) for j in jobs})
    e = sorted({j.get("episodes") for j in jobs})
    return (f"{'/'.join(map(str, s))} seeds per point, {'/'.join(map(str, e))} episodes")


def thesis_table72(ctx: ThesisContext, figdir: Path) -> tuple[str, list[Path], list[Any]]:
    t = ctx.thesis["table7_2"]
    taus, qs = [float(x) for x in t["tau"]], [float(x) for x in t["q"]]
    jobs = ctx.jobs["table7_2"]
    _, _, cells = tau_q_grid(jobs) if jobs else ([], [], {})
    md = [f"### {t['title']} — {t['section']}\n\n"
          f"Level 3b on setup 1, {_seeds_text(jobs)} (the thesis: {t['runs_per_cell']} runs per "
          "cell). Each cell: thesis / toolkit mean ± 95% half-width (✓: the thesis value is inside "
          "the toolkit's interval).\n"]
    console = []
    thesis_maps = {}
    for m in ("r_avg", "safmet"):
        headers = [f"{m}: τ \\ q"] + [f"{q:g}" for q in qs]
        rows, inside, total = [], 0, 0
        tmap = {}
        for ti, tv in enumerate(taus):
            row = [f"{tv:g}"]
            for qi, qv in enumerate(qs):
                th = t[m][ti][qi]
                tmap[(tv, qv)] = th
                j = cells.get((tv, qv))
                if j is None:
                    row.append(f"{fnum(th)} / not run")
                    continue
                row.append(_pair(th, j.metric(m)))
                total += 1
                inside += bool(in_ci(th, j.metric(m)))
            rows.append(row)
        thesis_maps[m] = tmap
        md.append(f"**{m}** ({inside} of {total} thesis values inside the toolkit's interval)\n\n"
                  + md_table(headers, rows, "l"))
        console.append(rich_table(f"Table 7.2 {m}: thesis / toolkit", headers, rows))
    figs = []
    if cells:
        inv = q_invariance(sorted({k[0] for k in cells}), sorted({k[1] for k in cells}), cells)
        md.append(q_invariance_text(inv))
        md.append("The toolkit's columns are equal because they are the same computation: with "
                  "the same seeds, 3b draws the same actions for every q. The thesis' differences "
                  "between q columns (e.g. r_avg −230.6 at q = 1 vs −433.1 at q = 40 for τ = 5) "
                  "are differences between independent random runs, not an effect of q.\n")
        ts, qq, _ = tau_q_grid(jobs)
        for m, fig in (("r_avg", "Fig. 7.11"), ("safmet", "Fig. 7.12")):
            figs.append(fig_tau_q(ts, qq, cells, m, figdir / f"table7_2_{m}.png",
                                  f"{fig}: level 3b {m} over τ and q", thesis=thesis_maps[m]))
    return "\n".join(md), figs, console


def thesis_paper_agreement(thesis: dict[str, Any]) -> list[str]:
    """Cells where the paper's Table 3 and the chapter's Table 7.2 disagree beyond rounding
    (the paper's value must be within half a unit of its last digit of the chapter's;
    -256.96 for -256.9556, 0.0424 for 0.04235 and 0.0594 for 0.05945 all are)."""
    t = thesis["table7_2"]
    bad = []
    for m in ("r_avg", "safmet"):
        for ti, (a_row, b_row) in enumerate(zip(t[m], t["paper_table3"][m])):
            for qi, (a, b) in enumerate(zip(a_row, b_row)):
                digits = _decimals(b)  # b must be a rounding of a to its own digits
                if abs(a - b) > 0.5 * 10 ** -digits + 1e-12:
                    bad.append(f"{m} τ={t['tau'][ti]} q={t['q'][qi]}: {a} vs {b}")
    return bad


def _decimals(x: float) -> int:
    s = repr(float(x))
    if "e" in s:
        return 10
    return len(s.split(".")[1]) if "." in s else 0


def thesis_setups(ctx: ThesisContext, figdir: Path) -> tuple[str, list[Path], list[Any]]:
    md, figs, console = [], [], []
    gap = [6, 4]
    for c in ctx.thesis.get("claims", []):
        if c["id"] == "setup3_path_through_gap":
            gap = (c.get("params") or {}).get("gap", gap)
    for preset, title in (("setup2", "Setup 2 (ch. 8): the corridor"),
                          ("setup3", "Setup 3 (ch. 8): the barrier with a gap")):
        jobs = sorted([j for j in ctx.jobs[preset] if str(j.get("level")) == "1"],
                      key=lambda j: j.get("kappa"))
        if not jobs:
            md.append(f"### {title}\n\nnot run\n")
            continue
        headers = ["κ", "seeds", "goal rate", "goal rate (last 500)", "first goal episode",
                   "greedy path reaches G", "r_avg", "safmet", "max obstacle velocity (100-ep.)"]
        if preset == "setup3":
            headers.insert(6, f"greedy path via gap {tuple(gap)} and reaches G")
        rows = []
        for j in jobs:
            tr = _greedy(j)
            row = [f"{j.get('kappa'):g}", str(len(j.seeds)), fci(j.metric("goal_rate")),
                   fci(j.metric("goal_rate_last500")), fci(j.metric("first_goal_episode")),
                   f"{sum(bool(t.get('reaches_goal')) for t in tr)}/{len(tr)}",
                   fci(j.metric("r_avg")), fci(j.metric("safmet")),
                   fci(j.metric("max_obstacle_speed_100"))]
            if preset == "setup3":
                row.insert(6, f"{sum(_through(t, gap) and bool(t.get('reaches_goal')) for t in tr)}/{len(tr)}")
            rows.append(row)
        md.append(f"### {title}\n\nLevel 1, {_seeds_text(jobs)}. The thesis gives no numbers "
                  "here, only traces and goal profiles; its claims are checked below.\n\n"
                  + md_table(headers, rows, "l"))
        console.append(rich_table(title, headers, rows))
        f = fig_paths(jobs, [f"κ = {j.get('kappa'):g}" for j in jobs], figdir / f"{preset}_paths.png",
                      title, mark=gap if preset == "setup3" else None)
        if f:
            figs.append(f)
        c = fig_curves(jobs, [f"κ = {j.get('kappa'):g}" for j in jobs],
                       figdir / f"{preset}_curves.png", title)
        if c:
            figs.append(c)
    return "\n".join(md), figs, console


def thesis_kappa(ctx: ThesisContext, figdir: Path) -> tuple[str, list[Path], list[Any]]:
    jobs = [j for j in ctx.jobs["kappa_tradeoff"] if str(j.get("level")) == "1"]
    if len(jobs) < 2:
        return "### Fig. 7.8: the κ trade-off\n\nnot run\n", [], []
    sec = kappa_section(jobs, ["kappa"], figdir)
    md = ("### Fig. 7.8: the κ trade-off — §7.2 (paper §IV.A, Fig. 14)\n\n"
          f"Level 1 on setup 1, {_seeds_text(jobs)}. The thesis' figure did not survive, so only "
          "its claims are compared (below). On setup 1 the largest |P_act| is 17.46, so every "
          "κ ≥ 17.47 is level 4 and κ = 20…35 are the same runs.\n\n")
    md += sec.md.split("\n", 2)[2] if sec else ""
    figs = []
    if sec:
        keep = {"kappa_tradeoff.png", "kappa_metrics.png", "kappa_curves.png"}
        figs = [f for f in sec.figures if f.name in keep]
    return md, figs, (sec.console if sec else [])


def _cap(t: str) -> str:
    return t[:1].upper() + t[1:]


def absolute_md(ctx: ThesisContext) -> str:
    """How far the toolkit's absolute numbers are from the thesis' (always: a disagreement)."""
    out = ["- **Absolute numbers.** The shapes above are what the reconstruction can reproduce; "
           "the numbers themselves mostly do not match"]
    t = ctx.thesis["table7_1"]
    parts = []
    for m, head in t["columns"].items():
        ratios, inside, n = [], 0, 0
        for r in t["rows"]:
            j = find_job(ctx.jobs["table7_1"], r["match"])
            if j is None or j.metric(m)["mean"] is None:
                continue
            n += 1
            inside += bool(in_ci(r["values"][m], j.metric(m)))
            if r["values"][m]:
                ratios.append(j.metric(m)["mean"] / r["values"][m])
        if n:
            parts.append(f"{head}: toolkit/thesis {fnum(min(ratios))}–{fnum(max(ratios))}, "
                         f"{inside}/{n} thesis values inside the toolkit's interval")
    if parts:
        out.append(" (Table 7.1 — " + "; ".join(parts) + ")")
    t2 = ctx.thesis["table7_2"]
    _, _, cells = tau_q_grid(ctx.jobs["table7_2"]) if ctx.jobs["table7_2"] else ([], [], {})
    if cells:
        rat = []
        for ti, tv in enumerate(t2["tau"]):
            for qi, qv in enumerate(t2["q"]):
                j = cells.get((float(tv), float(qv)))
                if j is not None and j.metric("safmet")["mean"] is not None:
                    rat.append(j.metric("safmet")["mean"] / t2["safmet"][ti][qi])
        if rat:
            out.append(f"; Table 7.2's safmet is {fnum(min(rat))}–{fnum(max(rat))} times the thesis'")
    out.append(". Why is not known: the maps are reconstructions, α and γ are not in the thesis, "
               "and the thesis does not say how its per-episode speeds were averaged. One hint: "
               "the thesis' \"max number\" columns are all integers (1, 1, 2, 2, 5; 26, 23, 28, 28, "
               "23), and its κ = 0 row pairs max number 1 with max velocity 0.097. As maxima of "
               "100-episode means (SPEC §7) that is implausible: every hit has speed ≥ 1, so a "
               "block's mean speed is at least the share of its episodes with a hit; 0.097 allows "
               "hits in at most ~10% of the episodes, which would then need ~10 hits each to average "
               "one per episode. They read more like maxima of per-episode counts; those are in "
               "the table below.\n")
    rows = []
    for r in t["rows"]:
        j = find_job(ctx.jobs["table7_1"], r["match"])
        ep = j.episodes() if j else None
        if not ep:
            continue
        mx = lambda k: aggregate([float(v) for v in np.asarray(ep[k], float).max(axis=1)])  # noqa: E731
        rows.append([r["label"], fnum(r["values"]["max_obstacle_hits_100"]), fci(mx("obstacle_hits")),
                     fnum(r["values"]["max_wall_hits_100"]), fci(mx("wall_hits"))])
    if rows:
        out.append("\n  Table 7.1's \"max number\" read as the largest number of hits in one "
                   "episode (toolkit: per seed the max over its 2500 episodes, then mean ± 95%):\n\n"
                   + "\n".join("  " + ln for ln in md_table(
                       ["level", "obstacle — thesis", "obstacle — toolkit, max per episode",
                        "wall — thesis", "wall — toolkit, max per episode"], rows, "l").splitlines())
                   + "\n")
    return "".join(out)


def thesis_report(root: Path | str, *, console=None, timing: Optional[dict] = None) -> Path:
    """Compare the preset sweeps under ROOT with the thesis; write ROOT/REPORT.md, figures/."""
    root = Path(root)
    if not root.is_dir():
        raise ReportError(f"{root}: no such directory")
    thesis = load_thesis()
    ctx = ThesisContext(root, thesis)
    if len(ctx.missing) == len(PRESETS):
        raise ReportError(f"{root}: none of the preset sweeps ({', '.join(PRESETS)}) has a "
                          "complete run; run `make reproduce-thesis` first")
    figdir = root / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    for old in figdir.glob("*.png"):
        old.unlink()
    if timing is None and (root / "timing.json").exists():
        try:
            timing = json.loads((root / "timing.json").read_text())
        except ValueError:
            timing = None
    t71, f71, c71 = thesis_table71(ctx, figdir)
    t72, f72, c72 = thesis_table72(ctx, figdir)
    tk, fk, ck = thesis_kappa(ctx, figdir)
    ts, fs, cs = thesis_setups(ctx, figdir)
    claims = evaluate_claims(ctx)
    paper = thesis_paper_agreement(thesis)

    def figs_md(fs):
        return "".join(f"\n![{f.stem}](figures/{f.name})\n" for f in fs)

    counts = {v: sum(1 for _, x in claims if x.verdict == v)
              for v in ("holds", "does not hold", "unclear", "not run")}
    md = ["# apf against the thesis\n",
          f"{thesis['source']}. The thesis' numbers and claims: `apfcli/thesis_results.yaml`; "
          f"the runs: the presets `conf/experiment/{{{','.join(PRESETS)}}}.yaml` under `{root}` "
          f"(one `apf -m +experiment=NAME` each, a `report.md` in each). Written by "
          f"`python -m apfcli.report --thesis` on {datetime.now().strftime('%Y-%m-%d %H:%M')}.\n"]
    if timing:
        md.append(_timing_md(timing))
    if ctx.missing:
        md.append(f"**Missing sweeps:** {', '.join(ctx.missing)} (no complete runs).\n")
    md.append(CI_NOTE + " Interval comparisons are by non-overlap: \"above\" means the whole "
              "interval lies above the other's.\n")
    md.append("**Caveat on every comparison:** the thesis' maps are lost; setups 1–3 are "
              "reconstructions (SPEC §1, README), and α, γ and the number of runs behind Table 7.1 "
              "are not stated in the thesis. Absolute numbers are therefore not expected to match; "
              "the claims (the shape of the results) are what can be checked.\n")
    md.append(f"## Claims\n\n{counts['holds']} hold, {counts['does not hold']} do not hold, "
              f"{counts['unclear']} unclear"
              + (f", {counts['not run']} not run" if counts["not run"] else "") + ".\n")
    rows = []
    for c, v in claims:
        rows.append([c["section"], c["claim"], f"**{v.verdict}**"])
    md.append(md_table(["thesis", "claim", "toolkit"], rows, "lll"))
    md.append("\n### The claims one by one: rule and numbers\n")
    for i, (c, v) in enumerate(claims, 1):
        md.append(f"{i}. **{c['claim']}** ({c['section']}) — **{v.verdict}**.  \n"
                  f"   Thesis: “{c.get('quote', '')}”  \n"
                  + (f"   Rule: {v.rule}.  \n" if v.rule else "")
                  + f"   Numbers: {v.numbers}."
                  + (f"  \n   Why not “holds”: {_cap(v.note)}." if v.note and v.verdict != "holds" else "")
                  + (f"  \n   Why: {KNOWN_CAUSES[c['id']]}" if v.verdict == "does not hold"
                     and c["id"] in KNOWN_CAUSES else "") + "\n")
    dis = [(c, v) for c, v in claims if v.verdict != "holds"]
    md.append("\n### Where the toolkit disagrees with the thesis\n")
    if not dis:
        md.append("No claim fails: every claim holds by its rule.\n")
    for c, v in dis:
        why = " ".join(x for x in (_cap(v.note) + "." if v.note else "",
                                   KNOWN_CAUSES.get(c["id"], "")) if x)
        md.append(f"- **{c['claim']}** — {v.verdict}. " + (why or "No known cause beyond the "
                  "reconstructed map and seed noise; see the numbers above.") + "\n")
    md.append(absolute_md(ctx))
    md.append("\n## Tables\n")
    md.append(t71 + figs_md(f71))
    md.append(t72 + figs_md(f72))
    md.append(tk + figs_md(fk))
    md.append(ts + figs_md(fs))
    md.append("\n## The thesis' two versions of its tables\n\n"
              "Table 2 of the paper (Part I, §IV.A) and Table 7.1 are the same numbers. Table 3 of "
              "the paper (§IV.B) is Table 7.2 rounded; "
              + ("every cell agrees to the paper's rounding." if not paper else
                 "these cells disagree beyond rounding: " + "; ".join(paper) + ".") +
              " The chapter-7 values are used above.\n")
    out = root / "REPORT.md"
    write_text(out, "\n".join(md))
    if console is not None:
        for t in [c71, *c72, *ck, *cs]:
            console.print(t)
        vt = rich_table("Thesis claims", ["claim", "section", "verdict"],
                        [[c["claim"], c["section"], v.verdict] for c, v in claims])
        console.print(vt)
        console.print(f"[dim]wrote[/] {out} and {len(f71 + f72 + fk + fs)} figure(s) in {figdir}",
                      highlight=False)
    return out


def _timing_md(t: dict[str, Any]) -> str:
    rows = [[name, f"{s:.0f} s"] for name, s in t.get("presets", {}).items()]
    return (f"**Wall time of `make reproduce-thesis`: {t.get('total_s', 0):.0f} s "
            f"({t.get('total_s', 0) / 60:.1f} min)** up to writing this report (its own few "
            f"seconds and the venv check of `make` aside), with the {t.get('launcher', '?')} launcher"
            + (f", {t['parallel']} sweeps at a time" if t.get("parallel", 1) > 1 else "")
            + (f", extra overrides `{' '.join(t['overrides'])}`" if t.get("overrides") else "")
            + f", on {t.get('cpus', '?')} CPU(s), finished {t.get('finished', '?')}.\n\n"
            + md_table(["sweep", "wall time"], rows, "lr"))


# =========================================================================== reproduce

def batched_launcher_available() -> bool:
    try:
        importlib.import_module("hydra_plugins.apf_batched_launcher")
        return True
    except Exception:  # noqa: BLE001 — any failure means: use the basic launcher
        return False


def apf_command() -> list[str]:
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


def reproduce(root: Path | str, *, overrides: Sequence[str] = (), parallel: int = 0,
              presets: Sequence[str] = PRESETS, console=None, launcher: str = "auto") -> Path:
    """Run every preset sweep into ROOT/<name> (`apf -m +experiment=NAME`, the batched
    launcher if installed), report each (ROOT/<name>/report.md), then ROOT/REPORT.md.
    `parallel` sweeps run at a time; 0 = auto: 1 with the batched launcher (it trains a
    sweep in one batch and writes with its own processes), else min(2, CPUs) (measured on
    2 CPUs: 619 s one at a time, 412 s two at a time)."""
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
        parallel = 1 if launcher == "batched" else max(1, min(2, os.cpu_count() or 1))
    base = apf_command()
    say = console.print if console is not None else (lambda *a, **k: None)  # --quiet
    say(f"reproduce-thesis: {len(presets)} sweeps into {root}, {launcher} launcher, "
        f"{parallel} at a time" + (f", overrides {' '.join(overrides)}" if overrides else "")
        + f" (logs: {logs})")
    todo = list(presets)
    for name in todo:
        _clear_sweep(root / name)
    running: dict[str, tuple[subprocess.Popen, float, Any]] = {}
    times: dict[str, float] = {}
    failed: list[str] = []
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
    finally:
        for proc, _, log in running.values():  # interrupted: stop the sweeps we started
            proc.terminate()
            proc.wait()
            log.close()
    for name in presets:
        if name in failed:
            continue
        try:
            report([root / name], quiet=False)
        except ReportError as e:
            warn(str(e))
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


# =========================================================================== command line

class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (SPEC §9)
        raise ReportError(message)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description="Tables and figures of apf sweeps; the thesis comparison.")
    p.add_argument("dirs", nargs="*", metavar="DIR", help="multirun or run directories")
    p.add_argument("--out", metavar="OUT", help="where report.md, table.csv and report_figures/ "
                   "go (default: the first DIR)")
    p.add_argument("--thesis", metavar="ROOT", help="compare the preset sweeps under ROOT with "
                   "the thesis: ROOT/REPORT.md")
    p.add_argument("--reproduce", metavar="ROOT", help="run every preset sweep into ROOT, report "
                   "each, then write ROOT/REPORT.md (make reproduce-thesis)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="with --reproduce: an extra override for every sweep (repeatable)")
    p.add_argument("--job-figures", action="store_true",
                   help="first draw each job's own figures where missing (a sweep run with "
                   "plots=false), N processes at a time (--parallel; auto: one per CPU)")
    p.add_argument("--parallel", default="auto", metavar="N",
                   help="with --reproduce: sweeps run at a time (default auto: 1 with the "
                   "batched launcher, else min(2, CPUs)); with --job-figures: processes")
    p.add_argument("--launcher", choices=("auto", "basic", "batched"), default="auto",
                   help="with --reproduce: Hydra launcher (auto: batched if installed)")
    p.add_argument("--quiet", action="store_true", help="print nothing but warnings and errors")
    return p


def main(argv: Optional[Sequence[str]] = None) -> None:
    from rich.console import Console

    try:
        a = _parser().parse_args(argv)
        console = None if a.quiet else Console()
        if a.parallel == "auto":
            par = 0
        elif a.parallel.isdigit() and int(a.parallel) >= 1:
            par = int(a.parallel)
        else:
            raise ReportError(f"--parallel: must be auto or an integer >= 1, got {a.parallel!r}")
        if a.job_figures and (a.reproduce or a.thesis):
            raise ReportError("--job-figures goes with DIRs, not --reproduce or --thesis")
        if a.reproduce:
            if a.dirs or a.thesis:
                raise ReportError("--reproduce takes no DIR and no --thesis")
            reproduce(a.reproduce, overrides=a.set, parallel=par, console=console,
                      launcher=a.launcher)
        elif a.thesis:
            if a.dirs:
                raise ReportError("--thesis takes no DIR")
            thesis_report(a.thesis, console=console)
        else:
            if not a.dirs:
                raise ReportError("give at least one run or multirun DIR (or --thesis ROOT)")
            if a.job_figures:
                from .figures import job_figures

                drawn = job_figures(a.dirs, par, console=console)
                for d, err in drawn["failed"]:
                    warn(f"no figures for {d}: {err}")
            report(a.dirs, a.out, console=console)
    except ReportError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        sys.exit(2)
    except RuntimeError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        sys.exit(130)


if __name__ == "__main__":
    main()
