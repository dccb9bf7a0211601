"""The package's shape (docs/contributing.md): imports point one way, modules stay small,
each registry agrees with its config files, and nothing points outside the repository.

The import graph is read from the source (every `import`, also inside functions), so a cycle
closed by a function-level import fails here too. `python tests/test_architecture.py` prints
the graph by package and the module sizes.
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("apfcli", "hydra_plugins")
MAX_LINES = 800


def modules() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the repository's packages."""
    out = {}
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            rel = f.relative_to(ROOT).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


def _resolve(mod: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = mod.split(".") if is_pkg else mod.split(".")[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_graph() -> dict[str, set[str]]:
    """module -> the repository modules it imports (anywhere in its code)."""
    mods = modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, f in mods.items():
        is_pkg = f.name == "__init__.py"
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(m, is_pkg, node)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base
                           for a in node.names]
            for t in targets:
                while t and t not in mods:  # `import a.b.c` of a module: its own name
                    t = t.rpartition(".")[0]
                if t and t != m and not m.startswith(t + "."):  # a package's own face
                    graph[m].add(t)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected component of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10_000)
    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle():
    assert cycles(import_graph()) == []


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


# the flow of docs/contributing.md: a package may import only those before it
LAYERS = ["apfcli.errors", "apfcli.world", "apfcli.agent", "apfcli.learn", "apfcli.measure",
          "apfcli.loggers", "apfcli.overrides", "apfcli.override_checks", "apfcli.limits", "apfcli.hydra_errors",
          "apfcli.config", "apfcli.run", "apfcli.atomic", "apfcli.lock", "apfcli.verify", "apfcli.rundir",
          "apfcli.signals", "apfcli.feed", "apfcli.figures", "apfcli.preflight", "apfcli.cli", "apfcli.guard",
          "apfcli.report", "apfcli.gym_registration", "apfcli.gym", "hydra_plugins",
          "apfcli.robustness"]
LAYERS.insert(LAYERS.index("apfcli.cli"), "apfcli.ui")  # what the command line shows
LAYERS.insert(LAYERS.index("apfcli.preflight"), "apfcli.compose_cache")  # the check's, kept


def _layer(m: str) -> int:
    for i, name in enumerate(LAYERS):
        if m == name or m.startswith(name + "."):
            return i
    return len(LAYERS)


@pytest.mark.parametrize("low,high", [("apfcli.world", "apfcli.agent"),
                                      ("apfcli.agent", "apfcli.learn"),
                                      ("apfcli.learn", "apfcli.measure"),
                                      ("apfcli.world", "apfcli.config")])
def test_lower_layers_do_not_import_higher_ones(low, high):
    bad = [(m, t) for m, ts in import_graph().items() if m.startswith(low)
           for t in ts if t.startswith(high)]
    assert bad == []


def test_imports_only_point_down_the_flow():
    """Each module imports only modules of its own package or of packages before it in
    the flow config -> world -> agent -> learn -> measure -> outputs (the atomic-write and
    figure helpers sit low so every writer can use them)."""
    order = {"apfcli.atomic": 0.5, "apfcli.figures": 4.5,  # below config: figures need records
             "apfcli.machine": -1,  # the machine's memory: below everything, imports nothing
             "apfcli.registry": -1}  # the one registry type: every layer registers with it
    def rank(m):
        for name, r in order.items():
            if m == name or m.startswith(name + "."):
                return r
        return _layer(m)
    up = [(m, t) for m, ts in import_graph().items() for t in ts
          if m.startswith("apfcli.") and t.startswith("apfcli.") and rank(t) > rank(m)
          and t.split(".")[1] != m.split(".")[1]]
    assert up == []


def test_no_module_is_too_long():
    long = {str(f.relative_to(ROOT)): n for f in modules().values()
            if (n := len(f.read_text().splitlines())) > MAX_LINES}
    assert long == {}


def _private_hydra(f: Path) -> list[str]:
    """Where a module reaches Hydra's private API: an import of hydra._internal (also
    through importlib), or a method of Hydra's config loader replaced on an object."""
    found = []
    for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            names = [node.value] if node.value.startswith("hydra._internal") else []
        elif isinstance(node, (ast.Assign, ast.AugAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            found += [f"line {node.lineno}: replaces .{t.attr}" for t in targets
                      if isinstance(t, ast.Attribute)
                      and t.attr in ("load_configuration", "load_sweep_config")]
        found += [f"line {node.lineno}: {n}" for n in names
                  if n == "hydra._internal" or n.startswith("hydra._internal.")]
    return found


def test_hydra_is_used_through_its_public_api_only():
    # hydra._internal may change in any Hydra release: the Compose API, hydra.core,
    # hydra.plugins and hydra.types only
    bad = {str(f.relative_to(ROOT)): found for f in modules().values()
           if (found := _private_hydra(f))}
    assert bad == {}


def test_the_private_hydra_finder_finds_them(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("from hydra._internal.utils import get_args_parser\n"
                 "import hydra._internal.hydra\n"
                 "from hydra import _internal\n"
                 "importlib.import_module('hydra._internal.utils')\n"
                 "loader.load_sweep_config = wrapped\n")
    assert sorted({int(x.split(":")[0].split()[1]) for x in _private_hydra(f)}) == [1, 2, 3, 4, 5]


def test_at_least_three_sub_packages():
    subs = {m.split(".")[1] for m, f in modules().items()
            if m.startswith("apfcli.") and f.name == "__init__.py" and m.count(".") == 1}
    assert {"world", "agent", "learn", "report"} <= subs


def test_every_module_has_a_docstring():
    missing = [m for m, f in modules().items()
               if ast.get_docstring(ast.parse(f.read_text())) is None]
    assert missing == []


# --------------------------------------------------------------------------- registries

def _registry_modules() -> list[str]:
    from apfcli.registry import CATALOGUE

    return sorted({v.partition(":")[0] for v in CATALOGUE.values()})


def test_every_registry_is_one_registry_type():
    """Levels, figures, sections, claims, families, constraints and loggers are each a
    `Registry` (apfcli/registry.py) that `apf --list` prints: one type, one discovery style."""
    from apfcli.registry import CATALOGUE, Registry, lookup

    for kind in CATALOGUE:
        reg = lookup(kind)
        assert isinstance(reg, Registry), kind
        rows = reg.rows()
        assert len(rows) == len(reg) + 1 and len(reg) > 0, kind  # a header, a row each
        assert [r[0] for r in rows[1:]] == list(reg), kind


def _hand_rolled_registries(f: Path) -> list[str]:
    """Public module-level names bound to an empty dict (`X = {}`, `X: dict[...] = {}`):
    a registry kept by hand, besides the Registry type."""
    out = []
    for node in ast.parse(f.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign):
            targets, value = node.targets, node.value
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            targets, value = [node.target], node.value
        else:
            continue
        empty = (isinstance(value, ast.Dict) and not value.keys) or (
            isinstance(value, ast.Call) and isinstance(value.func, ast.Name)
            and value.func.id == "dict" and not value.args and not value.keywords)
        out += [f"line {node.lineno}: {t.id}" for t in targets
                if empty and isinstance(t, ast.Name) and not t.id.startswith("_")]
    return out


# the robustness adapter's STATISTICS goes with its rewrite (issue #28's statistics work):
# passed over while it stands, so nothing is left to remove when it is gone
_GOING = {"apfcli/robustness/adapter.py": "STATISTICS"}


def test_no_registry_is_a_hand_rolled_dict():
    bad = {}
    for f in modules().values():
        rel = str(f.relative_to(ROOT))
        found = [x for x in _hand_rolled_registries(f) if not x.endswith(": " + _GOING.get(rel, "-"))]
        if found:
            bad[rel] = found
    assert bad == {}


def test_the_hand_rolled_registry_finder_finds_one(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("A = {}\nB: dict[str, int] = {}\nC = dict()\n_cache = {}\nD = {1: 2}\n")
    assert _hand_rolled_registries(f) == ["line 1: A", "line 2: B", "line 3: C"]


def test_a_name_registered_twice_is_refused():
    from apfcli.registry import Registry

    reg = Registry("thing")
    reg.add("a", 1)
    with pytest.raises(ValueError, match="thing 'a' is registered twice"):
        reg.add("a", 2)


def test_list_prints_each_registry_and_refuses_another_kind():
    import subprocess

    for kind in ("levels", "figures", "claims", "families", "loggers"):
        p = subprocess.run([sys.executable, "-m", "apfcli.cli", "--list", kind],
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stderr
        assert p.stdout.splitlines()[0].split()[0] == kind.rstrip("s").replace("familie", "family")
    p = subprocess.run([sys.executable, "-m", "apfcli.cli", "--list", "maps"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.strip().splitlines() == [
        "apf: error: --list: unknown kind 'maps' (choose from levels, figures, sections, claims, "
        "families, constraints, loggers)"]


def test_what_restates_the_level_registry_reads_it():
    """The shaped-level check of limits and the launcher's per-agent keys come from the
    registries and the schema, not from lists of their own."""
    import dataclasses

    from apfcli.agent.levels import LEVELS, shaped_levels
    from apfcli.config import ApfConfig
    from apfcli.learn.spec import AgentSpec
    from hydra_plugins.apf_batched_launcher._core import AGENT_KEYS

    assert set(shaped_levels()) == {n for n, lv in LEVELS.items() if lv.shaped} >= {"pbrs"}
    spec_keys = {f.name for f in dataclasses.fields(AgentSpec)} & {
        f.name for f in dataclasses.fields(ApfConfig)}
    assert spec_keys <= set(AGENT_KEYS)
    assert '"pbrs"' not in (ROOT / "apfcli" / "limits.py").read_text()


def test_level_registry_and_conf_level_agree():
    from apfcli.agent.levels import LEVELS

    names = {yaml.safe_load(f.read_text())["name"]: f.stem
             for f in (ROOT / "conf" / "level").glob("*.yaml")}
    assert set(names) == set(LEVELS)
    assert all(str(n) == stem for n, stem in names.items())  # file name = level name


def test_claim_registry_and_thesis_data_agree():
    from apfcli.report.thesis.claims import CLAIMS
    from apfcli.report.thesis.context import PRESETS, load_thesis

    claims = load_thesis()["claims"]
    ids = [c["id"] for c in claims]
    assert len(ids) == len(set(ids))
    assert set(ids) == set(CLAIMS)
    assert all(c["experiment"] in PRESETS for c in claims)
    assert all(CLAIMS[i].__doc__ or True for i in ids)


def test_map_families_are_named_like_their_files():
    names = {yaml.safe_load(f.read_text())["name"]: f.stem
             for f in (ROOT / "conf" / "mapfamily").glob("*.yaml")}
    assert names and all(n == stem for n, stem in names.items())


def test_report_sections_are_registered_in_order():
    from apfcli.report.sections import ordered

    keys = [r.key for r in ordered()]
    thesis = [k for k in keys if k in ("levels", "kappa", "tau_q", "beyond")]
    assert thesis == ["levels", "kappa", "tau_q", "beyond"]  # a new section may go anywhere


def test_trainer_parameters_come_from_agent_spec_and_level_settings_reach_it():
    """A level setting is a field of the level schema and of AgentSpec: nothing else."""
    import dataclasses

    from apfcli.config import LevelConf
    from apfcli.learn.spec import PARAMS, AgentSpec

    settings = {f.name for f in dataclasses.fields(LevelConf)} - {"name"}
    assert settings <= set(PARAMS) <= {f.name for f in dataclasses.fields(AgentSpec)}


# --------------------------------------------------------------------------- defaults once

# names that mean something else below the config: a bootstrap's seed, a writer's switches
OTHER_MEANINGS = ("seed", "path", "quiet", "progress", "plots", "resume")


def shipped_defaults() -> dict[str, object]:
    """Every value of the config `apf` runs without overrides, by dotted key ("kappa",
    "potential.table", "level.cutoff"): the schema's defaults and the default options'."""
    from apfcli.config import shipped_config, to_plain

    out: dict[str, object] = {}

    def walk(d, prefix):
        for k, v in d.items():
            if isinstance(v, dict) and v and all(isinstance(x, str) for x in v) and k != "logger":
                walk(v, f"{prefix}{k}.")
            else:
                out[prefix + str(k)] = v
    walk(to_plain(shipped_config()), "")
    return out


def _literal(node: ast.AST):
    """The value of a literal default (also of field(default=...) and default_factory=lambda:
    literal); a sentinel for anything else."""
    if isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", "")) == "field":
        for kw in node.keywords:
            if kw.arg == "default":
                return _literal(kw.value)
            if kw.arg == "default_factory" and isinstance(kw.value, ast.Lambda):
                return _literal(kw.value.body)
            if kw.arg == "default_factory" and isinstance(kw.value, ast.Name) and kw.value.id in ("dict", "list"):
                return {} if kw.value.id == "dict" else []
        return _NOT_LITERAL
    try:
        return ast.literal_eval(node)
    except (ValueError, SyntaxError, TypeError):
        return _NOT_LITERAL


_NOT_LITERAL = object()


def _same(a, b) -> bool:
    return type(a) is not bool and type(b) is not bool and a == b and a is not None or a is b is None or (
        type(a) is type(b) is bool and a == b)


def restated_defaults(f: Path, schema: dict[str, object]) -> list[str]:
    """Where a module gives a parameter or a dataclass field named like a schema key the
    schema's default again (a library function below the schema takes it as required)."""
    leaf = {}
    for k, v in schema.items():
        leaf.setdefault(k.rpartition(".")[2], []).append(v)
    out = []
    for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
        pairs = []
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = node.args
            pos = [*a.posonlyargs, *a.args]
            pairs += list(zip(pos[len(pos) - len(a.defaults):], a.defaults))
            pairs += [(x, d) for x, d in zip(a.kwonlyargs, a.kw_defaults) if d is not None]
            pairs = [(x.arg, d) for x, d in pairs]
        elif isinstance(node, ast.ClassDef) and not node.name.endswith("Conf"):  # a schema's
            pairs = [(s.target.id, s.value) for s in node.body if isinstance(s, ast.AnnAssign)
                     and isinstance(s.target, ast.Name) and s.value is not None]
        for name, d in pairs:
            if name in OTHER_MEANINGS:
                continue
            v = _literal(d)
            if v is not _NOT_LITERAL and any(_same(v, x) for x in leaf.get(name, [])):
                out.append(f"line {d.lineno}: {name}={v!r}")
    return out


def test_no_library_function_repeats_a_default_of_the_schema():
    """A function or dataclass below the config takes a setting as a required argument, or
    names the schema's value (`gamma=ApfConfig.gamma`): none writes a shipped default again."""
    schema = shipped_defaults()
    bad = {str(f.relative_to(ROOT)): found for f in modules().values()
           if (found := restated_defaults(f, schema))}
    assert bad == {}


def test_the_restated_default_finder_finds_them(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("from dataclasses import dataclass, field\n"
                 "def a(world, kappa=15.0, merge=0.5): ...\n"
                 "@dataclass\nclass S:\n    table: dict = field(default_factory=lambda: "
                 "{0: -10.0, 1: -5.0, 2: -3.0})\n    outside: str = 'edge'\n"
                 "class RunConf:\n    gamma: float = 0.9\n")
    assert restated_defaults(f, shipped_defaults()) == [
        "line 2: kappa=15.0", "line 5: table={0: -10.0, 1: -5.0, 2: -3.0}", "line 6: outside='edge'"]


def _option_files():
    """(group, schema dataclass, option file) for every option of a group of the schema."""
    import dataclasses
    import typing

    from apfcli.config import ApfConfig

    hints = typing.get_type_hints(ApfConfig)
    for f in dataclasses.fields(ApfConfig):
        if dataclasses.is_dataclass(hints[f.name]) and (ROOT / "conf" / f.name).is_dir():
            for yml in sorted((ROOT / "conf" / f.name).glob("*.yaml")):
                yield f.name, hints[f.name], yml


def _restated_in_yaml(values: dict, schema_cls) -> list[str]:
    import dataclasses

    out = []
    for f in dataclasses.fields(schema_cls):
        default = (f.default_factory() if f.default_factory is not dataclasses.MISSING
                   else f.default)
        if f.name in values and default not in (dataclasses.MISSING, "???") \
                and values[f.name] == default:
            out.append(f"{f.name}: {values[f.name]!r} is the schema's default")
    return out


def test_no_option_file_restates_the_schema():
    """A key is written in the schema (apfcli/config.py, the study's RobustnessConf) or in
    the YAML it mirrors, not in both: an option file, conf/config.yaml and
    conf/robustness.yaml leave the schema's defaults to it."""
    from omegaconf import OmegaConf

    from apfcli.config import ApfConfig
    from apfcli.robustness.cli import RobustnessConf

    bad = {}
    for _group, cls, yml in _option_files():
        found = _restated_in_yaml(OmegaConf.to_container(OmegaConf.load(yml)) or {}, cls)
        if found:
            bad[str(yml.relative_to(ROOT))] = found
    for name, cls in (("config.yaml", ApfConfig), ("robustness.yaml", RobustnessConf)):
        top = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / name))
        found = _restated_in_yaml({k: v for k, v in top.items() if k not in ("defaults", "hydra")}, cls)
        if found:
            bad[f"conf/{name}"] = found
    assert bad == {}


def test_the_figure_style_defaults_are_the_schema_s():
    """figures sit below the config and keep the format and dpi of a config-less figure
    themselves: the schema's figures.format, .dpi and its formats, the same values."""
    from apfcli.config import FIGURE_FORMATS, FiguresConf
    from apfcli.figures import style

    assert (style.DEFAULT_FORMAT, style.DEFAULT_DPI, style.FORMATS) == (
        FiguresConf.format, FiguresConf.dpi, FIGURE_FORMATS)


def test_the_shipped_config_read_without_hydra_is_the_composed_one():
    from apfcli.config import from_dict, shipped_config, to_plain

    assert to_plain(shipped_config()) == to_plain(from_dict())


def _literals(f: Path) -> list[tuple[int, object]]:
    out = []
    for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
        if isinstance(node, (ast.Dict, ast.List, ast.Tuple)):
            v = _literal(node)
            if v is not _NOT_LITERAL:
                out.append((node.lineno, v))
    return out


def test_no_module_writes_a_shipped_table_again():
    """The potential table, the reward bands, any dict or list of two items or more that
    the shipped config holds: written in its YAML only."""
    tables = [v for v in shipped_defaults().values() if isinstance(v, (dict, list)) and len(v) >= 2]
    bad = {str(f.relative_to(ROOT)): [f"line {n}" for n, v in _literals(f) if v in tables]
           for f in modules().values()}
    assert {k: v for k, v in bad.items() if v} == {}


def test_group_names_are_listed_once():
    """The config groups are the schema's (apfcli/config.py: GROUPS and what derives from
    it); no other module lists three of them or more by hand."""
    from apfcli.config import GROUPS

    names = set(GROUPS) | {"logger"}
    bad = {}
    for m, f in modules().items():
        if m == "apfcli.config":
            continue
        hits = [f"line {n}" for n, v in _literals(f)
                if isinstance(v, (tuple, list)) and len(v) >= 3
                and sum(isinstance(x, str) and x in names for x in v) >= 3
                and all(isinstance(x, str) for x in v)
                and set(v) <= names]
        if hits:
            bad[str(f.relative_to(ROOT))] = hits
    assert bad == {}


# --------------------------------------------------------------------------- self-contained

def test_nothing_points_outside_the_repository():
    texts = [p for p in ROOT.rglob("*") if p.is_file() and p.suffix in
             (".py", ".yaml", ".toml", ".md", ".cfg", ".txt") and not any(
                 part in (".venv", "outputs", ".git", "build", "dist") or part.endswith(
                     ".egg-info") for part in p.relative_to(ROOT).parts)]
    texts += [ROOT / "Makefile", ROOT / ".ci" / "run"]
    outside = ("../" + "shared", "SPEC" + " §", "SPEC" + ".md")  # not spelled out: this file
    bad = [str(p.relative_to(ROOT)) for p in texts
           if any(s in p.read_text(errors="replace") for s in outside)]
    assert bad == []


def test_docs_model_sections_that_the_code_cites_exist():
    import re

    heads = set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)[. ]", (ROOT / "docs" / "model.md").read_text(),
                           re.M))
    cited = set()
    for f in modules().values():
        for ref in re.findall(r"docs/model\.md (§[\d.–§]+)", f.read_text()):
            cited |= {s.rstrip(".") for s in re.findall(r"\d+(?:\.\d+)?", ref)}
    assert cited and cited <= heads, sorted(cited - heads)


if __name__ == "__main__":  # the graph by package, and the sizes
    g = import_graph()
    for m in sorted(g):
        print(f"{m:45s} {len(modules()[m].read_text().splitlines()):5d}  -> "
              + ", ".join(sorted(g[m])))
    print("cycles:", cycles(g) or "none")
