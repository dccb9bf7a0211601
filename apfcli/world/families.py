"""Map families (docs/robustness.md): many maps that fit the thesis' description of a setup
(the fixed reconstructions are docs/model.md §1.4; every map obeys §1.2).

A family is plain data (conf/mapfamily/<name>.yaml, read by apfcli/robustness):

    size        [W, H], each an integer or a range [lo, hi]
    vars        name -> [lo, hi]: integers drawn uniformly, in order; a bound may be an
                expression of W, H and the names before it ("top + width", "min(3, W - x)")
    obstacles   rectangles [x, y, w, h] of obstacle cells (top-left corner, 1-based; w or
                h of 0 draws nothing), each number an expression
    start, goal [x, y] expressions
    marks       name -> [x, y]: cells the family names (setup 3's gap); claims read them
    symmetries  which of the grid's 8 symmetries may be applied after drawing (or "all")
    field_range the distance up to which an obstacle's field is felt (2: thesis Table 5.1)
    constraints name -> value, checked on every drawn map (CONSTRAINTS below)

`sample(family, seed)` is the one generator: it draws the variables and a symmetry from
the seed, draws the map and keeps it only if `violations` finds nothing (the map rules of
§1.2 — exactly one S and one G, G reachable — and every constraint), trying again
otherwise. `member(family, rows)` says whether the generator can produce a given map.
"""
from __future__ import annotations

import ast
import functools
import itertools
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..registry import Registry, first_line
from .maps import MAP_CHARS, Grid, clusters, parse_map

KEYS = ("name", "setup", "size", "vars", "obstacles", "start", "goal", "marks", "symmetries",
        "field_range", "constraints", "max_attempts", "about")

# (x, y) -> (x', y') on a W x H grid; the transposing ones swap W and H
SYMMETRIES: dict[str, Callable[[int, int, int, int], tuple[int, int]]] = {
    "identity": lambda x, y, w, h: (x, y),
    "flip_x": lambda x, y, w, h: (w + 1 - x, y),
    "flip_y": lambda x, y, w, h: (x, h + 1 - y),
    "rot180": lambda x, y, w, h: (w + 1 - x, h + 1 - y),
    "transpose": lambda x, y, w, h: (y, x),
    "rot90": lambda x, y, w, h: (h + 1 - y, x),
    "rot270": lambda x, y, w, h: (y, w + 1 - x),
    "anti_transpose": lambda x, y, w, h: (h + 1 - y, w + 1 - x),
}
TRANSPOSING = {"transpose", "rot90", "rot270", "anti_transpose"}

# --------------------------------------------------------------------------- expressions

_FUNCS = {"min": min, "max": max, "abs": abs}
_OPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
        ast.Mult: lambda a, b: a * b, ast.FloorDiv: lambda a, b: a // b,
        ast.Mod: lambda a, b: a % b}


def _names(expr: Any) -> set[str]:
    """The variable names an expression reads."""
    if not isinstance(expr, str):
        return set()
    return {n.id for n in ast.walk(_parse(expr))
            if isinstance(n, ast.Name) and n.id not in _FUNCS}


def evaluate(expr: Any, env: dict[str, int]) -> int:
    """An integer, or an expression of the names in `env`: + - * // %, unary -, min, max,
    abs. Anything else is a ConfigError."""
    if isinstance(expr, bool) or not isinstance(expr, (int, str)):
        raise ConfigError(f"mapfamily: {expr!r} is not an integer or an expression")
    if isinstance(expr, int):
        return expr

    def ev(n: ast.AST) -> int:
        if isinstance(n, ast.Expression):
            return ev(n.body)
        if isinstance(n, ast.Constant) and isinstance(n.value, int) and not isinstance(n.value, bool):
            return n.value
        if isinstance(n, ast.Name):
            if n.id not in env:
                raise ConfigError(f"mapfamily: {expr!r} reads {n.id!r}, which is not defined "
                                  "before it (W, H and the vars above it)")
            return int(env[n.id])
        if isinstance(n, ast.BinOp) and type(n.op) in _OPS:
            return _OPS[type(n.op)](ev(n.left), ev(n.right))
        if isinstance(n, ast.UnaryOp) and isinstance(n.op, ast.USub):
            return -ev(n.operand)
        if (isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id in _FUNCS
                and n.args and not n.keywords):
            return int(_FUNCS[n.func.id](*(ev(a) for a in n.args)))
        raise ConfigError(f"mapfamily: {expr!r}: only integers, names, + - * // %, min, max "
                          "and abs are allowed")
    return ev(_parse(expr))


@functools.lru_cache(maxsize=4096)
def _parse(expr: str) -> ast.Expression:
    try:
        return ast.parse(expr, mode="eval")
    except SyntaxError:
        raise ConfigError(f"mapfamily: {expr!r} is not an expression") from None


# --------------------------------------------------------------------------- the family

@dataclass(frozen=True)
class Family:
    """A map family, checked when it is made (`Family.of`)."""

    name: str
    setup: str | None  # the fixed setup the family generalises (conf/setup/<setup>.yaml)
    size: tuple  # (W, H): an int or (lo, hi) each
    vars: tuple  # ((name, lo, hi), ...) in drawing order
    obstacles: tuple  # ((x, y, w, h), ...) expressions
    start: tuple
    goal: tuple
    marks: dict = field(default_factory=dict)
    symmetries: tuple = ("identity",)
    field_range: int = 2
    constraints: dict = field(default_factory=dict)
    max_attempts: int = 20000

    @classmethod
    def of(cls, d: dict) -> Family:
        """The family of a plain dict (a mapfamily YAML); ConfigError names what is wrong."""
        d = dict(d)
        name = str(d.get("name") or "?")
        bad = sorted(set(d) - set(KEYS))
        if bad:
            raise ConfigError(f"mapfamily.{bad[0]}: unknown key of family {name!r} "
                              f"(keys: {', '.join(KEYS)})")
        for k in ("size", "obstacles", "start", "goal"):
            if d.get(k) is None:
                raise ConfigError(f"mapfamily.{k}: family {name!r} needs it")
        size = tuple(_bound_pair(f"mapfamily.size[{i}]", v) for i, v in enumerate(_pair("size", d["size"])))
        var_items = []
        for k, v in (d.get("vars") or {}).items():
            if k in ("W", "H") or k in _FUNCS or not str(k).isidentifier():
                raise ConfigError(f"mapfamily.vars.{k}: not a usable variable name")
            lo, hi = _pair(f"vars.{k}", v)
            var_items.append((str(k), lo, hi))
        rects = []
        for i, r in enumerate(d["obstacles"] or []):
            if not isinstance(r, (list, tuple)) or len(r) != 4:
                raise ConfigError(f"mapfamily.obstacles[{i}]: a rectangle is [x, y, w, h]")
            rects.append(tuple(r))
        syms = d.get("symmetries") or ["identity"]
        syms = list(SYMMETRIES) if syms == "all" else [str(s) for s in syms]
        unknown = [s for s in syms if s not in SYMMETRIES]
        if unknown:
            raise ConfigError(f"mapfamily.symmetries: unknown symmetry {unknown[0]!r} "
                              f"(known: all, {', '.join(SYMMETRIES)})")
        cons = dict(d.get("constraints") or {})
        unknown = [c for c in cons if c not in CONSTRAINTS]
        if unknown:
            raise ConfigError(f"mapfamily.constraints.{unknown[0]}: unknown constraint "
                              f"(known: {', '.join(sorted(CONSTRAINTS))})")
        marks = {str(k): _pair(f"marks.{k}", v) for k, v in (d.get("marks") or {}).items()}
        fam = cls(name, None if d.get("setup") is None else str(d["setup"]), size,
                  tuple(var_items), tuple(rects), _pair("start", d["start"]),
                  _pair("goal", d["goal"]), marks, tuple(syms), int(d.get("field_range", 2)),
                  cons, int(d.get("max_attempts", 20000)))
        fam._check_names()
        return fam

    def _check_names(self) -> None:
        """Every expression reads only W, H and variables defined before its use."""
        known = {"W", "H"}
        for name, lo, hi in self.vars:
            for e in (lo, hi):
                missing = _names(e) - known
                if missing:
                    raise ConfigError(f"mapfamily.vars.{name}: reads {sorted(missing)[0]!r}, "
                                      "which is not defined before it")
            known.add(name)
        exprs = [*itertools.chain(*self.obstacles), *self.start, *self.goal,
                 *itertools.chain(*self.marks.values())]
        missing = set().union(*(_names(e) for e in exprs)) - known
        if missing:
            raise ConfigError(f"mapfamily {self.name!r}: {sorted(missing)[0]!r} is not a variable")


def _pair(key: str, v: Any) -> tuple:
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise ConfigError(f"mapfamily.{key}: must be a pair [a, b], got {v!r}")
    return tuple(v)


def _bound_pair(key: str, v: Any) -> Any:
    """A size entry: an int, or [lo, hi]."""
    if isinstance(v, (list, tuple)):
        return _pair(key.removeprefix("mapfamily."), v)
    return v


@dataclass(frozen=True)
class FamilyMap:
    """One map of a family: its rows, the generator seed, the values drawn, its marks."""

    rows: tuple[str, ...]
    seed: int
    values: dict  # variable -> value, and "symmetry"
    marks: dict  # name -> [x, y] after the symmetry


# --------------------------------------------------------------------------- drawing

def _draw(fam: Family, env: dict[str, int], sym: str) -> tuple[tuple[str, ...], dict] | None:
    """The map of one assignment and symmetry, or None if a piece leaves the grid or S/G
    fall on an obstacle or on each other."""
    W, H = env["W"], env["H"]
    cells = np.full((H, W), ".")
    for r in fam.obstacles:
        x, y, w, h = (evaluate(e, env) for e in r)
        if w < 0 or h < 0:
            return None
        if w and h:
            if x < 1 or y < 1 or x + w - 1 > W or y + h - 1 > H:
                return None
            cells[y - 1:y - 1 + h, x - 1:x - 1 + w] = "#"
    pts = {}
    for ch, e in (("S", fam.start), ("G", fam.goal)):
        x, y = (evaluate(v, env) for v in e)
        if not (1 <= x <= W and 1 <= y <= H) or cells[y - 1, x - 1] != ".":
            return None
        cells[y - 1, x - 1] = ch
        pts[ch] = (x, y)
    marks = {k: [evaluate(v, env) for v in e] for k, e in fam.marks.items()}
    f = SYMMETRIES[sym]
    W2, H2 = (H, W) if sym in TRANSPOSING else (W, H)
    out = np.full((H2, W2), ".")
    for y in range(1, H + 1):
        for x in range(1, W + 1):
            x2, y2 = f(x, y, W, H)
            out[y2 - 1, x2 - 1] = cells[y - 1, x - 1]
    marks = {k: list(f(x, y, W, H)) for k, (x, y) in marks.items()}
    return tuple("".join(r) for r in out), marks


def _size_env(fam: Family, pick: Callable[[int, int], int]) -> dict[str, int]:
    env = {}
    for k, v in zip(("W", "H"), fam.size):
        env[k] = pick(evaluate(v[0], env), evaluate(v[1], env)) if isinstance(v, tuple) else evaluate(v, env)
    return env


def sample(fam: Family, seed: int) -> FamilyMap:
    """The map of generator seed `seed`: variables and a symmetry drawn from the seed until
    the map meets every rule and constraint (ConfigError after max_attempts draws)."""
    rng = np.random.default_rng(int(seed))
    draw = lambda lo, hi: int(rng.integers(lo, hi + 1)) if hi >= lo else None  # noqa: E731
    last = "no draw"
    for _ in range(fam.max_attempts):
        env = _size_env(fam, lambda lo, hi: draw(lo, max(lo, hi)))
        ok = True
        for name, lo, hi in fam.vars:
            v = draw(evaluate(lo, env), evaluate(hi, env))
            if v is None:
                ok, last = False, f"vars.{name}: empty range"
                break
            env[name] = v
        sym = fam.symmetries[int(rng.integers(len(fam.symmetries)))]
        if not ok:
            continue
        drawn = _draw(fam, env, sym)
        if drawn is None:
            last = "a piece left the grid or S/G fell on an obstacle"
            continue
        rows, marks = drawn
        bad = violations(fam, rows, marks)
        if not bad:
            return FamilyMap(rows, int(seed), {**env, "symmetry": sym}, marks)
        last = bad[0]
    raise ConfigError(f"mapfamily {fam.name!r}: no map met the constraints in "
                      f"{fam.max_attempts} draws from seed {seed} (last: {last})")


def sample_many(fam: Family, n: int, first_seed: int = 0) -> list[FamilyMap]:
    """`n` distinct maps: generator seeds first_seed, first_seed + 1, ..., a map equal to an
    earlier one skipped (ConfigError when 100 + 10·n seeds in a row give only known maps:
    the family has too few)."""
    out, seen = [], set()
    seed = int(first_seed)
    misses = 0  # in a row
    while len(out) < n:
        m = sample(fam, seed)
        seed += 1
        if m.rows in seen:
            misses += 1
            if misses > 100 + 10 * n:
                raise ConfigError(f"mapfamily {fam.name!r}: found only {len(out)} distinct maps; "
                                  f"ask for fewer (maps={len(out)})")
            continue
        seen.add(m.rows)
        out.append(m)
        misses = 0
    return out


# --------------------------------------------------------------------------- membership

def member(fam: Family, rows) -> dict | None:
    """The variables and symmetry with which `sample` can draw exactly `rows` (and the map
    meets every constraint), or None: a search over the variables in order that drops an
    assignment as soon as a rectangle it fixes covers a free cell of the map."""
    rows = tuple(str(r) for r in rows)
    for sym in fam.symmetries:
        canon = _undo(rows, sym)
        if canon is None:
            continue
        for env in _assignments(fam, canon):
            drawn = _draw(fam, env, sym)
            if drawn is not None and drawn[0] == rows and not violations(fam, rows, drawn[1]):
                return {**env, "symmetry": sym}
    return None


def _undo(rows: tuple[str, ...], sym: str) -> np.ndarray | None:
    """The canonical-frame cells (H, W) that `sym` maps onto `rows`."""
    H2, W2 = len(rows), len(rows[0])
    W, H = (H2, W2) if sym in TRANSPOSING else (W2, H2)
    f = SYMMETRIES[sym]
    out = np.full((H, W), ".")
    for y in range(1, H + 1):
        for x in range(1, W + 1):
            x2, y2 = f(x, y, W, H)
            out[y - 1, x - 1] = rows[y2 - 1][x2 - 1]
    return out


def _assignments(fam: Family, canon: np.ndarray) -> Iterator[dict[str, int]]:
    """Assignments whose fixed rectangles lie on obstacle cells of `canon`, and whose S and
    G (once fixed) are canon's."""
    H, W = canon.shape
    env0 = {"W": W, "H": H}
    for k, v in zip(("W", "H"), fam.size):
        if isinstance(v, tuple):
            if not evaluate(v[0], env0) <= env0[k] <= evaluate(v[1], env0):
                return
        elif evaluate(v, env0) != env0[k]:
            return
    obstacle = canon == "#"
    checks = []  # (names it needs, test(env) -> bool)
    for r in fam.obstacles:
        checks.append((set().union(*map(_names, r)), lambda env, r=r: _rect_on(obstacle, r, env)))
    for ch, e in (("S", fam.start), ("G", fam.goal)):
        checks.append((set().union(*map(_names, e)),
                       lambda env, ch=ch, e=e: _cell_is(canon, ch, e, env)))
    names = [n for n, _, _ in fam.vars]
    due = {i: [t for need, t in checks if need <= {"W", "H", *names[:i + 1]}
               and not need <= {"W", "H", *names[:i]}] for i in range(len(names))}
    first = [t for need, t in checks if need <= {"W", "H"}]
    if not all(t(env0) for t in first):
        return

    def walk(i: int, env: dict[str, int]) -> Iterator[dict[str, int]]:
        if i == len(fam.vars):
            yield dict(env)
            return
        name, lo, hi = fam.vars[i]
        for v in range(evaluate(lo, env), evaluate(hi, env) + 1):
            env[name] = v
            if all(t(env) for t in due[i]):
                yield from walk(i + 1, env)
        env.pop(name, None)
    yield from walk(0, dict(env0))


def _rect_on(obstacle: np.ndarray, r, env) -> bool:
    x, y, w, h = (evaluate(e, env) for e in r)
    H, W = obstacle.shape
    if w < 0 or h < 0:
        return False
    if not (w and h):
        return True
    if x < 1 or y < 1 or x + w - 1 > W or y + h - 1 > H:
        return False
    return bool(obstacle[y - 1:y - 1 + h, x - 1:x - 1 + w].all())


def _cell_is(canon: np.ndarray, ch: str, e, env) -> bool:
    x, y = (evaluate(v, env) for v in e)
    H, W = canon.shape
    return 1 <= x <= W and 1 <= y <= H and canon[y - 1, x - 1] == ch


def families() -> Registry[dict]:
    """The map families that ship with apf (conf/mapfamily/<name>.yaml, a file each: adding
    one is one YAML file), as plain dicts by name."""
    from importlib import resources

    import yaml

    reg: Registry[dict] = Registry("family", columns=("setup", ("constraints", lambda d: list(
        d.get("constraints") or {})), ("size", lambda d: "x".join(map(str, d.get("size") or [])))))
    files = resources.files("apfcli.conf").joinpath("mapfamily").iterdir()
    for f in sorted((f for f in files if f.name.endswith(".yaml")), key=lambda f: f.name):
        d = yaml.safe_load(f.read_text()) or {}
        reg.add(str(d.get("name") or f.name[:-5]), d)
    return reg


# --------------------------------------------------------------------------- constraints

CONSTRAINTS: Registry[Callable[[Check, Any], str | None]] = Registry(
    "constraint", columns=(("summary", first_line),))


def constraint(name: str):
    """Register a named check of a drawn map: fn(check, value) -> None or what is wrong."""
    def register(fn):
        return CONSTRAINTS.add(name, fn)
    return register


@dataclass
class Check:
    """What a constraint looks at: the parsed map, its marks and the family's field range."""

    grid: Grid
    marks: dict
    field_range: int
    _dist: np.ndarray | None = None

    @property
    def dist(self) -> np.ndarray:
        """(C, H, W) Chebyshev distance from every cell to each cluster (computed once)."""
        if self._dist is None:
            g = self.grid
            h, w = g.obstacle.shape
            yy, xx = np.mgrid[0:h, 0:w]
            out = np.full((g.n_clusters, h, w), 10 ** 6)
            for y, x in np.argwhere(g.obstacle):
                k = g.labels[y, x]
                np.minimum(out[k], np.maximum(np.abs(yy - y), np.abs(xx - x)), out=out[k])
            self._dist = out
        return self._dist

    def distance(self, x: int, y: int, label: int | None = None) -> int:
        """Chebyshev distance from cell (x, y) to the obstacles (of one cluster)."""
        d = self.dist[:, y - 1, x - 1]
        if label is not None:
            return int(d[label])
        return int(d.min()) if len(d) else 10 ** 6

    def route(self) -> list[tuple[int, int]]:
        """The straight route S -> G, cell by cell with the sub-step rounding of a move
        (docs/model.md §2.2: round(d·i/n), halves away from zero)."""
        (sx, sy), (gx, gy) = self.grid.start, self.grid.goal
        dx, dy = gx - sx, gy - sy
        n = max(abs(dx), abs(dy))
        rnd = lambda u: (1 if u >= 0 else -1) * ((2 * abs(u) + n) // (2 * n))  # noqa: E731
        return [(sx + rnd(dx * i), sy + rnd(dy * i)) for i in range(n + 1)]


def violations(fam: Family, rows, marks: dict | None = None) -> list[str]:
    """Everything wrong with a map as a member of `fam`: the map rules (docs/model.md §1.2:
    rectangular, `. # S G`, one S and one G, G reachable) and each constraint; [] for a
    member's map. Reachability is searched last: it is the dearest check."""
    rows = [str(r) for r in rows]
    source = f"mapfamily {fam.name}"
    text = "".join(rows)
    if (not rows or not rows[0] or any(len(r) != len(rows[0]) for r in rows)
            or set(text) - MAP_CHARS or text.count("S") != 1 or text.count("G") != 1):
        try:
            parse_map(rows, source=source)
        except ConfigError as e:
            return [str(e)]
    cells = np.array([list(r) for r in rows])
    obstacle = cells == "#"
    (sy, sx), (gy, gx) = np.argwhere(cells == "S")[0], np.argwhere(cells == "G")[0]
    g = Grid(tuple(rows), obstacle, clusters(obstacle), (int(sx) + 1, int(sy) + 1),
             (int(gx) + 1, int(gy) + 1))
    chk = Check(g, dict(marks or {}), fam.field_range)
    out = []
    for name, value in fam.constraints.items():
        msg = CONSTRAINTS[name](chk, value)
        if msg:
            out.append(f"{name}: {msg}")
    if not out:
        try:
            parse_map(rows, source=source)
        except ConfigError as e:
            out.append(str(e))
    return out


@constraint("clusters")
def _clusters(c: Check, n) -> str | None:
    """Exactly n obstacle clusters (8-connected, docs/model.md §1.3)."""
    return None if c.grid.n_clusters == int(n) else f"{c.grid.n_clusters} clusters, not {n}"


@constraint("cluster_cells")
def _cluster_cells(c: Check, v) -> str | None:
    """Every cluster has between lo and hi cells."""
    lo, hi = v
    sizes = np.bincount(c.grid.labels[c.grid.labels >= 0]) if c.grid.n_clusters else []
    bad = [int(s) for s in sizes if not lo <= s <= hi]
    return f"a cluster of {bad[0]} cells (allowed {lo}-{hi})" if bad else None


@constraint("within")
def _within(c: Check, v) -> str | None:
    """Every obstacle cell lies in [x0, y0, x1, y1] (inclusive)."""
    x0, y0, x1, y1 = v
    ys, xs = np.nonzero(c.grid.obstacle)
    ok = ((xs + 1 >= x0) & (xs + 1 <= x1) & (ys + 1 >= y0) & (ys + 1 <= y1)).all()
    return None if ok else f"an obstacle outside [{x0}, {y0}, {x1}, {y1}]"


@constraint("route_crosses_fields")
def _route_fields(c: Check, on) -> str | None:
    """The straight route S -> G passes through every cluster's field."""
    if not on:
        return None
    xs, ys = np.array(c.route()).T
    near = c.dist[:, ys - 1, xs - 1].min(axis=1) <= c.field_range
    return None if near.all() else f"the straight route misses cluster {int(np.argmin(near))}'s field"


@constraint("fields_overlap")
def _overlap(c: Check, on) -> str | None:
    """Some free cell feels the fields of two clusters (where the merge factor applies)."""
    if not on:
        return None
    both = ((c.dist <= c.field_range).sum(axis=0) >= 2) & ~c.grid.obstacle
    return None if both.any() else "no free cell feels two clusters' fields"


@constraint("start_clearance")
def _start_clear(c: Check, d) -> str | None:
    """S is at Chebyshev distance at least d from every obstacle."""
    got = c.distance(*c.grid.start)
    return None if got >= int(d) else f"S is {got} from an obstacle (at least {d})"


@constraint("start_in_field")
def _start_field(c: Check, on) -> str | None:
    """S lies in an obstacle's field."""
    return None if not on or c.distance(*c.grid.start) <= c.field_range else "S feels no field"


@constraint("route_blocked")
def _route_blocked(c: Check, on) -> str | None:
    """The straight route S -> G runs into an obstacle: the agent must go another way."""
    if not on:
        return None
    return None if any(c.grid.obstacle[y - 1, x - 1] for x, y in c.route()) else "the straight route is free"


@constraint("mark_free")
def _mark_free(c: Check, name) -> str | None:
    """The marked cell is free."""
    x, y = c.marks.get(str(name), (0, 0))
    h, w = c.grid.obstacle.shape
    ok = 1 <= x <= w and 1 <= y <= h and not c.grid.obstacle[y - 1, x - 1]
    return None if ok else f"mark {name} ({x}, {y}) is not a free cell"


@constraint("mark_between_clusters")
def _mark_between(c: Check, name) -> str | None:
    """The marked cell touches two different clusters (a one-cell gap between them)."""
    x, y = c.marks.get(str(name), (0, 0))
    near = [k for k in range(c.grid.n_clusters) if c.distance(x, y, k) == 1]
    return None if len(near) >= 2 else f"mark {name} ({x}, {y}) does not touch two clusters"


@constraint("goal_near_edge")
def _goal_edge(c: Check, d) -> str | None:
    """G has at most d free rows or columns between it and the grid's edge."""
    (x, y), (h, w) = c.grid.goal, c.grid.obstacle.shape
    got = min(x - 1, y - 1, w - x, h - y)
    return None if got <= int(d) else f"G is {got} cells from the edge (at most {d})"
