"""The results block of docs/beyond.md, from a real run of the beyond preset.

    apf -m +experiment=beyond hydra/launcher=batched hydra.sweep.dir=outputs/beyond
    python -m apfcli.report.beyond_page outputs/beyond --write docs/beyond.md

(`make docs-beyond` does both.) Without --write the Markdown goes to stdout.
"""
from __future__ import annotations

import argparse
import sys
from typing import Optional, Sequence

from .docblock import replace_block
from .jobs import Job, ReportError, load_jobs
from .sections.beyond import answers, answers_md, per_setup, table, yardstick_text


def results_md(jobs: Sequence[Job], *, sweep: str = "") -> str:
    """The results of a beyond sweep as Markdown: per setup its yardsticks, table and answers."""
    seeds = sorted({tuple(j.seeds) for j in jobs})
    eps = sorted({j.get("episodes") for j in jobs})
    out = []
    for setup, rows in per_setup(jobs):
        a = answers(rows)
        out.append(f"**Setup {setup}** — {yardstick_text(rows)}.\n\n{table(rows)}\n"
                   + answers_md(setup, a))
    head = ("From a real run of `apf -m +experiment=beyond hydra/launcher=batched`"
            + (f" ({sweep})" if sweep else "") + f": {len(jobs)} jobs, seeds "
            + "; ".join(f"{s[0]}–{s[-1]}" if len(s) > 1 else str(s[0]) for s in seeds)
            + f" in every job, {', '.join(str(e) for e in eps)} episodes"
            + ". Every number is the mean over seeds [its 95% Student-t interval].\n")
    return head + "\n" + "\n".join(out)


def main(argv: Optional[list[str]] = None) -> int:
    """`python -m apfcli.report.beyond_page SWEEP [--write PAGE]`."""
    p = argparse.ArgumentParser(prog="python -m apfcli.report.beyond_page",
                                description="The results of a beyond sweep as Markdown.")
    p.add_argument("sweep")
    p.add_argument("--write", metavar="PAGE", help="put them into PAGE's generated block "
                   "(`make docs-beyond`) instead of printing them")
    a = p.parse_args(argv)
    try:
        md = results_md(load_jobs([a.sweep], quiet=True), sweep=a.sweep)
        if a.write:
            replace_block(a.write, "make docs-beyond", md)
        else:
            sys.stdout.write(md)
    except (ReportError, ValueError, OSError) as e:
        print(f"python -m apfcli.report.beyond_page: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
