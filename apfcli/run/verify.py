"""A run directory checked before anything is built on it (docs/model.md §8).

`verify_run(dir)` reads summary.json and checks, in this order: strict JSON; `complete`;
the layout version this apf writes (`schema`, SCHEMA); its own SHA-256 (`summary_sha256`,
over its canonical JSON without that key: a summary edited after apf wrote it shows); the
type of every field (the config against the schema's dataclasses, apfcli/run/config.py), every
number finite where it must be, each metric equal to the aggregate of its per-seed values;
then every file it lists against its recorded size and SHA-256 (`files="data"`: only
episodes.npz, what reports read; `"all"`: figures too, what resume needs), and
episodes.npz's arrays by name, dtype and shape (seeds × episodes). A directory that does
not verify raises `UnverifiedRun("<dir>: <what is wrong>")`, one line; `config_disagrees`
finds a summary that is another job's (its config against the job's overrides). A sweep
directory as a whole: apfcli/run/sweep_dirs.py.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import io
import json
import math
import os
import re
import typing
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

SUMMARY = "summary.json"
EPISODES = "episodes.npz"
# summary.json's layout; a reader refuses any other (bump it when it changes). 2: intervals
# cut at a metric's range, none below three seeds (docs/model.md §7.7); 3: returns' and
# rewards' intervals cut at the optimal episode's return too. READS: the layouts this apf
# reads — a layout-2 summary is checked by its own rule (its returns' intervals uncut)
SCHEMA = 3
READS = (2, 3)
SEAL = "summary_sha256"
RERUN = "rerun it (resume=true reruns only such jobs)"


class UnverifiedRun(ValueError):
    """A run directory that does not verify: `<dir>: <what is wrong>`."""

    def __init__(self, path: Path | str, what: str):
        self.path, self.what = Path(path), what
        super().__init__(f"{path}: {what}")


# --------------------------------------------------------------------------- digests

def file_digest(path: Path) -> dict[str, Any]:
    """A file's size and SHA-256, as summary.json records them."""
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
            size += len(chunk)
    return {"bytes": size, "sha256": h.hexdigest()}


def map_digest(rows) -> str:
    """The SHA-256 of a map's rows (one per line): what resume compares."""
    return hashlib.sha256("\n".join(str(r) for r in rows).encode()).hexdigest()


def _canonical(summary: dict[str, Any]) -> bytes:
    body = {k: v for k, v in json.loads(json.dumps(summary, allow_nan=False)).items()
            if k != SEAL}
    return json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


def content_digest(summary: dict[str, Any]) -> str:
    """The SHA-256 of a summary's canonical JSON without its own digest (`summary_sha256`)."""
    return hashlib.sha256(_canonical(summary)).hexdigest()


def seal(summary: dict[str, Any]) -> dict[str, Any]:
    """The summary with its layout version and its own SHA-256, as write_run stores it."""
    out = {**summary, "schema": SCHEMA}
    out[SEAL] = content_digest(out)
    return out


# --------------------------------------------------------------------------- reading

def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def _finite_float(text: str) -> float:
    v = float(text)
    if not math.isfinite(v):  # 1e999 parses to inf
        raise ValueError(f"{text[:24]} is not a finite number")
    return v


def read_json(path: Path) -> Any:
    """Strict JSON (NaN and Infinity refused) or UnverifiedRun naming the file."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
        return json.loads(text, parse_constant=_no_constant, parse_float=_finite_float)
    except OSError as e:
        raise UnverifiedRun(path.parent, f"{path.name} cannot be read ({e.strerror or e})") \
            from None
    except (UnicodeDecodeError, ValueError, RecursionError) as e:
        why = str(e).splitlines()[0][:80] if str(e) else type(e).__name__
        raise UnverifiedRun(path.parent, f"{path.name} is not valid JSON ({why}); {RERUN}") \
            from None


class _Bad(Exception):
    """A field of summary.json that is not what apf writes: (dotted key, what)."""


def _fail(key: str, what: str) -> None:
    raise _Bad(f"{key}: {what}")


def _kind(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return f"the number {v}"
    if isinstance(v, str):
        return f"the string {v[:20]!r}"
    return "a list" if isinstance(v, list) else "an object"


def number(v: Any, key: str, *, optional: bool = False, integer: bool = False,
           low: float | None = None) -> float | None:
    """v as a finite number (an int if `integer`), or _Bad naming `key`."""
    if v is None and optional:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and isinstance(v, float)):
        _fail(key, f"must be {'an integer' if integer else 'a number'}, got {_kind(v)}")
    if isinstance(v, float) and not math.isfinite(v):
        _fail(key, f"must be finite, got {v}")
    if low is not None and v < low:
        _fail(key, f"must be >= {low:g}, got {v}")
    return v


@functools.cache  # get_type_hints evaluates every annotation, each call
def _fields(tp: Any) -> tuple[dict[str, Any], tuple[str, ...]]:
    return typing.get_type_hints(tp), tuple(f.name for f in dataclasses.fields(tp))


def _check_type(v: Any, tp: Any, key: str) -> None:
    """v (parsed JSON) has the schema type tp (a field annotation of apfcli/run/config.py)."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is Any:
        return
    if origin is typing.Union:
        if v is None and type(None) in args:
            return
        return _check_type(v, next(a for a in args if a is not type(None)), key)
    if dataclasses.is_dataclass(tp):
        if not isinstance(v, dict):
            _fail(key, f"must be an object, got {_kind(v)}")
        hints, names = _fields(tp)
        for k in v:
            if k not in names:
                _fail(f"{key}.{k}", "is no key of the config")
        for k in names:
            if k not in v:
                _fail(f"{key}.{k}", "is missing")
            _check_type(v[k], hints[k], f"{key}.{k}")
        return
    if origin is list:
        if not isinstance(v, list):
            _fail(key, f"must be a list, got {_kind(v)}")
        for i, x in enumerate(v):
            _check_type(x, args[0], f"{key}.{i}")
        return
    if origin is dict:
        if not isinstance(v, dict):
            _fail(key, f"must be an object, got {_kind(v)}")
        for k, x in v.items():
            if args[0] is int and not re.fullmatch(r"-?\d+", k):
                _fail(f"{key}.{k}", "must be an integer key")
            _check_type(x, args[1], f"{key}.{k}")
        return
    if tp is bool:
        if not isinstance(v, bool):
            _fail(key, f"must be true or false, got {_kind(v)}")
    elif tp is int:
        number(v, key, integer=True)
    elif tp is float:
        number(v, key)
    elif tp is str:
        if not isinstance(v, str):
            _fail(key, f"must be a string, got {_kind(v)}")


def _metric(name: str, m: Any, n_seeds: int, config: dict,
            optimal: float | None = None) -> None:
    from ..measure.intervals import interval
    from ..measure.metrics import range_of_config

    key = f"metrics.{name}"
    if not isinstance(m, dict) or set(m) != {"mean", "ci95", "per_seed", "n"}:
        _fail(key, "must be an object of mean, ci95, per_seed and n")
    per = m["per_seed"]
    if not isinstance(per, list) or len(per) != n_seeds:
        _fail(f"{key}.per_seed", f"must be a list of {n_seeds} value(s), one per seed")
    for i, v in enumerate(per):
        if not isinstance(v, bool):
            number(v, f"{key}.per_seed.{i}", optional=True)
    number(m["mean"], f"{key}.mean", optional=True)
    number(m["n"], f"{key}.n", integer=True, low=0)
    if not isinstance(m["ci95"], list) or len(m["ci95"]) != 2:
        _fail(f"{key}.ci95", "must be [lo, hi]")
    for i, v in enumerate(m["ci95"]):
        number(v, f"{key}.ci95.{i}", optional=True)
    want = interval(per, range_of_config(name, config, optimal))
    if [want["mean"], want["ci95"], want["n"]] != [m["mean"], m["ci95"], m["n"]]:
        _fail(key, "its mean, ci95 or n is not the aggregate of its per-seed values")


def _cell(v: Any, key: str, size: tuple[int, int]) -> None:
    """A cell [x, y] of the map (1-based, docs/model.md §1)."""
    if not (isinstance(v, list) and len(v) == 2):
        _fail(key, f"must be a cell [x, y], got {_kind(v)}")
    for i, x in enumerate(v):
        number(x, f"{key}.{i}", integer=True, low=1)
        if x > size[i]:
            _fail(f"{key}.{i}", f"must be a cell of the {size[0]}x{size[1]} map, got {x}")


def _trace(t: Any, key: str, size: tuple[int, int]) -> None:
    """One seed's greedy path as metrics.greedy_summary writes it."""
    # standstills: since the figures mark them; a summary written before has none
    if not isinstance(t, dict) or set(t) - {"standstills"} != {"cells", "moves", "collisions",
                                                               "reaches_goal"}:
        _fail(key, "must be an object of cells, moves, collisions, reaches_goal (and standstills)")
    if not isinstance(t.get("standstills", []), list):
        _fail(f"{key}.standstills", f"must be a list, got {_kind(t['standstills'])}")
    for i, c in enumerate(t.get("standstills", [])):
        _cell(c, f"{key}.standstills.{i}", size)
    if not isinstance(t["cells"], list) or not t["cells"]:
        _fail(f"{key}.cells", "must be a list of cells")
    for i, c in enumerate(t["cells"]):
        _cell(c, f"{key}.cells.{i}", size)
    number(t["moves"], f"{key}.moves", integer=True, low=0)
    if not isinstance(t["reaches_goal"], bool):
        _fail(f"{key}.reaches_goal", f"must be true or false, got {_kind(t['reaches_goal'])}")
    if not isinstance(t["collisions"], list):
        _fail(f"{key}.collisions", f"must be a list, got {_kind(t['collisions'])}")
    for i, c in enumerate(t["collisions"]):
        k = f"{key}.collisions.{i}"
        if not isinstance(c, dict) or set(c) != {"cell", "kind", "speed"} \
                or c["kind"] not in ("obstacle", "wall"):
            _fail(k, "must be an object of cell, kind (obstacle or wall) and speed")
        _cell(c["cell"], f"{k}.cell", size)
        number(c["speed"], f"{k}.speed", low=0)


def check_summary(s: Any) -> dict[str, Any]:
    """A parsed summary.json checked field by field; _Bad on the first field that is wrong."""
    from .config import ApfConfig

    if not isinstance(s, dict):
        _fail("summary", f"must be an object, got {_kind(s)}")
    if s.get("complete") is not True:
        _fail("complete", f"must be true, got {_kind(s.get('complete'))}")
    if s.get("schema") not in READS or isinstance(s.get("schema"), bool):
        got = "none (written by an older apf)" if "schema" not in s else _kind(s["schema"])
        _fail("schema", f"this apf reads layouts {', '.join(map(str, READS))}, got {got}")
    if s.get(SEAL) != content_digest(s):
        _fail(SEAL, "does not match the summary's content (changed after apf wrote it)")
    for k in ("config", "metrics", "world", "versions", "file_digests"):
        if not isinstance(s.get(k), dict):
            _fail(k, f"must be an object, got {_kind(s.get(k))}")
    _check_type(s["config"], ApfConfig, "config")
    c = s["config"]
    seeds = s.get("seeds")
    if not isinstance(seeds, list) or seeds != [c["seed"] + i for i in range(c["seeds"])]:
        _fail("seeds", f"must be the config's {c['seeds']} seed(s) from {c['seed']}")
    for k in ("wall_time_s", "train_time_s"):
        number(s.get(k), k, low=0)
    number(s.get("moves_total"), "moves_total", integer=True, low=0)
    best = None
    if s["schema"] >= 3:  # layout 3 cuts returns at the optimal episode's (RANGES)
        from ..measure.metrics import optimal_of

        opt = s["metrics"].get("optimal_return")
        best = optimal_of(opt.get("per_seed") if isinstance(opt, dict) else None)
    for name, m in s["metrics"].items():
        _metric(name, m, len(seeds), c, best)
    w = s["world"]
    for k in ("width", "height"):
        number(w.get(k), f"world.{k}", integer=True, low=1)
    rows = w.get("map")
    if not (isinstance(rows, list) and len(rows) == w["height"]
            and all(isinstance(r, str) and len(r) == w["width"] for r in rows)):
        _fail("world.map", f"must be {w['height']} rows of {w['width']} cells")
    if w.get("map_sha256") != map_digest(rows):
        _fail("world.map_sha256", "is not the hash of world.map")
    size = (w["width"], w["height"])
    for k in ("start", "goal"):
        _cell(w.get(k), f"world.{k}", size)
    number(w.get("clusters"), "world.clusters", integer=True, low=0)
    if not isinstance(w.get("phi_clipped"), bool):
        _fail("world.phi_clipped", f"must be true or false, got {_kind(w.get('phi_clipped'))}")
    if not all(isinstance(k, str) and isinstance(v, str) for k, v in s["versions"].items()):
        _fail("versions", "must map package names to version strings")
    if not isinstance(s.get("greedy_trace"), list) or len(s["greedy_trace"]) != len(seeds):
        _fail("greedy_trace", f"must be a list of {len(seeds)} path(s), one per seed")
    for i, t in enumerate(s["greedy_trace"]):
        _trace(t, f"greedy_trace.{i}", size)
    files = s.get("files")
    if not isinstance(files, list) or EPISODES not in files:
        _fail("files", f"must be a list of the files written, {EPISODES} among them")
    for name in files:
        if not isinstance(name, str) or os.path.isabs(name) or ".." in Path(name).parts:
            _fail("files", f"{name!r} is not a file inside the run directory")
        d = s["file_digests"].get(name)
        if not (isinstance(d, dict) and isinstance(d.get("bytes"), int)
                and isinstance(d.get("sha256"), str) and re.fullmatch(r"[0-9a-f]{64}", d["sha256"])):
            _fail(f"file_digests.{name}", "must be {bytes, sha256}")
    return s


# --------------------------------------------------------------------------- episodes.npz

def _members(data: bytes) -> dict[str, tuple[np.dtype, tuple]]:
    """name -> (dtype, shape) of every array in an npz, read from the .npy headers."""
    out = {}
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        for info in z.infolist():
            if not info.filename.endswith(".npy"):
                raise ValueError(f"{info.filename} is not an array")
            with z.open(info) as f:
                major, _ = np.lib.format.read_magic(f)
                read = np.lib.format.read_array_header_1_0 if major == 1 else \
                    np.lib.format.read_array_header_2_0
                shape, _, dtype = read(f)
            out[info.filename[:-4]] = (dtype, shape)
    return out


def _expected(s: dict[str, Any]) -> dict[str, tuple[str, tuple]]:
    """name -> (dtype kinds, shape with None where any length goes) episodes.npz must hold."""
    from ..learn.records import ESCAPE_FIELDS, FIELDS

    c, w = s["config"], s["world"]
    n, e, cells = len(s["seeds"]), c["episodes"], w["width"] * w["height"]
    out = {f: ("f", (n, e)) for f in FIELDS}
    out.update(seeds=("iu", (n,)), d1=("f", (n, None)), d_qstar=("f", (n, None)),
               ptable=("f", (n, cells)), phi=("f", (cells,)), trace=("iu", (n, None, 2)))
    if c["escape"]["name"] != "none":
        out.update({f: ("f", (n, e)) for f in ESCAPE_FIELDS})
        out["water"] = ("f", (n, cells))
    return out


def _check_episodes(data: bytes, s: dict[str, Any]) -> None:
    try:
        got = _members(data)
    except Exception as e:  # noqa: BLE001 — any damage to the archive is one line
        raise _Bad(f"{EPISODES}: not a readable npz ({type(e).__name__})") from None
    want = _expected(s)
    if set(got) != set(want):
        miss, extra = sorted(set(want) - set(got)), sorted(set(got) - set(want))
        raise _Bad(f"{EPISODES}: " + "; ".join(
            [f"misses {', '.join(miss)}"] * bool(miss) + [f"has no place for {', '.join(extra)}"] * bool(extra)))
    for name, (kinds, shape) in want.items():
        dtype, have = got[name]
        if dtype.kind not in kinds or len(have) != len(shape) or any(
                w is not None and h != w for h, w in zip(have, shape)):
            want_shape = "×".join("n" if x is None else str(x) for x in shape)
            raise _Bad(f"{EPISODES}: {name} is {dtype} {have}, expected {want_shape}")


def load_episodes(path: Path, summary: dict[str, Any]) -> dict[str, np.ndarray]:
    """episodes.npz of a verified run as arrays, from bytes whose SHA-256 is checked again
    (UnverifiedRun if the file changed since it was verified)."""
    from ..learn.records import ESCAPE_FIELDS, FIELDS

    path = Path(path)
    data = _read_checked(path, EPISODES, summary)
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            arrs = {k: z[k] for k in z.files}
    except Exception as e:  # noqa: BLE001 — verify_run read its headers; the data is damaged
        raise UnverifiedRun(path, f"{EPISODES}: not a readable npz ({type(e).__name__}); "
                            f"{RERUN}") from None
    for name in (*FIELDS, *ESCAPE_FIELDS, "d1", "d_qstar"):  # what write_run checks finite
        if name in arrs and not np.isfinite(arrs[name]).all():
            raise UnverifiedRun(path, f"{EPISODES}: {name} holds NaN or infinite values "
                                f"(apf writes none); {RERUN}")
    return arrs


def _read_checked(path: Path, name: str, s: dict[str, Any]) -> bytes:
    want = s["file_digests"][name]
    f = path / name
    if not f.is_file():
        raise UnverifiedRun(path, f"{name} is missing (its {SUMMARY} lists it); {RERUN}")
    try:
        data = f.read_bytes()
    except OSError as e:
        raise UnverifiedRun(path, f"{name} cannot be read ({e.strerror or e})") from None
    if len(data) != want["bytes"] or hashlib.sha256(data).hexdigest() != want["sha256"]:
        how = f"has {len(data)} bytes, its {SUMMARY} recorded {want['bytes']}" \
            if len(data) != want["bytes"] else f"does not match the SHA-256 its {SUMMARY} records"
        raise UnverifiedRun(path, f"{name} {how} (another run's, or changed since); {RERUN}")
    return data


# --------------------------------------------------------------------------- a run

def verify_run(path: Path | str, *, files: str = "data") -> dict[str, Any]:
    """The summary of a run directory that verifies (module docstring), else UnverifiedRun.
    files="data": summary.json and episodes.npz; "all": every file the summary lists."""
    path = Path(path)
    if not (path / SUMMARY).is_file():
        raise UnverifiedRun(path, f"no {SUMMARY}")
    s = read_json(path / SUMMARY)
    try:
        check_summary(s)
        _check_episodes(_read_checked(path, EPISODES, s), s)
    except _Bad as e:
        raise UnverifiedRun(path, f"{SUMMARY}: {e}; {RERUN}"
                            if not str(e).startswith(EPISODES) else f"{e}; {RERUN}") from None
    if files == "all":
        for name in s["files"]:
            if name != EPISODES:
                _read_checked(path, name, s)
    return s


def config_disagrees(config: dict[str, Any], overrides: Sequence[str]) -> str | None:
    """The first of a job's overrides (.hydra/overrides.yaml) that its summary's config does
    not hold — `kappa=5` beside a summary of κ = 15 is another job's summary — or None.
    Plain values and group choices are compared; what a preset or a dict sets is not."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    for line in overrides:
        try:
            o = parser.parse_override(line)
        except Exception:  # noqa: BLE001 — Hydra ran it, so it parsed then: not comparable
            continue
        key = o.key_or_group
        if o.is_delete() or o.is_sweep_override() or key.startswith("hydra.") or o.package \
                or key.split(".")[0] in UNCOMPARED:
            continue
        node: Any = config
        for part in key.split("."):
            node = node.get(part, _ABSENT) if isinstance(node, dict) else _ABSENT
        if isinstance(node, dict) and "name" in node:  # a group: its chosen option
            node = node["name"]
        v = o.value()
        if node is _ABSENT or isinstance(v, (dict, list)) or isinstance(node, (dict, list)) \
                or (isinstance(v, str) and "${" in v):
            continue
        same = (float(v) == float(node) if isinstance(v, (int, float)) and not isinstance(v, bool)
                and isinstance(node, (int, float)) and not isinstance(node, bool)
                else str(v) == str(node))
        if not same:
            return f"{line} (its .hydra/overrides.yaml), but its {SUMMARY} is of {key}={node}"
    return None


_ABSENT = object()
# keys that do not change a run's results (rundir.RESUME_IGNORES, and plots: figures can be
# drawn later): a resumed sweep rewrites them in .hydra/ beside the summary it kept
UNCOMPARED = ("resume", "progress", "quiet", "logger", "limits", "plots", "figures")
