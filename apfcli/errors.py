"""The one exception of bad input (docs/model.md §9).

Every module that can refuse input raises `ConfigError("<key or file>: <what is wrong>")`;
the command line turns it into one line on stderr and exit status 2. It lives alone so the
world (maps) and the config can both raise it without importing each other.
"""
from __future__ import annotations


class ConfigError(ValueError):
    """Bad input: a message naming the key or file and what is wrong (docs/model.md §9)."""
