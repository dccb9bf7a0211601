"""Generated blocks of the docs: results written into a page by the command that makes them.

A page marks where generated text goes:

    <!-- begin generated: make bench -->
    ...
    <!-- end generated -->

`replace_block(page, "make bench", text)` puts `text` between the two markers and leaves
the rest of the page as it is; it refuses a page without the markers.
"""
from __future__ import annotations

import re
from pathlib import Path

from ..atomic import atomic_write_bytes


def replace_block(page: Path | str, name: str, text: str) -> None:
    """Replace the generated block `name` of `page` with `text` (written atomically)."""
    page = Path(page)
    src = page.read_text(encoding="utf-8")
    begin = f"<!-- begin generated: {name} -->"
    block_re = re.compile(re.escape(begin) + r"\n.*?<!-- end generated -->", re.S)
    if not block_re.search(src):
        raise ValueError(f"{page}: no block `{begin}` ... `<!-- end generated -->`")
    out = block_re.sub(lambda m: f"{begin}\n{text.rstrip()}\n<!-- end generated -->", src, count=1)
    atomic_write_bytes(page, out.encode("utf-8"))


def write_command_result(page: Path | str, script: Path | str, argv, line: str) -> None:
    """Put a script's command line (without `--write-doc PAGE`) and its result line into the
    page's block named `examples/<script>` — how the examples fill docs/gymnasium.md."""
    import sys
    import time

    name = f"examples/{Path(script).name}"
    args = list(argv if argv is not None else sys.argv[1:])
    if "--write-doc" in args:
        k = args.index("--write-doc")
        del args[k:k + 2]
    replace_block(page, name, f"`python {' '.join([name, *args])}` "
                  f"({time.strftime('%Y-%m-%d')}):\n\n    {line}")

