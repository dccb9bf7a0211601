"""`apf-robustness merge DIR...` (apfcli/robustness/merge.py): the maps of a study's shards,
written into several directories, become one study; anything that is not the same study
is refused with one line, exit status 2, nothing written."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from robustness_cli import run_cli
from sweep_outputs import untimed

from apfcli.robustness import outputs

ARGS = ["family=setup3", "maps=4", "seeds=1", "episodes=8", "workers=1", "progress=false",
        "plots=false", "claims=[setup3_path_through_gap]"]


@pytest.fixture(scope="module")
def whole(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("merge") / "whole"
    run_cli([*ARGS, f"out={out}"])
    return out


def split(whole: Path, root: Path, parts: dict[str, set[int]]) -> list[Path]:
    """Copies of the study, each holding only its share of the maps (as shards leave them)."""
    out = []
    for name, keep in parts.items():
        d = root / name
        shutil.copytree(whole, d, ignore=shutil.ignore_patterns(outputs.JSON, outputs.MARKDOWN, "*.png"))
        for p in (d / "maps").glob("*.json"):
            if int(p.stem) not in keep:
                p.unlink()
        out.append(d)
    return out


def test_merged_shards_are_the_whole_study(whole, tmp_path, capsys):
    a, b, c = split(whole, tmp_path, {"a": {0}, "b": {1, 3}, "c": {2, 3}})
    run_cli(["merge", str(a), str(b), str(c), "--no-plots"])
    err = capsys.readouterr().err
    assert "3 map(s) from 2 other DIR(s)" in err and "4/4 maps" in err
    got = json.loads((a / outputs.JSON).read_text())
    assert untimed(got) == untimed(json.loads((whole / outputs.JSON).read_text()))
    assert (a / outputs.MARKDOWN).exists()


def _refused(args: list[str], capsys) -> str:
    with pytest.raises(SystemExit) as e:
        run_cli(["merge", *args])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("apf-robustness merge: error:")
    return err


def test_shards_of_another_study_are_refused_and_nothing_is_written(whole, tmp_path, capsys):
    a, b = split(whole, tmp_path, {"a": {0, 1}, "b": {2, 3}})
    study = json.loads((b / "study.json").read_text())
    study["signature"]["settings"]["episodes"] = 9
    (b / "study.json").write_text(json.dumps(study))
    err = _refused([str(a), str(b)], capsys)
    assert f"{b} holds another study than {a}" in err and "settings" in err
    assert sorted(p.name for p in (a / "maps").iterdir()) == ["0000.json", "0001.json"]
    assert not (a / outputs.JSON).exists()


def test_a_map_with_other_results_is_refused(whole, tmp_path, capsys):
    a, b = split(whole, tmp_path, {"a": {0, 1}, "b": {1, 2}})
    p = b / "maps" / "0001.json"
    r = json.loads(p.read_text())
    r["verdicts"] = {k: "holds" if v != "holds" else "does not hold" for k, v in r["verdicts"].items()}
    p.write_text(json.dumps(r))
    err = _refused([str(a), str(b)], capsys)
    assert f"map 1 has other results in {b} than in {a}" in err
    assert not (a / "maps" / "0002.json").exists() and not (a / outputs.JSON).exists()


@pytest.mark.parametrize("what, message", [
    ("missing", "no such directory"),
    ("empty", "not a robustness study (no study.json)"),
    ("none", "the following arguments are required: DIR"),
])
def test_bad_directories_are_one_line(what, message, whole, tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    args = {"missing": [str(whole), str(tmp_path / "nope")], "empty": [str(tmp_path / "empty")],
            "none": []}[what]
    assert message in _refused(args, capsys)
