"""The results blocks of docs/beyond.md and docs/escape.md, from real runs of their presets.

    apf -m +experiment=beyond hydra/launcher=batched hydra.sweep.dir=outputs/beyond
    python -m tools.sweep_pages beyond outputs/beyond --write docs/beyond.md
    apf -m +experiment=escape hydra.sweep.dir=outputs/escape    # any launcher: the same numbers
    python -m tools.sweep_pages escape outputs/escape --write docs/escape.md

(`make docs-beyond`, `make docs-escape` do both.) Without --write the Markdown goes to
stdout. A doc generator, run from the repository's root: not part of the wheel.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from apfcli.report.docblock import replace_block
from apfcli.report.jobs import Job, ReportError, load_jobs
from apfcli.report.numbers import fmt_ci
from apfcli.report.render import md_table
from apfcli.report.sections import beyond
from apfcli.report.sections.escape import escape_of, level4_reference, results_md


def beyond_md(jobs: Sequence[Job], *, sweep: str = "") -> str:
    """The results of a beyond sweep as Markdown: per setup its yardsticks, table and answers."""
    seeds = sorted({tuple(j.seeds) for j in jobs})
    eps = sorted({j.get("episodes") for j in jobs})
    out = []
    for setup, rows in beyond.per_setup(jobs):
        a = beyond.answers(rows)
        out.append(f"**Setup {setup}** — {beyond.yardstick_text(rows)}.\n\n{beyond.table(rows)}\n"
                   + beyond.answers_md(setup, a))
    head = ("From a real run of `apf -m +experiment=beyond hydra/launcher=batched`"
            + (f" ({sweep})" if sweep else "") + f": {len(jobs)} jobs, seeds "
            + "; ".join(f"{s[0]}–{s[-1]}" if len(s) > 1 else str(s[0]) for s in seeds)
            + f" in every job, {', '.join(str(e) for e in eps)} episodes"
            + ". Every number is the mean over seeds [its 95% Student-t interval].\n")
    return head + "\n" + "\n".join(out)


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
                    + [fmt_ci(by[o].metric("goal_rate_last500")) if o in by else "—" for o in options]
                    + [fmt_ci(by[o].metric("obstacle_hits_per_episode")) if o in by else "—"
                       for o in options]
                    + [fmt_ci(l4.metric("obstacle_hits_per_episode")) if l4 else "—"])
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


def escape_md(jobs: Sequence[Job], *, sweep: str = "") -> str:
    """The generated block: the headline table, then every table of the report section."""
    md = results_md(jobs, sweep=sweep, command=sweep_command(sweep) if sweep else "")
    head, _, rest = md.partition("\n\n")
    return head + "\n\n" + headline(jobs) + "\n" + rest


# page -> (its generated block, the sweep's Markdown)
PAGES: dict[str, tuple[str, Callable[..., str]]] = {
    "beyond": ("make docs-beyond", beyond_md),
    "escape": ("make docs-escape", escape_md),
}


def main(argv: list[str] | None = None) -> int:
    """`python -m tools.sweep_pages PAGE SWEEP [--write FILE]`: a sweep's results as Markdown,
    printed or put into FILE's generated block; bad input: one line, exit 2."""
    prog = "python -m tools.sweep_pages"
    p = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    p.add_argument("page", choices=sorted(PAGES))
    p.add_argument("sweep")
    p.add_argument("--write", metavar="FILE", help="put them into FILE's generated block "
                   "(`make docs-<page>`) instead of printing them")
    a = p.parse_args(argv)
    block, page_md = PAGES[a.page]
    try:
        md = page_md(load_jobs([a.sweep], quiet=True), sweep=a.sweep)
        if a.write:
            replace_block(a.write, block, md)
        else:
            sys.stdout.write(md)
    except (ReportError, ValueError, OSError) as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
