"""Command-line overrides as a user types them, made acceptable to Hydra.

Group options named by numbers (`setup=2`, `level=1`, `level=1,4` in a sweep) parse as
integers in Hydra's override grammar, which then refuses them as group choices ("Config
group override must be a string"). Quoting each numeric choice keeps the thesis' names.
"""
from __future__ import annotations

import re

GROUPS = ("setup", "level", "potential", "reward", "epsilon", "experiment")
_NUM = re.compile(r"^-?\d+(\.\d+)?$")
_ARG = re.compile(r"^(?P<key>[+~]{0,2}(?:" + "|".join(GROUPS) + r"))=(?P<val>[^()\[\]{}'\"]*)$")


def quote_group_choices(args: list[str]) -> list[str]:
    """`level=1,4` -> `level="1","4"`; anything else is passed through unchanged."""
    out = []
    for a in args:
        m = _ARG.match(a)
        if m and m["val"]:
            parts = m["val"].split(",")
            if any(_NUM.match(p) for p in parts):
                a = m["key"] + "=" + ",".join(f'"{p}"' if _NUM.match(p) else p for p in parts)
        out.append(a)
    return out
