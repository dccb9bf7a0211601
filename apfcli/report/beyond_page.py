"""The results block of docs/beyond.md, from a real run of the beyond preset.

    apf -m +experiment=beyond hydra/launcher=batched hydra.sweep.dir=outputs/beyond
    python -m apfcli.report.beyond_page outputs/beyond --write docs/beyond.md

(`make docs-beyond` does both.) Without --write the Markdown goes to stdout.
"""
from __future__ import annotations

from collections.abc import Sequence

from .docblock import page_cli
from .jobs import Job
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


def main(argv: list[str] | None = None) -> int:
    """`python -m apfcli.report.beyond_page SWEEP [--write PAGE]`."""
    return page_cli(argv, prog="python -m apfcli.report.beyond_page",
                    description="The results of a beyond sweep as Markdown.",
                    block="make docs-beyond", page_md=results_md)


if __name__ == "__main__":
    raise SystemExit(main())
