"""One line for an exception of Hydra or OmegaConf: the key or override, and what is wrong.

The command line (apfcli/run/preflight.py) and the Python API (`apfcli.from_dict`, `train`)
both turn Hydra's exceptions into `ConfigError` with this line, so the same bad input
reads the same from either (docs/model.md §9).
"""
from __future__ import annotations

import re
from typing import Any

from ..errors import ConfigError


def first_line(text: Any) -> str:
    """The first non-blank line of a message."""
    lines = [ln.strip() for ln in str(text).strip().splitlines() if ln.strip()]
    return lines[0] if lines else str(text)


_CONVERT = re.compile(r"Value '(.*)' of type '\w+' could not be converted to (\w+)")
_TYPES = {"Integer": "an integer", "Float": "a number", "Boolean": "true or false",
          "String": "a string"}


def hydra_error_line(ex: BaseException) -> str:
    """One line naming the key (or override) and what is wrong, for a Hydra/OmegaConf error."""
    from hydra.errors import MissingConfigException, OverrideParseException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException

    if isinstance(ex, ConfigError):
        return str(ex)
    if isinstance(ex, MissingConfigException) and ex.missing_cfg_file:
        group, _, option = ex.missing_cfg_file.rpartition("/")
        if group and ex.options:
            return (f"{group}: unknown option {option!r} "
                    f"(choose from {', '.join(sorted(map(str, ex.options)))})")
        return first_line(ex)
    if isinstance(ex, OverrideParseException):
        return (f"{ex.override}: cannot parse this override ({first_line(ex.message)}); "
                "quote a value with special characters: key='a#b'")
    cause = ex.__cause__ if isinstance(ex.__cause__, OmegaConfBaseException) else ex
    if isinstance(cause, OmegaConfBaseException):
        key = getattr(cause, "full_key", None) or ""
        msg = first_line(getattr(cause, "msg", None) or cause)
        if isinstance(cause, (ConfigKeyError, ConfigAttributeError)) \
                and re.match(r"Key '.*' not in", msg):
            return f"{key}: unknown key (apf --cfg job lists every key)"
        m = _CONVERT.search(msg)
        if m:
            msg = f"must be {_TYPES.get(m.group(2), m.group(2))}, got {m.group(1)!r}"
        if re.match(r"field '.*' is not Optional", msg):
            msg = "must have a value, got null"
        m = re.match(r"Value '(.*)' is not a valid bool", msg)
        if m:
            msg = f"must be true or false, got {m.group(1)!r}"
        return f"{key}: {msg}" if key else msg
    msg = " ".join(str(ex).split())
    if "Ambiguous value for argument" in msg:
        arg = re.search(r"argument '([^']*)'", msg)
        return (f"{arg.group(1) if arg else 'override'}: several values need -m (--multirun) "
                "to sweep, or key=[a,b] for a list")
    return msg


