"""The one-line errors shown in docs/troubleshooting.md, as apf prints them.

    python tests/error_examples.py           # print the block
    python tests/error_examples.py --write   # put it into docs/troubleshooting.md

Each example is a command line; its line is what `apf` prints for it (the command-line
check, in a scratch directory holding the map files the examples name).
tests/test_errors.py checks that the page shows exactly these lines.
"""
from __future__ import annotations

import contextlib
import os
import shlex
import sys
import tempfile
from pathlib import Path

PAGE = Path(__file__).resolve().parents[1] / "docs" / "troubleshooting.md"
BLOCK = "python tests/error_examples.py --write"

FILES = {
    "maze.txt": "S.........#\n.###.####..\n.#.....#\n.#.###.#.G.\n",
    "big.txt": "\n".join(["S" + "." * 49] + ["." * 50] * 48 + ["." * 49 + "G"]) + "\n",
    "my_map.txt": "S....\n.....\n....G\n",
}
EXAMPLES = [
    "kappa=-1",
    "level=9",
    "episodes=1.5",
    "setup=file setup.path=maze.txt",
    "setup=file setup.path=nonexistent.txt",
    "-m kappa=0,5,-5,10",
    "episodes=1000000000000000000000000000000",
    "seeds=1000000000",
    "seeds=5000 limits.memory_gb=4",
    "setup=file setup.path=big.txt",
    "setup=file setup.path=/dev/zero",
    "gamma=1 reward.step=1",
    "level=pbrs q=1e308",
    "level=3b tau=1e-320",
    "level=[1,2]",
    "potential.table={0:-10,2:-3}",
    "setup=1 setup.path=my_map.txt",
    "hydra.run.dir=/dev/null/run",
]


def lines() -> list[str]:
    """`$ apf <example>` and its line, for every example."""
    from apfcli.run.config import ConfigError, register_configs
    from apfcli.run.preflight import check_command_line

    register_configs()
    out = []
    with tempfile.TemporaryDirectory() as d, _cwd(d):
        for name, text in FILES.items():
            Path(name).write_text(text)
        for ex in EXAMPLES:
            try:
                check_command_line(ex.split())
            except ConfigError as e:
                # as typed into a shell: quoted where bash would expand it ({0:-10,2:-3}
                # is brace-expanded into two overrides, [1,2] is a glob)
                out += [f"$ apf {' '.join(shlex.quote(t) for t in ex.split())}",
                        f"apf: error: {e}"]
            else:
                raise AssertionError(f"apf {ex}: accepted")
    return out


@contextlib.contextmanager
def _cwd(d):
    old = os.getcwd()
    os.chdir(d)
    try:
        yield
    finally:
        os.chdir(old)


def block() -> str:
    """The page's generated block."""
    return "```console\n" + "\n".join(lines()) + "\n```"


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    text = block()
    if "--write" in sys.argv:
        from apfcli.report.docblock import replace_block

        replace_block(PAGE, BLOCK, text)
    print(text)
