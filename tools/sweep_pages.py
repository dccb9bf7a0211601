"""The results block of docs/escape.md, from a real run of the escape preset.

    apf -m +experiment=escape progress=false       # any launcher: the same numbers
    python -m apfcli.report.escape_page outputs/escape --write docs/escape.md

(`make docs-escape` does both.) Without --write the Markdown goes to stdout.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .docblock import page_cli
from .jobs import Job
from .numbers import fci
from .render import md_table
from .sections.escape import escape_of, level4_reference, results_md

# the κ the thesis discusses on setups 2 and 3 (its Figs. 8.2–8.4 and 8.7–8.9), where level 1
# is trapped or gets through
POINTS = (("2", 2.0), ("2", 12.0), ("3", 12.0), ("3", 14.0))


def headline(jobs: Sequence[Job]) -> str:
    """Goal rate (last 500) and obstacle hits at POINTS for every escape option, with level 4."""
    options = sorted({escape_of(j) for j in jobs}, key=lambda o: (o != "none", o))
    rows = []
    for setup, k in POINTS:
        by = {escape_of(j): j for j in jobs if str(j.get("setup")) == setup
              and str(j.get("level")) == "1" and abs(float(j.get("kappa")) - k) < 1e-9}
        if not by:
            continue
        l4, _ = level4_reference([j for j in jobs if str(j.get("setup")) == setup])
        rows.append([setup, f"{k:g}"]
                    + [fci(by[o].metric("goal_rate_last500")) if o in by else "—" for o in options]
                    + [fci(by[o].metric("obstacle_hits_per_episode")) if o in by else "—"
                       for o in options]
                    + [fci(l4.metric("obstacle_hits_per_episode")) if l4 else "—"])
    if not rows:
        return ""
    headers = (["setup", "level 1 κ"] + [f"goal rate, last 500 · {o}" for o in options]
               + [f"obstacle hits / episode · {o}" for o in options]
               + ["obstacle hits / episode · level 4"])
    return ("**Where the thesis' discussion puts level 1** (its setup-2 κ = 2 and 12, its "
            "setup-3 κ = 14, and κ = 12 where setup 3 traps most seeds):\n\n"
            + md_table(headers, rows, "ll") + "\n")


def sweep_command(sweep: str) -> str:
    """The `apf -m` command line that made `sweep`, from its multirun.yaml (the preset's size
    overrides included; launcher and directory left out: they change no number)."""
    import yaml

    f = Path(sweep) / "multirun.yaml"
    try:
        task = yaml.safe_load(f.read_text())["hydra"]["overrides"]["task"]
    except (OSError, KeyError, TypeError, yaml.YAMLError):
        return "apf -m +experiment=escape"
    return "apf -m " + " ".join(str(t) for t in task if not str(t).startswith("progress="))


def page_md(jobs: Sequence[Job], sweep: str = "") -> str:
    """The generated block: the headline table, then every table of the report section."""
    md = results_md(jobs, sweep=sweep, command=sweep_command(sweep) if sweep else "")
    head, _, rest = md.partition("\n\n")
    return head + "\n\n" + headline(jobs) + "\n" + rest


def main(argv: list[str] | None = None) -> int:
    """`python -m apfcli.report.escape_page SWEEP [--write PAGE]`."""
    return page_cli(argv, prog="python -m apfcli.report.escape_page",
                    description="The results of the escape preset as Markdown.",
                    block="make docs-escape", page_md=page_md)


if __name__ == "__main__":
    raise SystemExit(main())
