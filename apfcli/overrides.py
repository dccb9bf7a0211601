"""Overrides as Hydra's command line takes them: from Python values, and numeric group choices.

Two small translations used by the command line (`preflight`) and by `from_dict`, so both
speak Hydra's override grammar the same way:

- `format_value`: a Python value as override text (`[1,2]`, `{0:-10}`, quoted strings);
- `quote_group_numbers`: `level=2` -> `level='2'`. Hydra's parser reads `2` as an int and
  rejects it as a config-group choice ("Config group override must be a string or a
  list"), so without this no numbered level or setup could be chosen.
"""
from __future__ import annotations

import re
from typing import Any, Callable

_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def quote_group_numbers(overrides: list[str], is_group: Callable[[str], bool]) -> list[str]:
    """`level=2` -> `level='2'`, `level=1,2,3a` -> `level='1','2',3a` for config groups."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    out = []
    for line in overrides:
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
