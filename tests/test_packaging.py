"""The wheel ships the whole tree and declares what it imports (a wheel install once lacked
apfcli.run.ui, and PyYAML was imported but not declared: editable installs hid both).

Cheap: setuptools' own configuration step, in-process as the build runs it (about 0.2 s),
and the imports read with ast. Building, installing outside the repository and running the
commands from there is .ci/wheel-check (`make wheel-check`, run by CI).
"""
from __future__ import annotations

import ast
import fnmatch
import re
import sys
import tomllib
import warnings
from importlib.metadata import packages_distributions
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# where each shipped folder of the tree goes in the wheel (setup.py)
TREES = {"apfcli": "apfcli", "conf": "apfcli.conf", "hydra_plugins": "hydra_plugins"}
# sub-packages that need an extra, and which (their module-level imports may need it)
EXTRA_PACKAGES = {"apfcli/gym": "gym"}


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
    """The Distribution as the build configures it (pyproject.toml and setup.py)."""
    setuptools = pytest.importorskip("setuptools")
    if tuple(int(x) for x in setuptools.__version__.split(".")[:2]) < (77, 0):
        pytest.skip("reading pyproject.toml's SPDX license needs setuptools>=77 (the dev extra)")
    from distutils.core import run_setup

    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(ROOT)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            d = run_setup("setup.py", stop_after="config")
    d.caught = [str(w.message) for w in caught]
    return d


def _shipped_files():
    for top in TREES:
        for f in sorted((ROOT / top).rglob("*")):
            if f.is_file() and "__pycache__" not in f.parts and f.suffix != ".pyc":
                yield top, f


def test_every_folder_with_code_or_yaml_is_a_package_of_the_wheel(dist):
    packages = set(dist.packages)
    missing = set()
    for top, f in _shipped_files():
        rel = f.parent.relative_to(ROOT / top)
        name = ".".join([TREES[top], *rel.parts])
        if f.suffix in (".py", ".yaml") and name not in packages:
            missing.add(f"{f.parent.relative_to(ROOT)} ({name})")
    assert not missing, f"folders the wheel would leave out: {sorted(missing)}"
    assert dist.package_dir.get("apfcli.conf") == "conf"


def test_every_data_file_is_package_data(dist):
    patterns = [p for ps in dist.package_data.values() for p in ps]
    left_out = [str(f.relative_to(ROOT)) for _, f in _shipped_files()
                if f.suffix != ".py" and not any(fnmatch.fnmatch(f.name, p) for p in patterns)]
    assert not left_out, f"files no package-data pattern ({patterns}) ships: {left_out}"


def test_hydra_plugins_stays_a_namespace_package(dist):
    # Hydra scans hydra_plugins.* of every installed plugin; an __init__.py would hide them
    assert not (ROOT / "hydra_plugins" / "__init__.py").exists()
    assert {"hydra_plugins", "hydra_plugins.apf_batched_launcher"} <= set(dist.packages)


def test_license_is_an_spdx_expression_and_setuptools_does_not_warn(dist):
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    assert not [w for w in dist.caught if "license" in w.lower()], dist.caught


def _requirement_names(reqs: list[str]) -> set[str]:
    return {_normal(re.match(r"[A-Za-z0-9._-]+", r).group(0)) for r in reqs}


def _normal(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def test_every_third_party_import_is_declared():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = _requirement_names(project["dependencies"])
    extras = {k: _requirement_names(v) for k, v in project["optional-dependencies"].items()}
    dists = packages_distributions()
    wrong = []
    for top in ("apfcli", "hydra_plugins"):
        for f in sorted((ROOT / top).rglob("*.py")):
            rel = f.relative_to(ROOT).as_posix()
            extra = next((e for p, e in EXTRA_PACKAGES.items() if rel.startswith(p + "/")), None)
            tree = ast.parse(f.read_text(encoding="utf-8"))
            module_level = {id(n) for n in tree.body}
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                for name in names:
                    mod = name.split(".")[0]
                    if mod in sys.stdlib_module_names or mod in TREES:
                        continue
                    candidates = {_normal(d) for d in dists.get(mod, [mod])}
                    # a module-level import loads with its module: a core dependency (or the
                    # extra of an optional sub-package); one inside a function, any extra
                    allowed = core | extras.get(extra, set()) if id(node) in module_level \
                        else core.union(*extras.values())
                    if not candidates & allowed:
                        wrong.append(f"{rel}:{node.lineno} imports {mod} ({'/'.join(sorted(candidates))})")
    assert not wrong, "imports pyproject.toml does not declare:\n" + "\n".join(wrong)
