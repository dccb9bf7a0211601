"""What a run and a sweep show: the run's summary table, a sweep job's one line, the labels.

A label names a job by the overrides it was given and what it trained —
`job 3 · κ=5 · setup 1 · level 1 · 4 seeds` — so a sweep's console lines say which job is
which. Metrics are shown as the mean and its 95% interval (docs/model.md §7.6).
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from ..config import EXTRA_GROUPS, NAMED_GROUPS

# the summary table shows these; summary.json has every metric
TABLE_METRICS = ("r_avg", "safmet", "goal_rate", "goal_rate_last500", "first_goal_episode",
                 "obstacle_hits_per_episode", "wall_hits_per_episode",
                 "interventions_per_episode", "max_obstacle_speed_100",
                 "max_obstacle_hits_100", "max_wall_speed_100", "max_wall_hits_100",
                 "final_d1", "greedy_return", "greedy_reaches_goal")
# with escape on (docs/model.md §6.12), also these
ESCAPE_TABLE_METRICS = ("detections_per_episode", "first_goal_after_detection")
# a sweep job's line and the sweep's table: the thesis' two objectives (Eq. 7) and the goal
HEADLINE = ("r_avg", "safmet", "goal_rate")

SYMBOLS = {"kappa": "κ", "tau": "τ"}
# overrides a label leaves out: shown otherwise (setup, level, seeds) or no part of the result
NOT_IN_LABEL = ("setup", "level", "seeds", "experiment", "plots", "progress", "resume", "quiet")
GROUP_KEYS = (*NAMED_GROUPS, *EXTRA_GROUPS)  # shown as `potential doubling`, not `=`


def fmt(x: Any) -> str:
    """A number as the console shows it: 4 significant digits, — for none."""
    if x is None:
        return "—"
    if isinstance(x, float):
        return f"{x:.4g}" if abs(x) < 1e5 else f"{x:.3e}"
    return str(x)


def with_ci(m: Mapping[str, Any]) -> str:
    """A metric with its interval as every table prints it (measure.intervals.fmt_interval:
    `m ± h`, `m [lo, hi]` where cut at its range, `m (seeds a, b)` below three seeds)."""
    from ...measure.intervals import fmt_interval

    return fmt_interval(m)


# --------------------------------------------------------------------------- labels

def parse_override(line: str) -> tuple[str, str]:
    """`+variant=L2` -> ("variant", "L2"); `level='3b'` -> ("level", "3b"); `plots=False`
    -> ("plots", "false")."""
    key, _, value = str(line).partition("=")
    value = value.strip()
    if len(value) >= 2 and value[0] == value[-1] and value[0] in "'\"":
        value = value[1:-1]
    elif value in ("True", "False"):  # Hydra's basic sweeper writes a job's bools as Python's
        value = value.lower()
    return key.lstrip("+~"), value


def override_part(key: str, value: str) -> str:
    """One override as a label shows it: `κ=5`, `variant L2`, `episodes=300`; a float a
    sampler drew to 17 digits (Optuna's κ=3.8472918273645283) to 4 significant digits."""
    if key in GROUP_KEYS:
        return f"{key} {value}"
    return f"{SYMBOLS.get(key, key)}={short_number(value)}"


def short_number(value: str) -> str:
    """`3.8472918273645283` -> `3.847`; anything else (integers, words, short floats) as is."""
    try:
        x = float(value)
    except ValueError:
        return value
    digits = len(value.lstrip("+-").replace(".", "").lstrip("0").split("e")[0])
    return f"{x:.4g}" if "." in value and digits > 6 else value


def seeds_text(n: int) -> str:
    """`1 seed`, `4 seeds`."""
    return f"{n} seed" if n == 1 else f"{n} seeds"


def job_label(cfg: Any, overrides: Iterable[str] = (), job: int | None = None) -> str:
    """`job 3 · κ=5 · setup 1 · level 1 · 4 seeds`: the job's number in a sweep, its
    overrides, then the setup, level and seeds it trains."""
    parts = [f"job {job}"] if job is not None else []
    for line in overrides:
        key, value = parse_override(line)
        if key not in NOT_IN_LABEL:
            parts.append(override_part(key, value))
    parts += [f"setup {cfg.setup.name}", f"level {cfg.level.name}", seeds_text(int(cfg.seeds))]
    return " · ".join(parts)


# --------------------------------------------------------------------------- a run

def _table(**kw: Any):
    from rich.table import Table

    return Table(**kw)


def summary_table(run) -> Any:
    """The run's headline metrics as a rich table: mean, 95% interval (none below three
    seeds), and each seed; digits from the interval (measure.intervals.interval_parts)."""
    from ...measure.intervals import interval_parts

    n = len(run.seeds)
    t = _table()
    t.add_column("metric", style="bold", overflow="fold")
    t.add_column("mean", justify="right", overflow="fold")
    t.add_column("95% CI", justify="right", overflow="fold")
    show_seeds = 1 < n <= 8
    if show_seeds:
        for sd in run.seeds:
            t.add_column(f"seed {sd}", justify="right", style="dim", overflow="fold")
    for name in TABLE_METRICS + tuple(n for n in ESCAPE_TABLE_METRICS if n in run.metrics):
        m = run.metrics[name]
        row = [name, *interval_parts(m)]
        if show_seeds:
            row += [fmt(v) for v in m["per_seed"]]
        t.add_row(*row)
    return t


def run_title(label: str, run) -> str:
    """The title above a run's table: what it is and what it cost."""
    return f"{label} — trained in {run.train_time_s:.2f} s, {run.moves_total:,} moves"


def result_line(label: str, metrics: Mapping[str, Any], seconds: float,
                width: int | None = None) -> str:
    """A sweep job's one line: its label, the headline metrics with intervals, its time.
    Wider than `width`: the label and time on one line, the metrics indented below it
    (each line broken between its ` · ` parts, apfcli/run/ui/console.py: fit_parts)."""
    shown = [f"{name} {with_ci(metrics[name])}" for name in HEADLINE if name in metrics]
    line = f"{label} — {' · '.join(shown)} · {seconds:.2f} s"
    if width is None or len(line) <= width:
        return line
    from .console import CONTINUED, fit_parts

    return (fit_parts(f"{label} — {seconds:.2f} s".split(" · "), width) + "\n"
            + fit_parts(shown, width, lead=CONTINUED))


# --------------------------------------------------------------------------- a sweep

def sweep_table(rows: Sequence[Mapping[str, Any]]) -> tuple[Any, list[str]]:
    """One table of a sweep's jobs: the overrides that differ between them, the headline
    metrics with intervals, the status. `rows`: {"job", "overrides", "metrics", "status"}.
    Returns the table and the overrides every job shares (for a line above it)."""
    parsed = [dict(parse_override(o) for o in r["overrides"]) for r in rows]
    keys = list(dict.fromkeys(k for p in parsed for k in p))
    varying = [k for k in keys if len({p.get(k) for p in parsed}) > 1]
    shared = [override_part(k, parsed[0][k]) for k in keys
              if k not in varying and all(k in p for p in parsed)]
    t = _table()
    t.add_column("job", justify="right")
    for k in varying:
        t.add_column(SYMBOLS.get(k, k), overflow="fold")
    for name in HEADLINE:
        t.add_column(f"{name} (95% CI)", justify="right", overflow="fold")
    t.add_column("status", overflow="fold")
    for r, p in zip(rows, parsed):
        m = r.get("metrics") or {}
        t.add_row(str(r["job"]), *(short_number(p[k]) if k in p else "—" for k in varying),
                  *(with_ci(m[name]) if name in m else "—" for name in HEADLINE), r["status"])
    return t, shared
