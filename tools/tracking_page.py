"""The generated blocks of docs/tracking.md: the names every logger uses, and a κ sweep read back
from MLflow with MLflow's own client.

    python -m tools.tracking_page --names --write docs/tracking.md
    apf -m level=1 kappa=0,10,20 seeds=3 logger=mlflow hydra.sweep.dir=outputs/kappa
    python -m tools.tracking_page outputs/kappa --write docs/tracking.md

Without --write the Markdown goes to stdout.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from apfcli.loggers import describe
from apfcli.report.docblock import replace_block

NAMES_BLOCK = "python -m tools.tracking_page --names --write docs/tracking.md"
SWEEP_BLOCK = "python -m tools.tracking_page outputs/kappa --write docs/tracking.md"


def _ci(m: dict, name: str) -> str:
    """A logged metric with its interval, digits by the one interval rule (docs/model.md)."""
    from apfcli.measure.intervals import fmt_interval

    lo, hi = m.get(f"{name}/ci95_lo"), m.get(f"{name}/ci95_hi")
    return fmt_interval({"mean": m.get(name), "ci95": None if lo is None else [lo, hi]})


def sweep_md(sweep: str, tracking_uri: str | None = None) -> str:
    """What MLflow's client returns for the sweep's experiment, as Markdown."""
    from mlflow.tracking import MlflowClient

    from apfcli.loggers.to_mlflow import MlflowOptions
    from apfcli.loggers.to_mlflow import tracking_uri as default_uri

    uri = tracking_uri or default_uri(MlflowOptions())
    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name(sweep)
    if exp is None:
        raise SystemExit(f"tracking_page: no MLflow experiment {sweep!r} in {uri}")
    runs = sorted(client.search_runs([exp.experiment_id]), key=lambda r: r.info.run_name)
    rows = ["| run | `kappa` | `final/r_avg` (95% CI) | `final/safmet` (95% CI) | "
            "points of `episode/reward` | artifacts |", "|---|---:|---:|---:|---:|---|"]
    for r in runs:
        hist = client.get_metric_history(r.info.run_id, "episode/reward")
        figs = client.list_artifacts(r.info.run_id, "figures")
        top = [a.path for a in client.list_artifacts(r.info.run_id) if not a.is_dir]
        rows.append(f"| `{r.info.run_name}` | {r.data.params.get('kappa')} | "
                    f"{_ci(r.data.metrics, 'final/r_avg')} | {_ci(r.data.metrics, 'final/safmet')} | "
                    f"{len(hist)} (steps {min(h.step for h in hist)}–{max(h.step for h in hist)}) | "
                    f"{len(figs)} figures, {', '.join(top)} |")
    params = len(runs[0].data.params) if runs else 0
    series = sorted(k for k in (runs[0].data.metrics if runs else {}) if not k.startswith("final/"))
    return (f"Experiment `{sweep}`: {len(runs)} runs, each with {params} parameters and "
            f"{len(series)} step metrics besides the `final/…` ones.\n\n" + "\n".join(rows) + "\n")


def main(argv: Sequence[str] | None = None) -> None:
    """Print or --write the generated blocks of docs/tracking.md."""
    p = argparse.ArgumentParser(prog="python -m tools.tracking_page", description=__doc__)
    p.add_argument("sweep", nargs="?", help="the sweep directory as given to hydra.sweep.dir "
                   "(its MLflow experiment's name)")
    p.add_argument("--names", action="store_true", help="the table of logged names")
    p.add_argument("--tracking-uri", help="default: as logger=mlflow chooses it")
    p.add_argument("--write", metavar="PAGE")
    a = p.parse_args(argv)
    if not a.names and not a.sweep:
        p.error("give --names or a sweep directory")
    blocks = []
    if a.names:
        blocks.append((NAMES_BLOCK, describe()))
    if a.sweep:
        blocks.append((SWEEP_BLOCK, sweep_md(a.sweep, a.tracking_uri)))
    for name, text in blocks:
        if a.write:
            replace_block(a.write, name, text)
        else:
            sys.stdout.write(text)


if __name__ == "__main__":
    main()
