"""Overrides as Hydra's command line takes them: from Python values, and numeric group choices.

Small translations used by the command line (`preflight`), by `from_dict` and by
apf-robustness's plan, so all speak Hydra's override grammar the same way, through Hydra's
public override parser (hydra.core.override_parser):

- `format_value`: a Python value as override text (`[1,2]`, `{0:-10}`, quoted strings);
- `quote_group_numbers`: `level=2` -> `level='2'`. Hydra's parser reads `2` as an int and
  rejects it as a config-group choice ("Config group override must be a string or a
  list"), so without this no numbered level or setup could be chosen;
- `sweep_jobs`: the jobs of a basic sweep, in the basic sweeper's order;
- `apply_values`: value overrides set on a composed config, as Hydra sets them after the
  defaults list.
"""
from __future__ import annotations

import itertools
import re
from collections.abc import Callable
from typing import Any

_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
# `key=value` with a plain key and a value that can be no list, dict, sweep, function,
# quoted string or interpolation (no [ ] { } ( ) , ' " $ or space)
_PLAIN = re.compile(r"([A-Za-z_][\w.]*)=[\w.:/+-]*")


def plain_key(line: str) -> str | None:
    """The key of a plain value override (`episodes=1`, `hydra.run.dir=out/x`), None for
    anything else: what no check of a list, a dict or a group choice needs to parse
    (Hydra's override parser takes a few ms a line)."""
    m = _PLAIN.fullmatch(line)
    return m.group(1) if m else None


def quote_group_numbers(overrides: list[str], is_group: Callable[[str], bool]) -> list[str]:
    """`level=2` -> `level='2'`, `level=1,2,3a` -> `level='1','2',3a` for config groups."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = None
    out = []
    for line in overrides:
        key = plain_key(line)
        if key is not None and not is_group(key):
            out.append(line)  # what the parse would say: no group, the line as it is
            continue
        parser = parser or OverridesParser.create()
        try:
            o = parser.parse_override(line)
        except Exception:  # Hydra reports it when it composes the config
            out.append(line)
            continue
        key = o.get_key_element()
        if o.value_type is None or not is_group(o.key_or_group):
            out.append(line)
        elif o.is_sweep_override():
            if not o.is_discrete_sweep():
                out.append(line)
                continue
            vals = list(o.sweep_string_iterator())
            q = [f"'{v}'" if _NUMBER.fullmatch(v) else v for v in vals]
            out.append(f"{key}={','.join(q)}" if q != vals else line)
        else:
            v = o.value()
            out.append(f"{key}='{o.get_value_element_as_str()}'"
                       if isinstance(v, (int, float)) and not isinstance(v, bool) else line)
    return out


def format_value(v: Any) -> str:
    """A Python value as the text of an override's value."""
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(format_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ",".join(f"{k}:{format_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, bool):  # before numbers: a bool is an int to Python
        return "true" if v else "false"
    if v is None:  # Hydra's null; `None` would be the string "None"
        return "null"
    if isinstance(v, str) and not re.fullmatch(r"[\w.\-/+]*", v):  # e.g. a map row "S.#G"
        return "'" + v.replace("\\", "\\\\").replace("'", "\\'") + "'"
    return str(v)


def sweep_jobs(parsed: list) -> list[list[str]]:
    """The jobs of a basic sweep over parsed overrides (hydra.core.override_parser Override
    objects): the Cartesian product of each key's values, the last override of a key
    winning, in the order Hydra's BasicSweeper runs them. A sweep that samples (interval())
    raises ValueError: only a sampling sweeper can run it."""
    values: dict[str, list[str]] = {}
    for o in parsed:
        key = o.get_key_element()
        if not o.is_sweep_override():
            values[key] = [f"{key}={o.get_value_element_as_str()}"]
        elif o.is_discrete_sweep():
            values[key] = [f"{key}={v}" for v in o.sweep_string_iterator()]
        else:
            raise ValueError(f"{key}: the basic sweeper takes lists (a,b,c) and range()")
    return [list(job) for job in itertools.product(*values.values())]


def apply_values(parsed: list, cfg) -> None:
    """Set value overrides (`key=v`, `+key=v`, `++key=v`, `~key`; parsed, not config-group
    choices) on a composed config in place, as Hydra applies them after the defaults list;
    raises OmegaConf's error for an unknown key or a bad value."""
    from omegaconf import OmegaConf, open_dict

    for o in parsed:
        key, value = o.key_or_group, o.value()
        if o.package is not None:
            raise ValueError(f"{o.input_line}: looks like a config-group override, but there "
                             f"is no config group {key!r}")
        if o.is_delete():
            parent, _, leaf = key.rpartition(".")
            node = OmegaConf.select(cfg, parent) if parent else cfg
            if node is None or leaf not in node:
                raise KeyError(f"Could not delete from config. '{key}' does not exist.")
            with open_dict(cfg):
                del node[leaf]
        elif o.is_add() and OmegaConf.select(cfg, key, throw_on_missing=False) is not None \
                and not isinstance(value, (dict, list)):
            raise ValueError(f"Could not append to config. An item is already at '{key}'.")
        else:
            OmegaConf.update(cfg, key, value, merge=True, force_add=o.is_add() or o.is_force_add())
