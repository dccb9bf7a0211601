"""Structured configs (Hydra ConfigStore schemas) and the one validation step.

The dataclasses give Hydra type checking of every key; `validate` checks ranges and
everything a type cannot express (docs/model.md §9). Both work without the command line:
`from_dict` builds a validated config from a plain dict, so the library is usable from
Python directly. Level names come from the level registry (apfcli/agent/levels.py), the
map check from apfcli/world/maps.py, the bounds from resources from apfcli/run/limits.py.
"""
from __future__ import annotations

import contextlib
import math
import re
import typing
from dataclasses import dataclass, field, fields
from typing import Any, Callable, Optional

from omegaconf import MISSING, DictConfig, OmegaConf

from ..errors import ConfigError
from . import limits
from .limits import INT64_MAX, LimitsConf
from .overrides import format_value, quote_group_numbers

# The level registry and the map reader are imported where they are used (validate,
# map_rows): the schema alone (`apf --help`, the README's key table) needs neither numpy
# nor the world.


def doc(help: str, default: Any = MISSING, *, factory: Optional[Callable[[], Any]] = None,
        group: bool = False) -> Any:
    """A schema field with its one-line meaning: the one text `apf --help` and the README's
    key tables show (apfcli/run/ui/help.py); `group`: a config group with one option (conf/<name>/)."""
    meta = {"help": help, "group": True} if group else {"help": help}
    if factory is not None:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)


@dataclass
class SetupConf:
    """The `setup` group: the map, as rows or as a file (docs/model.md §1)."""

    name: str = doc("the option's name", MISSING)
    map: list[str] = doc("the map's rows, top row first: `.` free, `#` obstacle, one `S`, one `G`",
                         factory=list)
    path: Optional[str] = doc("a map file, read instead of `map` (setup=file)", None)


@dataclass
class LevelConf:
    """The `level` group: the level's name and its own settings (docs/model.md §6)."""

    name: str = doc("the option's name", MISSING)
    pnet_boost: float = doc("softmax levels add pnet_boost·|P_act| to the potential action "
                            "(thesis Fig. 5.15, docs/model.md §6.5)", 0.0)
    cutoff: float = doc("cells with P <= cutoff are unsafe", -10.0)


@dataclass
class PotentialConf:
    """The `potential` group: the cluster potential by distance, merging, the belief's prior (§4)."""

    name: str = doc("the option's name", MISSING)
    # every option (conf/potential/*.yaml) gives every key: the values are written there
    table: dict[int, float] = doc("potential by Chebyshev distance to a cluster", MISSING)
    merge: float = doc("factor where the fields of clusters overlap, in (0, 10]", MISSING)
    prior: str = doc("`sensed`: the agent discovers obstacles; `full`: it knows the map", MISSING)
    outside: str = doc("the field beyond the grid's edge: `edge` or `zero`", MISSING)
    goal_attraction: dict[int, float] = doc("potential by distance to the goal (off when empty)",
                                            MISSING)


@dataclass
class Band:
    """One position-reward band: cells with lower <= Φ < upper get `reward` (§3)."""

    lower: float = MISSING
    upper: float = MISSING
    reward: float = MISSING


@dataclass
class RewardConf:
    """The `reward` group: thesis Table 5.2 as data (docs/model.md §3)."""

    # the values are the option's (conf/reward/thesis.yaml: thesis Table 5.2)
    name: str = doc("the option's name", MISSING)
    step: float = doc("every move", MISSING)
    obstacle_hit: float = doc("hitting an obstacle", MISSING)
    wall_hit: float = doc("hitting the grid's edge", MISSING)
    goal: float = doc("reaching the goal", MISSING)
    near_obstacle: float = doc("ending a move next to an obstacle", MISSING)
    bands: list[Band] = doc("position rewards: cells with lower <= Φ < upper get reward",
                            factory=list)


@dataclass
class EpsilonConf:
    """The `epsilon` group: the exploration schedule (docs/model.md §5.3)."""

    name: str = doc("the option's name", MISSING)
    kind: str = doc("`decay` (ε = a·b^-n + c), `restart` or `constant`", MISSING)
    # a, b, c: thesis Eq. 5.4 (conf/epsilon/thesis.yaml takes them from here)
    a: float = doc("decay: ε's initial height above c", 0.6)
    b: float = doc("decay: ε's base (>= 1)", 1.0015)
    c: float = doc("decay: ε's floor", 0.0)
    residual: float = doc("restart: raise ε again once it is within this of c", 0.05)
    value: float = doc("constant: ε", 0.1)


@dataclass
class GoalConf:
    """What reaching the goal means (docs/model.md §2.4)."""

    condition: str = doc("`no_overshoot` (G_sim, Eq. 7.1) or `stop` (v = 0)", "no_overshoot")


@dataclass
class StartConf:
    """Random starts for the first episodes (docs/model.md §2.5)."""

    random_episodes: int = doc("the first N episodes start on a random free cell", 0)
    region: Optional[list[int]] = doc("`[x0,y0,x1,y1]`: where they start (null: anywhere)",
                                      None)


@dataclass
class FiguresConf:
    """How figures are written (apfcli/figures/style.py); no part of a run's results."""

    format: str = doc("`png`, `svg` or `pdf` (vector: text stays text)", "png")
    # print-ready raster; the layouts are fixed in inches, so only pixels grow
    dpi: int = doc("pixels per inch of a PNG (and of dense images in svg/pdf), 50–1200", 200)


FIGURE_FORMATS = ("png", "svg", "pdf")


@dataclass
class EscapeConf:
    """The `escape` group: how an agent gets out of local minima of its potential
    (docs/model.md §6.12). `none` (default) does nothing; `water` is Xie et al.'s virtual
    water flow, with its parameters as data (apfcli/agent/escape.py: EscapeSpec)."""

    name: str = doc("the option's name (none: off; any other is the water flow)", MISSING)
    fill: float = doc("water added at a detected local minimum (Xie's speed of filling)", 1.0)
    neighbours: str = doc("`reachable` (the cells ŝ_a of the 9 actions) or `adjacent`",
                          "reachable")
    test: str = doc("`strict` (Xie), `level` (a flat floor counts) or `stuck` (did not leave "
                    "its cell)", "strict")
    persist: bool = doc("the water stays from one episode to the next", True)
    drain: float = doc("fraction of the water that drains at each episode start, in [0, 1]", 0.0)
    calm: float = doc("the field felt in a wet cell: |P_act| − calm·W (0: all of it)", 0.0)


@dataclass
class ApfConfig:
    """The whole config of one run: the groups and every top-level key. Each field's `help`
    is its meaning in `apf --help` and the README; its default is the key's default."""

    setup: SetupConf = doc("config group: the map (`file` reads `setup.path`)", MISSING, group=True)
    level: LevelConf = doc("config group: the level of autonomy", MISSING, group=True)
    potential: PotentialConf = doc("config group: the potential field and the agent's prior",
                                   MISSING, group=True)
    reward: RewardConf = doc("config group: the reward table", MISSING, group=True)
    epsilon: EpsilonConf = doc("config group: the exploration schedule", MISSING, group=True)
    escape: EscapeConf = doc("config group: an escape from local minima (docs/escape.md)", MISSING, group=True)
    goal: GoalConf = doc("what reaching the goal means", factory=GoalConf)
    start: StartConf = doc("random starts", factory=StartConf)
    limits: LimitsConf = doc("what one job may take: memory, moves, map side (apfcli/run/limits.py)",
                             factory=LimitsConf, group=True)
    # which levels read kappa, q, tau: their registry (apf --list levels; the README's table)
    kappa: float = doc("the potential action where |P_act| ≥ κ", 15.0)
    q: float = doc("potential gain (also of q_init=potential)", 40.0)
    tau: float = doc("softmax temperature (> 0)", 5.0)
    alpha: float = doc("learning rate in (0, 1]; not stated in the thesis", 0.1)
    gamma: float = doc("discount in [0, 1]; not stated in the thesis", 0.9)
    episodes: int = doc("episodes per seed", 2500)
    max_steps: int = doc("moves per episode at most", 50)
    eval_every: int = doc("every N-th episode runs with ε = 0 (and learns)", 100)
    vmax: int = doc("velocity bound per axis", 3)
    seed: int = doc("first seed: seeds are seed … seed+seeds-1", 0)
    seeds: int = doc("seeds of one job, trained as one batch", 1)
    plots: bool = doc("false: no figures (apf-report can draw them later)", True)
    figures: FiguresConf = doc("figure files", factory=FiguresConf)
    progress: bool = doc("a progress bar, or a line now and then in a log", True)
    resume: bool = doc("skip jobs already complete with the same config", False)
    # Q's initial values: uniform in [1e-4, 1e-3] (Appendix A), or that plus q * P(s_a), the
    # P-table of the agent's initial belief at the cell predicted for action a (Wiewiora 2003)
    q_init: str = doc("`uniform`, or `potential`: + q·P(ŝ_a) (Wiewiora 2003)", "uniform")
    quiet: bool = doc("print nothing but warnings and errors", False)
    # the `logger` group: {backend: its settings}, checked by apfcli.loggers (docs/tracking.md)
    logger: dict[str, Any] = doc("config group: experiment loggers (docs/tracking.md)", factory=dict)


# the groups no field of the schema holds: what they are, and how they are chosen (apf --help)
EXTRA_GROUPS = {
    "experiment": ("a sweep preset, for apf -m (docs/reproducing.md)", "+experiment"),
    "variant": ("one point of a preset that is not a grid (table7_1, beyond)", "+variant"),
}
# apf's config groups, named once: the schema's fields marked `group` (one option each: a
# list for one is refused, apfcli/run/override_checks.py), then the extra ones
SINGLE_GROUPS = tuple(f.name for f in fields(ApfConfig) if f.metadata.get("group"))
GROUPS = (*SINGLE_GROUPS, *EXTRA_GROUPS)
# the groups whose option carries its name (setup.name, level.name): a report's keys
NAMED_GROUPS = tuple(g for g in SINGLE_GROUPS if "name" in {
    x.name for x in fields(typing.get_type_hints(ApfConfig)[g])})
Q_INITS = ("uniform", "potential")


def shipped_config() -> DictConfig:
    """The config `apf` runs without overrides, read without Hydra: the schema's defaults and
    the default option of each group (conf/config.yaml's defaults list). For what composes
    nothing — the Gymnasium env's settings, tests that build the library's objects — so the
    defaults stay written once; tests/test_architecture.py checks it is what Hydra composes."""
    global _SHIPPED
    if _SHIPPED is None:
        from importlib import resources

        conf = resources.files("apfcli.conf")
        primary = OmegaConf.create(conf.joinpath("config.yaml").read_text(encoding="utf-8"))
        groups = {f.name for f in fields(ApfConfig)}
        cfg = OmegaConf.structured(ApfConfig)
        for item in primary.defaults:
            if OmegaConf.is_dict(item):
                ((group, option),) = item.items()
                if group in groups:
                    text = conf.joinpath(group, f"{option}.yaml").read_text(encoding="utf-8")
                    cfg = OmegaConf.merge(cfg, {group: OmegaConf.create(text) or {}})
        cfg = OmegaConf.merge(cfg, {k: v for k, v in primary.items() if k not in ("defaults", "hydra")})
        OmegaConf.set_readonly(cfg, True)
        _SHIPPED = cfg
    return _SHIPPED


_SHIPPED: Optional[DictConfig] = None


def register_configs() -> None:
    """Register the schema so that `defaults: [apf_schema, ...]` type-checks every group."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(name="apf_schema", node=ApfConfig)
    OmegaConf.register_new_resolver("apf_name", safe_name, replace=True)


def safe_name(value: Any) -> str:
    """A config value as part of a directory name (`${apf_name:${setup.name}}` in
    conf/config.yaml): only letters, digits and ._+- survive, so no name can climb out of
    the output root (setup.name=/../../x) or be too long for a file name."""
    return re.sub(r"[^A-Za-z0-9._+-]", "_", str(value))[:64] or "_"


OmegaConf.register_new_resolver("apf_name", safe_name, replace=True)  # also in launcher workers


def _fail(key: str, what: str) -> None:
    raise ConfigError(f"{key}: {what}")


def validate(cfg: DictConfig | ApfConfig) -> None:
    """The one validation step (docs/model.md §9): every range and choice a type cannot express, the
    map (setup.map or the file setup.path) and everything that depends on it. Raises
    ConfigError("<key or file>: <what is wrong>"); never another exception."""
    from omegaconf.errors import MissingMandatoryValue, OmegaConfBaseException

    try:
        _validate(cfg)
    except MissingMandatoryValue as e:
        key = e.full_key or "?"
        if key == "setup.path":
            _fail(key, "setup=file needs a map file: apf setup=file setup.path=my_map.txt")
        _fail(key, "has no value (??? in the config); set it on the command line")
    except OmegaConfBaseException as e:  # a broken interpolation and the like
        msg = str(e.msg if hasattr(e, "msg") else e).strip().splitlines()[0]
        _fail(getattr(e, "full_key", None) or "config", msg)


def _check_numbers(node: Any, key: str = "") -> None:
    """Every float leaf is finite: NaN breaks every comparison below, and summary.json is
    strict JSON (a large number, e.g. kappa=1e9, does what inf would)."""
    if isinstance(node, dict):
        for k, v in node.items():
            _check_numbers(v, f"{key}.{k}" if key else str(k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            _check_numbers(v, f"{key}.{i}")
    elif isinstance(node, float):
        if math.isnan(node):
            _fail(key, "must be a number, got nan")
        if math.isinf(node):
            _fail(key, f"must be finite, got {node}")
    elif isinstance(node, int) and not isinstance(node, bool) and abs(node) > INT64_MAX:
        digits = str(abs(node))
        shown = str(node) if len(digits) <= 24 else \
            f"{'-' if node < 0 else ''}{digits[0]}.{digits[1:3]}e+{len(digits) - 1}"
        _fail(key, f"must be a 64-bit integer (at most {INT64_MAX}), got {shown}")


def _check_keys(node: DictConfig, key: str = "") -> None:
    """No key the schema does not know (`+foo=1` adds one that nothing would read)."""
    import dataclasses

    t = OmegaConf.get_type(node)
    known = {f.name for f in dataclasses.fields(t)} if dataclasses.is_dataclass(t) else None
    for k in node.keys():
        if k == "hydra" and not key:
            continue
        full = f"{key}.{k}" if key else str(k)
        if known is not None and k not in known:
            _fail(full, "unknown key (apf --cfg job lists every key)")
        child = node._get_node(k)
        if isinstance(child, DictConfig) and not child._is_missing() and not child._is_none():
            _check_keys(child, full)


def _validate(c) -> None:
    if isinstance(c, DictConfig):  # resolves every interpolation (a broken one fails here)
        plain = {k: OmegaConf.to_container(c[k], resolve=True) if OmegaConf.is_config(c[k])
                 else c[k] for k in c.keys() if k != "hydra"}
    else:
        plain = OmegaConf.to_container(OmegaConf.structured(c), resolve=True)
    _check_numbers(plain)
    if isinstance(c, DictConfig):
        _check_keys(c)
    from ..agent.levels import LEVELS

    if str(c.level.name) not in LEVELS:
        _fail("level", f"unknown level {c.level.name!r} (choose from {', '.join(LEVELS)})")
    if not (c.tau > 0 and math.isfinite(c.tau)):
        _fail("tau", f"must be > 0, got {c.tau}")
    if not (0 < c.alpha <= 1):
        _fail("alpha", f"must be in (0, 1], got {c.alpha}")
    if not (0 <= c.gamma <= 1):
        _fail("gamma", f"must be in [0, 1], got {c.gamma}")
    if c.kappa < 0 or math.isnan(c.kappa):
        _fail("kappa", f"must be >= 0, got {c.kappa}")
    if not math.isfinite(c.q):
        _fail("q", f"must be finite, got {c.q}")
    for key in ("episodes", "max_steps", "eval_every", "vmax", "seeds"):
        if getattr(c, key) < 1:
            _fail(key, f"must be >= 1, got {getattr(c, key)}")
    if c.figures.format not in FIGURE_FORMATS:
        _fail("figures.format", f"must be png, svg or pdf, got {c.figures.format!r}")
    if not 50 <= c.figures.dpi <= 1200:
        _fail("figures.dpi", f"must be in [50, 1200], got {c.figures.dpi}")
    if c.q_init not in Q_INITS:
        _fail("q_init", f"must be uniform or potential, got {c.q_init!r}")
    if c.seed < 0:
        _fail("seed", f"must be >= 0, got {c.seed}")
    if c.seed + c.seeds - 1 > INT64_MAX:
        _fail("seed", f"seed + seeds - 1 must be a 64-bit integer (at most {INT64_MAX})")
    limits.check_keys(c)
    if c.start.random_episodes < 0:
        _fail("start.random_episodes", f"must be >= 0, got {c.start.random_episodes}")
    if c.start.region is not None and len(c.start.region) != 4:
        _fail("start.region", f"must be [x0, y0, x1, y1], got {list(c.start.region)}")
    if c.goal.condition not in ("no_overshoot", "stop"):
        _fail("goal.condition", f"must be no_overshoot or stop, got {c.goal.condition!r}")
    p = c.potential
    if p.prior not in ("sensed", "full"):
        _fail("potential.prior", f"must be sensed or full, got {p.prior!r}")
    if p.outside not in ("edge", "zero"):
        _fail("potential.outside", f"must be edge or zero, got {p.outside!r}")
    if not (0 < p.merge <= 10):
        _fail("potential.merge", f"must be in (0, 10], got {p.merge}")
    ds = sorted(int(d) for d in p.table)
    if not ds or ds[0] != 0:
        _fail("potential.table", "must give the obstacle value at distance 0")
    if ds != list(range(len(ds))):
        _fail("potential.table", f"distances must be 0, 1, 2, ... without gaps, got {ds}")
    vals = [float(p.table[d]) for d in ds]
    if vals[0] >= 0:
        _fail("potential.table", f"the obstacle value (distance 0) must be negative, got {vals[0]}")
    for d in range(1, len(vals)):
        if abs(vals[d]) > abs(vals[d - 1]) or vals[d] > 0:
            _fail("potential.table", f"potential increases with distance at d={d} "
                  f"({vals[d - 1]} -> {vals[d]}); its magnitude must not grow")
    if any(int(d) < 0 for d in p.goal_attraction):
        _fail("potential.goal_attraction", "distances must be >= 0")
    for b in c.reward.bands:
        if not b.lower < b.upper:
            _fail("reward.bands", f"lower must be < upper, got [{b.lower}, {b.upper})")
    e = c.epsilon
    if e.kind not in ("decay", "restart", "constant"):
        _fail("epsilon.kind", f"must be decay, restart or constant, got {e.kind!r}")
    if e.kind != "constant":
        if e.b < 1:
            _fail("epsilon.b", f"must be >= 1 so eps decays, got {e.b}")
        if e.a < 0 or e.c < 0 or e.a + e.c > 1:
            _fail("epsilon.a", f"eps = a*b^-n + c must stay in [0, 1]: need a, c >= 0 and "
                  f"a + c <= 1, got a={e.a}, c={e.c}")
    if e.kind == "constant" and not 0 <= e.value <= 1:
        _fail("epsilon.value", f"must be in [0, 1], got {e.value}")
    if c.level.pnet_boost < 0:
        _fail("level.pnet_boost", f"must be >= 0, got {c.level.pnet_boost}")
    from ..loggers import check_config as check_loggers  # its backends' names and settings

    check_loggers(c.logger)
    _validate_escape(c.escape)
    _validate_map(c)


def _validate_escape(x) -> None:
    """The escape group (docs/model.md §6.12)."""
    from ..agent.escape import NEIGHBOURS, TESTS

    if not x.fill > 0:
        _fail("escape.fill", f"must be > 0, got {x.fill}")
    if x.neighbours not in NEIGHBOURS:
        _fail("escape.neighbours", f"must be {' or '.join(NEIGHBOURS)}, got {x.neighbours!r}")
    if x.test not in TESTS:
        _fail("escape.test", f"must be {', '.join(TESTS)}, got {x.test!r}")
    if not 0 <= x.drain <= 1:
        _fail("escape.drain", f"must be in [0, 1], got {x.drain}")
    if x.calm < 0:
        _fail("escape.calm", f"must be >= 0, got {x.calm}")


def map_rows(c) -> tuple[list[str], str]:
    """The map of a config — the file setup.path, else the rows setup.map — and where it
    comes from (for messages); ConfigError if there is none."""
    missing_path = isinstance(c.setup, DictConfig) and OmegaConf.is_missing(c.setup, "path")
    if missing_path or (str(c.setup.name) == "file" and not c.setup.get("path")):
        _fail("setup.path", "setup=file needs a map file: apf setup=file setup.path=my_map.txt")
    side = int(limits.limits_of(c)["map_side"])
    if c.setup.get("path"):
        if list(c.setup.get("map") or []):  # setup=1 setup.path=X: which map would it be?
            _fail("setup.path", f"setup {c.setup.name} has its own map; a map file needs "
                  f"setup=file: apf setup=file setup.path={c.setup.path}")
        from ..world.maps import load_map_file

        return (load_map_file(c.setup.path, max_bytes=limits.map_bytes(side)),
                f"setup.path ({c.setup.path})")
    rows = list(c.setup.map)
    if not rows:
        _fail("setup.map", "the map is empty (or give a map file: setup.path=...)")
    return rows, "setup.map"


def _validate_map(c) -> None:
    """The map (docs/model.md §1, §9), the keys whose range depends on it, and the bounds
    from resources (apfcli/run/limits.py)."""
    from ..world.maps import parse_map

    rows, source = map_rows(c)
    side = int(limits.limits_of(c)["map_side"])
    h, w = len(rows), max((len(str(r)) for r in rows), default=0)
    if max(h, w) > side:
        _fail(source, f"the map is {w}x{h}; maps up to {side}x{side} are supported "
              f"(limits.map_side={side})")
    g = parse_map(rows, source)
    vcap = max(g.width, g.height, 3)  # faster only leaves the map; tables grow as vmax^3
    if c.vmax > vcap:
        _fail("vmax", f"must be <= {vcap} (the larger side of the {g.width}x{g.height} map, "
              f"at least 3), got {c.vmax}")
    if c.start.region is not None:
        x0, y0, x1, y1 = (int(v) for v in c.start.region)
        if not (1 <= x0 <= x1 <= g.width and 1 <= y0 <= y1 <= g.height):
            _fail("start.region", f"[{x0}, {y0}, {x1}, {y1}] must satisfy 1 <= x0 <= x1 <= "
                  f"{g.width} and 1 <= y0 <= y1 <= {g.height} (the map is {g.width}x{g.height})")
        if c.start.random_episodes > 0 and not any(
                not g.obstacle[y - 1, x - 1] and (x, y) != g.goal
                for y in range(y0, y1 + 1) for x in range(x0, x1 + 1)):
            _fail("start.region", f"[{x0}, {y0}, {x1}, {y1}] holds no free cell to start on")
    limits.check_resources(c, g)


@contextlib.contextmanager
def own_hydra():
    """Compose apf's own config even inside someone else's Hydra app (a script with its
    own @hydra.main): set their GlobalHydra aside meanwhile and restore it after."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.initialize import get_gh_backup, restore_gh_from_backup

    if not GlobalHydra.instance().is_initialized():
        yield
        return
    backup = get_gh_backup()
    GlobalHydra.instance().clear()
    try:
        yield
    finally:
        restore_gh_from_backup(backup)


def from_dict(overrides: dict[str, Any] | None = None, **kw: Any) -> DictConfig:
    """A validated config without Hydra: the shipped defaults with `overrides` merged in.

    Group choices are named like on the command line: ``from_dict(level="3b", setup="2",
    tau=5)``; dotted keys (``"potential.prior": "full"``) set values inside a group. Every
    check of the command line runs here too (apfcli/run/preflight.py: a list for a group, a
    dict merged into more than was given, then `validate`), and bad input of any kind is
    ConfigError with the line `apf` prints for it (docs/model.md §9).
    """
    from hydra import compose, initialize_config_module

    from .hydra_errors import hydra_error_line
    from .override_checks import check_dicts, check_groups

    if overrides is not None and not isinstance(overrides, dict):
        raise ConfigError(f"overrides: must be a dict of keys and values, got "
                          f"{type(overrides).__name__}")
    items = {**(overrides or {}), **kw}
    _check_api_keys(items)
    try:
        # a variant is a preset's point, added to the defaults: `+variant=L2` on the
        # command line, `variant="L2"` here
        args = quote_group_numbers([f"{'+' if k == 'variant' else ''}{k}={format_value(v)}"
                                    for k, v in items.items()],
                                   lambda group: group in GROUPS)
        check_groups(args, lambda group: group in SINGLE_GROUPS)
        register_configs()
        with own_hydra(), initialize_config_module(config_module="apfcli.conf",
                                                   version_base="1.3"):
            cfg = compose(config_name="config", overrides=args)
        check_dicts(cfg, args)
    except ConfigError:
        raise
    except Exception as ex:  # Hydra's and OmegaConf's own errors, as the command line says them
        raise ConfigError(hydra_error_line(ex)) from ex
    validate(cfg)
    return cfg


def _check_api_keys(items: dict[str, Any]) -> None:
    """What only the command line can do, refused by name (docs/model.md §9): hydra.* keys
    (the Python API writes no directory until `run.save(dir)`), and the `experiment`
    presets, which are sweeps."""
    for key in items:
        name = str(key).lstrip("+~")
        if not name or not re.fullmatch(r"[\w.\-/@]+", name):
            _fail(repr(key), "not a config key (apf --cfg job lists every key)")
        if name == "hydra" or name.startswith("hydra."):
            _fail(name, "the Python API writes no run directory and runs no sweep; leave "
                  "hydra.* out and write the run with run.save(dir)")
        if name == "experiment":
            _fail(name, f"a sweep preset, run by the command line: apf -m "
                  f"+experiment={items[key]}")


def to_plain(cfg: DictConfig) -> dict[str, Any]:
    """A resolved config as plain dicts and lists."""
    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
