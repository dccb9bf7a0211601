"""The Python API refuses what the command line refuses, with the same line (docs/model.md §9).

`train(...)` and `from_dict(...)` take the command line's keys as keyword arguments. Every
bad input the command line's examples show (tests/error_examples.py, the lines of
docs/troubleshooting.md) and the API's own cases (a typo in a key, a bool or None where a
number belongs) must raise `apfcli.ConfigError` — never one of Hydra's exceptions — with the
line `apf` prints for the same input, and before any training.
"""
from __future__ import annotations

import pytest
from error_examples import EXAMPLES, FILES, _cwd

import apfcli
from apfcli.run.config import register_configs
from apfcli.run.preflight import check_command_line

# (the command line's text, the same input as Python keyword arguments)
API_CASES = [
    ("levle=3b", {"levle": "3b"}),
    ("level=9", {"level": "9"}),
    ("level=9", {"level": 9}),
    ("seeds=true", {"seeds": True}),
    ("kappa=null", {"kappa": None}),
    ("potential.table={0:-8}", {"potential.table": {0: -8}}),
    ("episodes=1.5", {"episodes": 1.5}),
    ("level=[1,2]", {"level": [1, 2]}),
    ("setup.nope=1", {"setup.nope": 1}),
]


def as_kwargs(example: str) -> dict:
    """A command line's overrides as the Python values a caller would pass."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    return {o.key_or_group: o.value() for o in map(parser.parse_override, example.split())}


# the Python API writes no run directory, so hydra.* examples (where a run is written) are
# the command line's alone
CASES = [(ex, as_kwargs(ex)) for ex in EXAMPLES
         if not ex.startswith("-") and not ex.startswith("hydra.")] + API_CASES


@pytest.fixture()
def scratch(tmp_path):
    """A directory holding the map files the examples name, as the current directory."""
    for name, text in FILES.items():
        (tmp_path / name).write_text(text)
    register_configs()
    with _cwd(tmp_path):
        yield tmp_path


def cli_line(example: str) -> str:
    with pytest.raises(apfcli.ConfigError) as e:
        check_command_line(example.split())
    return str(e.value)


@pytest.mark.parametrize("example, kwargs", CASES, ids=[c[0] + f"[{i}]" for i, c in enumerate(CASES)])
def test_the_api_refuses_what_the_cli_refuses_with_its_line(scratch, monkeypatch, example, kwargs):
    from apfcli.run import training as run

    trained = []
    monkeypatch.setattr(run, "train_agents", lambda *a, **k: trained.append(1))
    want = cli_line(example)
    for call in (apfcli.train, apfcli.from_dict):
        with pytest.raises(apfcli.ConfigError) as e:
            call(**kwargs)
        assert type(e.value) is apfcli.ConfigError and str(e.value) == want, (call, kwargs)
    assert not trained


def test_a_whole_dict_is_taken_as_given():
    """The dict check refuses a partial dict only: the whole one runs as written."""
    cfg = apfcli.from_dict(**{"potential.table": {0: -8, 1: -4, 2: -2}})
    assert {int(k): v for k, v in cfg.potential.table.items()} == {0: -8.0, 1: -4.0, 2: -2.0}
