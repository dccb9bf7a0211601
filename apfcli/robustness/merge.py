"""`apf-robustness merge DIR [DIR ...]`: one study from the directories its shards wrote.

    apf-robustness merge outputs/rob/part0 outputs/rob/part1 outputs/rob/part2
    apf-robustness merge outputs/rob --no-plots   # one DIR: summarise what its maps/ holds

The maps of every DIR (DIR/maps/<i>.json) go into the first, and the first's
robustness.json and ROBUSTNESS.md (and figures, unless --no-plots) are written from them, as
after a multirun whose shards all wrote into one DIR (docs/robustness.md). Every DIR must
hold the same study — its study.json's signature (family, settings, claims, the configs)
the first's — and a map that two of them hold must have the same results there (timing
aside; a seed gives the same bits on any machine, docs/model.md §10). Anything else is
refused before a file is written: one line, exit status 2.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path

from ..atomic import atomic_write_json
from ..run.config import ConfigError
from .runner import MAPS, STUDY, done_maps

PROG = "apf-robustness merge"
TIMING = ("wall_s", "train_s")  # a map's fields that depend on the machine, not the study


def _study(d: Path) -> dict:
    try:
        s = json.loads((d / STUDY).read_text())
    except FileNotFoundError:
        raise ConfigError(f"{d}: not a robustness study (no {STUDY})") from None
    except (OSError, ValueError) as e:
        raise ConfigError(f"{d}: its {STUDY} cannot be read ({e})") from None
    if not isinstance(s, dict) or not isinstance(s.get("signature"), dict):
        raise ConfigError(f"{d}: its {STUDY} has no study signature")
    return s


def _canon(v) -> str:
    return json.dumps(v, sort_keys=True)


def _results(r: dict) -> str:
    return _canon({k: v for k, v in r.items() if k not in TIMING})


def plan(dirs: list[Path]) -> dict[int, tuple[Path, dict]]:
    """The maps to copy into dirs[0] (index -> (source DIR, result)), after checking every
    DIR; ConfigError names the first problem."""
    for d in dirs:
        if not d.is_dir():
            raise ConfigError(f"{d}: no such directory")
    first = _study(dirs[0])
    sig = _canon(first["signature"])
    have = done_maps(dirs[0])
    todo: dict[int, tuple[Path, dict]] = {}
    for d in dirs[1:]:
        other = _study(d)["signature"]
        if _canon(other) != sig:
            diff = [k for k in sorted(set(first["signature"]) | set(other))
                    if _canon(first["signature"].get(k)) != _canon(other.get(k))]
            raise ConfigError(f"{d} holds another study than {dirs[0]} (its {STUDY} differs in "
                              f"{', '.join(diff) or 'its signature'}); nothing merged")
        for i, r in done_maps(d).items():
            prev = have.get(i) or (todo[i][1] if i in todo else None)
            where = dirs[0] if i in have else (todo[i][0] if i in todo else None)
            if prev is None:
                todo[i] = (d, r)
            elif _results(prev) != _results(r):
                raise ConfigError(f"map {i} has other results in {d} than in {where}; "
                                  "nothing merged")
    return todo


def merge(dirs: list[Path], aggregate: Callable[..., dict], plots: bool = True) -> tuple[int, dict]:
    """Copy the other DIRs' maps into dirs[0] and summarise it: (maps copied, summary)."""
    todo = plan(dirs)
    for i, (_, r) in sorted(todo.items()):
        atomic_write_json(dirs[0] / MAPS / f"{i:04d}.json", r)
    return len(todo), aggregate(dirs[0], plots=plots)


def main(argv: list[str], aggregate: Callable[..., dict]) -> None:
    """`apf-robustness merge ...` (apfcli.robustness.cli dispatches here)."""
    from rich.console import Console
    from rich.markup import escape

    from . import outputs

    err = Console(stderr=True)

    def fail(msg: str) -> None:
        err.print(f"[bold red]{PROG}: error:[/] {escape(msg)}", highlight=False, soft_wrap=True)
        sys.exit(2)

    class Parser(argparse.ArgumentParser):
        def error(self, message: str) -> None:  # one line, exit 2, as every apf error
            fail(message)

    p = Parser(prog=PROG, description="Merge the directories of a robustness study's shards "
               "into the first and write its robustness.json and ROBUSTNESS.md.")
    p.add_argument("dirs", nargs="+", type=Path, metavar="DIR")
    p.add_argument("--no-plots", dest="plots", action="store_false",
                   help="write no figures (gallery, forest)")
    args = p.parse_args(argv)
    dirs = [Path(d) for d in args.dirs]
    if len({d.resolve() for d in dirs}) != len(dirs):
        fail("a DIR is given twice")
    try:
        copied, s = merge(dirs, aggregate, plots=args.plots)
    except ConfigError as e:
        fail(str(e))
    print(outputs.table(s), end="")
    err.print(f"{PROG}: {copied} map(s) from {len(dirs) - 1} other DIR(s) into {dirs[0]}: "
              f"{s['maps_done']}/{s['maps_planned']} maps; wrote {dirs[0] / outputs.MARKDOWN} "
              f"and {dirs[0] / outputs.JSON}", highlight=False, soft_wrap=True)
