"""Overrides that Hydra accepts but would not run as written (docs/model.md §9).

- A list for one of apf's config groups (`level=[1,2]`): Hydra would compose both options
  into one config (or fail deep inside on numbers); a run has one level, one map. Refused,
  pointing to a sweep (`-m level=1,2`).
- A dict for a dict-valued key (`potential.table={0:-10,2:-3}`): Hydra merges it into the
  default, so distance 1 would silently keep its -5. The override is refused unless the
  merge gives exactly the dict written (the same keys): what runs is what was typed.

apfcli/run/preflight.py calls both on every job of a command line.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from omegaconf import OmegaConf

from ..errors import ConfigError


def _parsed(overrides: list[str]):
    """(line, parsed override) of every override that might be a list or a dict: a plain
    value (`episodes=1`, overrides.plain_key) is neither, and is not parsed."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from .overrides import plain_key

    parser = None
    for line in overrides:
        if plain_key(line) is not None:
            continue
        parser = parser or OverridesParser.create()
        try:
            yield line, parser.parse_override(line)
        except Exception:  # Hydra reports it when it composes the config
            continue


def check_groups(overrides: list[str], single: Callable[[str], bool]) -> None:
    """ConfigError for a list given to one of apf's single-choice groups (`single(name)`:
    apfcli.run.config.SINGLE_GROUPS, the schema's)."""
    for _line, o in _parsed(overrides):
        key = o.key_or_group
        if single(key) and not o.is_sweep_override() \
                and isinstance(o.value(), list):
            items = ",".join(str(x) for x in o.value())
            raise ConfigError(f"{key}: takes one option, got the list "
                              f"{o.get_value_element_as_str()}; to run several, sweep them: "
                              f"apf -m {key}={items}")


def _keys(given: Any, composed: Any) -> bool:
    """composed (after Hydra's merge) has exactly the keys of given, at every depth."""
    if isinstance(given, dict) and isinstance(composed, dict):
        return (set(map(str, given)) == set(map(str, composed))
                and all(_keys(given[k], composed[_match(composed, k)]) for k in given))
    return True


def _match(d: dict, k: Any) -> Any:
    return next(x for x in d if str(x) == str(k))


def check_dicts(cfg, overrides: list[str]) -> None:
    """ConfigError for a dict override that Hydra merged into more than was written."""
    for _line, o in _parsed(overrides):
        if o.is_delete() or o.is_sweep_override() or not isinstance(o.value(), dict):
            continue
        key = o.key_or_group
        node = OmegaConf.select(cfg, key, throw_on_missing=False)
        if not OmegaConf.is_dict(node):
            continue
        composed = OmegaConf.to_container(node, resolve=True)
        given = o.value()
        if not _keys(given, composed):
            extra = sorted(map(str, set(map(str, composed)) - set(map(str, given))))
            raise ConfigError(
                f"{key}: {o.get_value_element_as_str()} would be merged into the default "
                f"(Hydra merges a dict given on the command line), keeping {', '.join(extra)} "
                f"as {{{', '.join(f'{k}: {composed[_match(composed, k)]}' for k in extra)}}}; "
                f"give the whole dict, every key")
