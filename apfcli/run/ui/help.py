"""`apf --help`: what apf is, the common commands, the config groups and every top-level key.

One source of truth: each key's meaning is its `help` in the schema (apfcli/run/config.py,
`doc(...)`), its default the schema's default, a group's options the files of conf/<group>/
and its default the primary config's defaults list. The README's key tables are made from
the same rows (`key_rows`, `group_rows`; tools/readme.py writes them), so the
two cannot disagree. Nothing here composes a config: the help costs no Hydra start-up.
"""
from __future__ import annotations

import dataclasses
import shutil
import textwrap
from dataclasses import dataclass
from importlib import resources
from typing import Any

from ..config import EXTRA_GROUPS, GROUPS, ApfConfig

COMMANDS = [
    ("apf", "one run with the defaults below"),
    ("apf level=3b tau=5 q=40 seeds=4", "level 3b, 4 seeds in one batch"),
    ("apf -m level=1 kappa=0,5,10,15", "a sweep: one job per value"),
    ("apf -m +experiment=kappa_tradeoff", "a thesis preset (experiment, below)"),
    ("apf-report outputs/thesis/kappa_tradeoff", "a sweep's tables and figures"),
    ("apf setup=file setup.path=my_map.txt", "your own map: rows of . # S G"),
    ("apf --cfg job level=3b", "the composed config, every key"),
]

NEXT = "apf --list levels|figures|claims|families|loggers; apf --hydra-help; docs/model.md"


@dataclass(frozen=True)
class KeyDoc:
    """One row of a key table: the dotted key, its default as typed, its meaning."""

    key: str
    default: str
    help: str


def fmt_default(v: Any) -> str:
    """A default as one would type it on the command line."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if v is None:
        return "null"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {fmt_default(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list):
        return "[" + ", ".join(fmt_default(x) for x in v) + "]"
    return str(v)


def _default(f: dataclasses.Field) -> Any:
    if f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
        return f.default_factory()  # type: ignore[misc]
    return f.default


# the groups `apf --help` and the README list: the schema's, and `logger`, a group of
# backends rather than one node of keys (apfcli.loggers)
SHOWN_GROUPS = (*GROUPS[:5], "logger", *GROUPS[5:])


def group_options() -> dict[str, list[str]]:
    """Every config group's options: the YAML files of conf/<group>/ (shipped as apfcli.conf)."""
    conf = resources.files("apfcli.conf")
    return {g: sorted((p.name[:-5] for p in conf.joinpath(g).iterdir() if p.name.endswith(".yaml")),
                      key=_option_order) for g in SHOWN_GROUPS}


def _option_order(name: str) -> tuple:
    return (not name[:1].isdigit(), name)  # numbered setups and levels first


def group_defaults() -> dict[str, str]:
    """The option each group starts with: the primary config's defaults list."""
    import yaml

    text = resources.files("apfcli.conf").joinpath("config.yaml").read_text(encoding="utf-8")
    out = {}
    for item in yaml.safe_load(text).get("defaults", []):
        if isinstance(item, dict):
            for k, v in item.items():
                if k in SHOWN_GROUPS:
                    out[k] = str(v)
    return out


def read_by_levels(key: str) -> str:
    """"; levels 2, 3a" for a key some registered levels read (imports the levels: numpy),
    "" for any other key."""
    from ...agent.levels import LEVELS

    names = [n for n, lv in LEVELS.items() if key in lv.settings]
    return f"; level{'s' if len(names) > 1 else ''} {', '.join(names)}" if names else ""


def key_rows(with_levels: bool = False) -> list[KeyDoc]:
    """Every top-level key but the groups, with the keys of goal and start spelled out;
    `with_levels`: each meaning names the levels that read the key (the level registry)."""
    more = read_by_levels if with_levels else (lambda key: "")
    rows = []
    for f in dataclasses.fields(ApfConfig):
        if f.name in SHOWN_GROUPS:
            continue
        value = _default(f)
        if dataclasses.is_dataclass(value):  # goal, start: a node of keys, not a group
            rows += [KeyDoc(f"{f.name}.{sub.name}", fmt_default(_default(sub)),
                            sub.metadata.get("help", "")) for sub in dataclasses.fields(value)]
        else:
            rows.append(KeyDoc(f.name, fmt_default(value), f.metadata.get("help", "") + more(f.name)))
    return rows


def group_rows() -> list[tuple[str, str, list[str], str]]:
    """(group, default option or "", options, meaning) for every config group."""
    fields = {f.name: f for f in dataclasses.fields(ApfConfig)}
    options, defaults = group_options(), group_defaults()
    out = []
    for g in SHOWN_GROUPS:
        if g in fields:
            meaning = fields[g].metadata.get("help", "").removeprefix("config group: ")
        else:
            meaning = EXTRA_GROUPS.get(g, ("", ""))[0]
        out.append((g, defaults.get(g, ""), options[g], meaning))
    return out


def inner_key_rows(with_levels: bool = False) -> list[KeyDoc]:
    """The keys inside the groups (`level.cutoff`, ...), meaning only: their values are the
    chosen option's; `with_levels` as for key_rows."""
    import typing

    more = read_by_levels if with_levels else (lambda key: "")
    hints = typing.get_type_hints(ApfConfig)
    return [KeyDoc(f"{g}.{sub.name}", "", sub.metadata.get("help", "") + more(f"{g}.{sub.name}"))
            for g in GROUPS if g in hints
            for sub in dataclasses.fields(hints[g]) if sub.name != "name"]


# --------------------------------------------------------------------------- the text

def _plain(text: str) -> str:
    return text.replace("`", "")


def _rows(pairs: list[tuple[str, str]], width: int, indent: int = 2) -> list[str]:
    """Two columns, the second wrapped under itself."""
    col = min(max(len(a) for a, _ in pairs) + 2, 44)
    out = []
    for a, b in pairs:
        lead = " " * indent + a
        if len(a) + 2 > col:  # a long first column: the text on the next line
            out.append(lead)
            lead = ""
        out += textwrap.wrap(_plain(b), width=width, initial_indent=lead.ljust(indent + col),
                             subsequent_indent=" " * (indent + col)) or [lead]
    return out


def render(width: int | None = None) -> str:
    """The whole of `apf --help`, wrapped to `width` (default: the terminal's, 60–120)."""
    if width is None:
        width = min(max(shutil.get_terminal_size((100, 40)).columns, 60), 120)
    lines = ["apf — safe reinforcement learning with artificial potential fields"]
    lines += textwrap.wrap(
        "Gridworld Q-learning with inertia, kept safe by a potential field (Bhowal, 2017)",
        width=width)
    lines += ["", "Usage: apf [key=value ...]   one run; apf -m key=a,b,c ...: a sweep"]
    lines += _rows(COMMANDS, width)
    lines += ["", "Config groups (group=default: what it is: its options)"]
    groups = []
    for g, default, options, meaning in group_rows():
        head = f"{g}={default}" if default else f"{EXTRA_GROUPS.get(g, ('', g))[1]}=NAME"
        groups.append((head, f"{meaning}: {', '.join(options)}"))
    lines += _rows(groups, width)
    lines += ["", "Top-level keys (key=default)"]
    lines += _rows([(f"{r.key}={r.default}", r.help) for r in key_rows()], width)
    lines += [""] + textwrap.wrap("More: " + NEXT, width=width)
    return "\n".join(lines) + "\n"


def print_help() -> None:
    """Print `apf --help` on stdout."""
    import sys

    sys.stdout.write(render())
    sys.stdout.flush()
