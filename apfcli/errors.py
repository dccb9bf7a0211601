"""The exception of bad input (docs/model.md §9), and of a run that left float64.

Every module that can refuse input raises `ConfigError("<key or file>: <what is wrong>")`;
the command line turns it into one line on stderr and exit status 2. `NumericalError` is a
run whose numbers became NaN or infinite although its config passed every check: one line
and exit status 1. They live alone so that every layer can raise them.
"""
from __future__ import annotations


class ConfigError(ValueError):
    """Bad input: a message naming the key or file and what is wrong (docs/model.md §9)."""


class NumericalError(ArithmeticError):
    """A run's Q-values or metrics left float64 (NaN or ±inf): it has no result to write,
    and apf stops it with one line (docs/model.md §9)."""
