"""The README's config tables, generated from the schema: groups, top-level keys, keys inside
the groups — the rows `apf --help` shows (apfcli/run/ui/help.py), so the two always agree.

    python -m tools.readme README.md           # rewrite the README's generated block
    python -m tools.readme README.md --check   # exit 1 if the block is out of date
"""
from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence
from pathlib import Path

from apfcli.report.docblock import replace_block
from apfcli.run.ui.help import group_rows, inner_key_rows, key_rows

BLOCK = "python -m tools.readme README.md"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _code(text: str) -> str:
    return f"`{text}`" if text else ""


def tables() -> str:
    """The Markdown of the three tables."""
    out = ["Config groups (`group=option`; the default first, in bold):", "",
           "| group | options | what |", "|---|---|---|"]
    for g, default, options, meaning in group_rows():
        shown = ([f"**`{default}`**"] if default in options else []) + \
            [_code(o) for o in options if o != default]
        out.append(f"| `{g}` | {', '.join(shown)} | {_cell(meaning)} |")
    out += ["", "Top-level keys (`key=value`):", "", "| key | default | meaning |", "|---|---|---|"]
    out += [f"| `{r.key}` | {_code(r.default)} | {_cell(r.help)} |" for r in key_rows(with_levels=True)]
    out += ["", "Keys inside the groups (their values are the chosen option's; `apf --cfg job` "
            "prints them):", "", "| key | meaning |", "|---|---|"]
    out += [f"| `{r.key}` | {_cell(r.help)} |" for r in inner_key_rows(with_levels=True)]
    return "\n".join(out)


def current(page: Path) -> str | None:
    """The text of the page's generated block, or None if it has none."""
    m = re.search(re.escape(f"<!-- begin generated: {BLOCK} -->") + r"\n(.*?)\n<!-- end generated -->",
                  page.read_text(encoding="utf-8"), re.S)
    return m.group(1) if m else None


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite (or, with --check, compare) the README's generated config tables."""
    p = argparse.ArgumentParser(prog="python -m tools.readme", description=__doc__.splitlines()[0])
    p.add_argument("page", type=Path)
    p.add_argument("--check", action="store_true", help="exit 1 if the block is out of date")
    a = p.parse_args(argv)
    try:
        if a.check:
            ok = current(a.page) == tables()
            print(f"{a.page}: config tables {'up to date' if ok else 'out of date: rerun without --check'}")
            return 0 if ok else 1
        replace_block(a.page, BLOCK, tables())
    except (OSError, ValueError) as e:
        print(f"python -m tools.readme: error: {e}", file=sys.stderr)
        return 2
    print(f"wrote the config tables into {a.page}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
