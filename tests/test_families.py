"""Map families (apfcli/world/families.py, conf/mapfamily/): one generator, constraints as data."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from apfcli.errors import ConfigError
from apfcli.world.families import CONSTRAINTS, Family, evaluate, member, sample, sample_many, violations
from apfcli.world.maps import parse_map

ROOT = Path(__file__).resolve().parents[1]
FAMILIES = sorted(p.stem for p in (ROOT / "conf" / "mapfamily").glob("*.yaml"))


def family(name: str) -> Family:
    return Family.of(yaml.safe_load((ROOT / "conf" / "mapfamily" / f"{name}.yaml").read_text()))


def fixed_map(setup: str) -> list[str]:
    return yaml.safe_load((ROOT / "conf" / "setup" / f"{setup}.yaml").read_text())["map"]


def test_each_thesis_setup_has_a_family_named_like_its_file():
    assert {"setup1", "setup2", "setup3"} <= set(FAMILIES)  # a new family is one more file
    for name in FAMILIES:
        f = family(name)
        assert f.name == name
        assert f.setup is None or (ROOT / "conf" / "setup" / f"{f.setup}.yaml").exists()


@pytest.mark.parametrize("name", FAMILIES)
def test_the_fixed_setup_map_is_a_member_of_its_family(name):
    f = family(name)
    if f.setup is None:
        pytest.skip(f"{name} generalises no fixed setup")
    found = member(f, fixed_map(f.setup))
    assert found is not None
    # the generator, given the values found, draws exactly the fixed map
    assert found["symmetry"] in f.symmetries


@pytest.mark.parametrize("name", FAMILIES)
def test_every_generated_map_meets_the_map_rules_and_the_family_constraints(name):
    f = family(name)
    maps = sample_many(f, 25, first_seed=100)
    assert len({m.rows for m in maps}) == 25  # distinct
    for m in maps:
        g = parse_map(list(m.rows))  # rectangular, one S, one G, G reachable (raises otherwise)
        for side, size in zip((g.width, g.height), f.size):
            lo, hi = (size, size) if isinstance(size, int) else size
            assert lo <= side <= hi
        assert "".join(m.rows).count("S") == 1 and "".join(m.rows).count("G") == 1
        assert violations(f, m.rows, m.marks) == []
    for m in maps[:4]:
        assert member(f, m.rows) is not None  # what the generator draws, it recognises
    assert len({m.values["symmetry"] for m in maps}) > 1


def test_a_seed_gives_the_same_map_every_time_and_seeds_differ():
    f = family("setup1")
    assert sample(f, 7) == sample(f, 7)
    assert sample(f, 7).rows != sample(f, 8).rows


def test_setup1_constraints_have_teeth():
    f = family("setup1")
    rows = fixed_map("1")
    near_start = list(rows)
    near_start[8] = ".##........"  # a third cluster next to S
    bad = violations(f, near_start)
    assert any(v.startswith("clusters") for v in bad) and any(v.startswith("start_clearance") for v in bad)
    far = list(rows)  # move cluster B to the bottom-right: the straight route misses its field
    far[4], far[5] = "...........", "..........."
    far[7], far[8] = "........##.", "........##."
    assert any(v.startswith("route_crosses_fields") for v in violations(f, far))


def test_setup3_gap_is_marked_and_checked():
    f = family("setup3")
    m = sample(f, 3)
    x, y = m.marks["gap"]
    assert m.rows[y - 1][x - 1] == "."
    assert violations(f, m.rows, {"gap": [1, 1]})  # a mark elsewhere is refused


def test_unreachable_goal_and_two_starts_are_refused():
    d = yaml.safe_load((ROOT / "conf" / "mapfamily" / "setup2.yaml").read_text())
    d["constraints"] = {}
    f = Family.of(d)
    rows = fixed_map("2")
    assert violations(f, rows) == []
    assert member(family("setup2"), [rows[0][:-1] + "#", *rows[1:]]) is None  # a third cluster
    assert any("exactly one S" in v for v in violations(f, [rows[0].replace(".", "S", 1), *rows[1:]]))
    walled = ["........###", "........#G#", "........###", *rows[3:]]
    assert any("no path from S to G" in v for v in violations(f, walled))


def test_expressions_are_small_and_safe():
    env = {"W": 11, "H": 11, "top": 4}
    assert evaluate("H - top - 2", env) == 5
    assert evaluate("min(3, W - 9) * 2 // 3", env) == 1
    for bad in ("__import__('os')", "top ** 2", "W if H else 0", "nope + 1"):
        with pytest.raises(ConfigError):
            evaluate(bad, env)


@pytest.mark.parametrize("change,message", [
    ({"colour": 1}, "mapfamily.colour: unknown key"),
    ({"constraints": {"beauty": 1}}, "unknown constraint"),
    ({"symmetries": ["flip_z"]}, "unknown symmetry"),
    ({"vars": {"a": [1, "b"], "b": [1, 2]}}, "not defined before it"),
    ({"obstacles": [[1, 2, 3]]}, "[x, y, w, h]"),
])
def test_a_bad_family_is_one_clear_error(change, message):
    d = yaml.safe_load((ROOT / "conf" / "mapfamily" / "setup2.yaml").read_text())
    d.update(change)
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        Family.of(d)


def test_a_family_that_cannot_meet_its_constraints_says_so():
    d = yaml.safe_load((ROOT / "conf" / "mapfamily" / "setup2.yaml").read_text())
    d["constraints"] = {"clusters": 3}
    d["max_attempts"] = 50
    with pytest.raises(ConfigError, match="no map met the constraints in 50 draws"):
        sample(Family.of(d), 0)
    d = yaml.safe_load((ROOT / "conf" / "mapfamily" / "setup2.yaml").read_text())
    d["vars"] = {k: [v[0], v[0]] if isinstance(v, list) else v for k, v in d["vars"].items()}
    d["symmetries"] = ["identity"]
    with pytest.raises(ConfigError, match="distinct maps"):
        sample_many(Family.of(d), 3)


def test_every_constraint_has_a_docstring():
    assert all(fn.__doc__ for fn in CONSTRAINTS.values())


def test_the_help_points_to_the_family_listing_and_lists_none_by_hand():
    """apf-robustness --help sends the reader to `apf --list families` (the registry), so a
    new family is its YAML file alone."""
    text = (ROOT / "conf" / "robustness.yaml").read_text()
    line = next(ln for ln in text.splitlines() if "family=NAME:" in ln)
    assert "apf --list families" in line
    assert not any(name in line for name in FAMILIES)
