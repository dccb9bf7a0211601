"""Pareto fronts of (r_avg, safmet): what a multi-objective tuner found against a grid sweep.

    python -m apfcli.report.pareto OPTUNA_DIR GRID_DIR [--out pareto.png]

OPTUNA_DIR is the sweep directory of `apf -m +experiment=tune_level1` (or tune_level3):
one job directory per trial plus `optimization_results.yaml`; GRID_DIR a plain sweep such
as `apf -m +experiment=kappa_tradeoff`. Every job's `summary.json` (complete ones only,
`apfcli.run.rundir.read_summary`) gives a point (r_avg, safmet) = the means over its seeds,
the objectives `apf` returns to the sweeper (maximise r_avg, Eq. 7.4; minimise safmet,
Eq. 7.5). The figure follows thesis Fig. 7.8 as kappa_tradeoff.png does: r_avg (y) against
1/safmet (x), so up and right is better on both axes; a run without obstacle hits
(safmet = 0) is drawn on a dotted line at the right.

`pareto_front(points)` is the plain dominance test, usable on any table of results.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..run.rundir import SUMMARY, read_summary
from ..run.verify import verify_run

OBJECTIVES = ("r_avg", "safmet")
DIRECTIONS = ("maximize", "minimize")


def pareto_front(points, directions: Sequence[str] = DIRECTIONS) -> np.ndarray:
    """Mask of the non-dominated rows of `points` (N, M), one column per objective.

    Row i is dominated if some row j is at least as good in every objective and strictly
    better in one ("maximize" / "minimize" per column; default (r_avg ↑, safmet ↓)). Equal
    rows do not dominate each other, so duplicates on the front are all kept; a row with a
    NaN is never on the front and dominates nothing.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2:
        raise ValueError(f"points must be (N, M), got shape {p.shape}")
    if len(directions) != p.shape[1]:
        raise ValueError(f"{p.shape[1]} objectives but {len(directions)} directions")
    sign = []
    for d in directions:
        if d not in ("maximize", "minimize"):
            raise ValueError(f"direction must be maximize or minimize, got {d!r}")
        sign.append(1.0 if d == "maximize" else -1.0)
    g = p * np.array(sign)  # larger is better in every column
    ok = ~np.isnan(g).any(axis=1)
    mask = ok.copy()
    gv = g[ok]
    idx = np.flatnonzero(ok)
    for k, i in enumerate(idx):  # O(N^2 M): sweeps are hundreds of points, not millions
        ge = (gv >= gv[k]).all(axis=1)
        gt = (gv > gv[k]).any(axis=1)
        if (ge & gt).any():
            mask[i] = False
    return mask


# --------------------------------------------------------------------------- sweeps

@dataclass
class SweepPoints:
    """The complete jobs of one sweep directory."""

    directory: Path
    jobs: list[str] = field(default_factory=list)  # job directory, relative to the sweep
    labels: list[str] = field(default_factory=list)  # the overrides that differ between jobs
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (N, 2) r_avg, safmet
    front: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))

    def __len__(self) -> int:
        return len(self.jobs)


def _overrides(job: Path) -> list[str]:
    p = job / ".hydra" / "overrides.yaml"
    if not p.is_file():
        return []
    from omegaconf import OmegaConf

    return [str(o) for o in OmegaConf.load(p)]


def _short(v: str) -> str:
    try:
        f = float(v)
    except ValueError:
        return v
    return f"{f:.3g}"


def read_sweep(directory: str | Path) -> SweepPoints:
    """Every complete job under `directory` (any depth, .submitit/ skipped)."""
    d = Path(directory)
    if not d.is_dir():
        raise FileNotFoundError(f"{d}: not a directory")
    jobs, points, ovs = [], [], []
    for s in sorted(d.rglob(SUMMARY), key=lambda p: _job_key(p.parent.relative_to(d))):
        if any(part.startswith(".") for part in s.parent.relative_to(d).parts):
            continue
        if read_summary(s) is None:
            continue
        summ = verify_run(s.parent)  # UnverifiedRun (a ValueError): one line, no point
        m = summ["metrics"]
        jobs.append(str(s.parent.relative_to(d)))
        points.append((float(m["r_avg"]["mean"]), float(m["safmet"]["mean"])))
        ovs.append(_overrides(s.parent))
    pts = np.array(points, dtype=float).reshape(-1, 2)
    # label each job by what varies across the sweep (the swept overrides)
    keyed = [dict(o.split("=", 1) for o in ov if "=" in o) for ov in ovs]
    keys = sorted({k for kv in keyed for k in kv})
    varying = [k for k in keys if len({kv.get(k) for kv in keyed}) > 1]
    labels = [", ".join(f"{k.lstrip('+')}={_short(kv[k])}" for k in varying if k in kv) or job
              for kv, job in zip(keyed, jobs)]
    front = pareto_front(pts) if len(pts) else np.zeros(0, bool)
    return SweepPoints(d, jobs, labels, pts, front)


def _job_key(rel: Path):
    return tuple((0, int(p), "") if p.isdigit() else (1, 0, p) for p in rel.parts)


def optuna_solutions(directory: str | Path) -> list[dict]:
    """The Pareto solutions Optuna wrote (`optimization_results.yaml`), [] if absent."""
    p = Path(directory) / "optimization_results.yaml"
    if not p.is_file():
        return []
    from omegaconf import OmegaConf

    res = OmegaConf.to_container(OmegaConf.load(p))
    return list(res.get("solutions") or [])


# --------------------------------------------------------------------------- figure

def _inv(safmet: np.ndarray, cap: float) -> np.ndarray:
    with np.errstate(divide="ignore"):
        inv = np.where(safmet > 0, 1.0 / np.maximum(safmet, 1e-300), np.inf)
    return np.minimum(inv, cap)


def _merged_labels(x, y, labels):
    """One label per distinct point: "kappa=20,25,30" where several jobs coincide."""
    groups: dict[tuple, list[str]] = {}
    for xi, yi, lab in zip(x, y, labels):
        groups.setdefault((round(float(xi), 9), round(float(yi), 9)), []).append(lab)
    out = []
    for xy, labs in groups.items():
        keys = {lab.split("=", 1)[0] for lab in labs}
        if len(labs) > 1 and len(keys) == 1 and all(lab.count("=") == 1 and "," not in lab
                                                      for lab in labs):
            lab = f"{keys.pop()}={','.join(lab.split('=', 1)[1] for lab in labs)}"
        else:
            lab = "; ".join(labs)
        out.append((xy, lab))
    return out


def plot_pareto(optuna_sweep_dir: str | Path, grid_sweep_dir: str | Path,
                out_png: str | Path) -> dict:
    """Draw the tuner's front against the grid sweep's points; returns what it drew:
    {"tuner": SweepPoints, "grid": SweepPoints, "out": Path, "grid_dominated": [...]}
    where grid_dominated lists the tuner front points that some grid point dominates."""
    from ..figures.canvas import heading, new_figure, save_figure, top_margin
    from ..figures.style import PRINT_WIDTH_IN, style
    from .charts import place_labels, segment_points

    tuner = read_sweep(optuna_sweep_dir)
    grid = read_sweep(grid_sweep_dir)
    if not len(tuner) and not len(grid):
        raise ValueError(f"no complete summary.json under {optuna_sweep_dir} or {grid_sweep_dir}")
    both = np.concatenate([tuner.points, grid.points])
    finite = both[:, 1][both[:, 1] > 0]
    cap = 1.15 / finite.min() if finite.size else 1.0  # where safmet = 0 is drawn

    # thesis Fig. 7.8's axes, as kappa_tradeoff.png: x = 1/safmet (safer to the right),
    # y = r_avg (better up)
    with style():
        h = 5.6
        fig = new_figure(PRINT_WIDTH_IN, h, left=0.12, right=0.96, bottom=0.11, top=top_margin(h))
        ax = fig.add_subplot()
        avoid, to_label = [], []
        if len(tuner):
            y, x = tuner.points[:, 0], _inv(tuner.points[:, 1], cap)
            ax.scatter(x[~tuner.front], y[~tuner.front], s=18, color="0.65",
                       label=f"tuner trials ({len(tuner)})", zorder=2)
            o = np.argsort(x[tuner.front])
            ln, = ax.plot(x[tuner.front][o], y[tuner.front][o], "o-", color="tab:red", ms=6,
                          label=f"tuner Pareto front ({int(tuner.front.sum())})", zorder=4)
            avoid += [ln]
        if len(grid):
            y, x = grid.points[:, 0], _inv(grid.points[:, 1], cap)
            ax.scatter(x, y, marker="s", s=40, facecolors="none", edgecolors="tab:blue",
                       linewidths=1.5, label=f"grid sweep ({len(grid)})", zorder=3)
            o = np.argsort(x[grid.front])
            ln, = ax.plot(x[grid.front][o], y[grid.front][o], "--", color="tab:blue", lw=1,
                          label="grid Pareto front", zorder=3)
            pts, = ax.plot(x, y, ls="none")
            avoid += [ln, pts]
            to_label = [(lab, xy, "tab:blue") for xy, lab in _merged_labels(x, y, grid.labels)]
        if (both[:, 1] == 0).any():
            ax.axvline(cap, color="0.8", lw=0.8, ls=":")
            ax.annotate("safmet = 0\n(no obstacle hit)", (cap, 0.99),
                        xycoords=("data", "axes fraction"), textcoords="offset points",
                        xytext=(-3, 0), ha="right", va="top", fontsize=7, color="0.4")
        ax.set_xlabel("safety  1 / safmet  (Eq. 7.5; higher is safer)")
        ax.set_ylabel("performance  r_avg  (mean episode reward, Eq. 7.4)")
        ax.grid(alpha=0.3)
        ax.margins(0.08)
        ax.legend(loc="best")  # one figure of a few hundred points: worth the search
        fig.canvas.draw()
        place_labels(ax, to_label, segment_points(ax, avoid))
        heading(fig, "Pareto front: the tuner against the grid (Fig. 7.8's axes)",
                f"{Path(optuna_sweep_dir).name} against {Path(grid_sweep_dir).name} · one point "
                "per job: means over its seeds · up and right is better on both")
        out = save_figure(fig, Path(out_png))

    dominated = []
    for i in np.flatnonzero(tuner.front):
        p = tuner.points[i]
        for j, g in enumerate(grid.points):
            if g[0] >= p[0] and g[1] <= p[1] and (g[0] > p[0] or g[1] < p[1]):
                dominated.append((tuner.labels[i], grid.labels[j]))
                break
    return {"tuner": tuner, "grid": grid, "out": out, "grid_dominated": dominated}


def main(argv: Sequence[str] | None = None) -> int:
    """`python -m apfcli.report.pareto OPTUNA_DIR GRID_DIR`: the figure and both fronts."""
    ap = argparse.ArgumentParser(
        prog="python -m apfcli.report.pareto",
        description="Plot a tuner's (r_avg, safmet) Pareto front against a grid sweep.")
    ap.add_argument("optuna_dir", help="sweep directory of the Optuna run")
    ap.add_argument("grid_dir", help="sweep directory of a grid (e.g. kappa) sweep")
    ap.add_argument("--out", default=None, help="PNG to write (default OPTUNA_DIR/pareto.png)")
    a = ap.parse_args(argv)
    from ..figures import style
    from ..run.config import FiguresConf

    style.configure(FiguresConf())  # written as the schema's figures.format and .dpi
    out = Path(a.out) if a.out else Path(a.optuna_dir) / "pareto.png"
    try:
        r = plot_pareto(a.optuna_dir, a.grid_dir, out)
    except (FileNotFoundError, ValueError) as e:
        print(f"apf-pareto: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # --out under a file, read-only, full, a name too long
        from ..run.lock import location_error

        print(f"apf-pareto: error: {location_error('--out', out, e)}", file=sys.stderr)
        return 2
    for name in ("tuner", "grid"):
        sp = r[name]
        print(f"{name}: {len(sp)} complete jobs in {sp.directory}, {int(sp.front.sum())} on its front")
        for i in np.flatnonzero(sp.front)[np.argsort(-sp.points[sp.front, 0])]:
            print(f"  r_avg {sp.points[i, 0]:9.2f}  safmet {sp.points[i, 1]:8.4f}  {sp.labels[i]}")
    sol = optuna_solutions(a.optuna_dir)
    if sol:
        print(f"optimization_results.yaml: {len(sol)} Pareto solutions")
    for t, g in r["grid_dominated"]:
        print(f"note: tuner point {t} is dominated by grid point {g}")
    print(f"wrote {r['out']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
