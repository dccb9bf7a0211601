"""A study's directory: what may be written into it, and what is read back from it
(docs/robustness.md, "What a study writes").

Everything here decides before anything is written: `inspect_out` says whether DIR may hold
this study (a new one, the same study continued, or a refusal naming why) and which of the
maps already there count; `read_study` and `read_map` check what a previous run left (its
schema, and each map's SHA-256 `digest` over its own content) before a study builds on it.
Bad input is a ConfigError, one line (docs/model.md §9).
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

from ..errors import ConfigError

STUDY = "study.json"
MAPS = "maps"  # DIR/maps/<index>.json
SHARDS = "shards"  # a multirun's jobs (hydra.sweep.dir)
# what a study (and Hydra's run of it) writes into DIR: anything else means DIR is not one
OWN = {STUDY, MAPS, SHARDS, ".hydra", "robustness.json", "ROBUSTNESS.md", "gallery.png",
       "forest.png", "statistics.png"}  # statistics.png: what studies before the forest plot drew
VERDICTS = ("holds", "does not hold", "unclear", "not run")


def digest(result: dict) -> str:
    """SHA-256 of a map result's content (its `digest` left out), as JSON reads it back."""
    body = {k: v for k, v in result.items() if k != "digest"}
    text = json.dumps(json.loads(json.dumps(body, allow_nan=False)), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def sealed(result: dict) -> dict:
    """The map result with its digest, as DIR/maps/<i>.json stores it."""
    return {**result, "digest": digest(result)}


def out_problem(out: Path) -> str | None:
    """Why DIR cannot be made or written, found without writing: a file in the way, a
    directory one may not write, a name too long; None if it can."""
    if not str(out).strip():
        return "out: is empty; give a directory"
    if out.exists() and not out.is_dir():
        return f"out: {out} is a file, not a directory"
    for part in out.parts:
        if len(part.encode()) > 255:
            return f"out: the name {part[:40]!r}... is longer than 255 bytes"
    p = out
    while not p.exists():
        if p.parent == p:
            break
        p = p.parent
    if p.exists() and not p.is_dir():
        return f"out: {out} lies under {p}, which is a file"
    if p.exists() and not os.access(p, os.W_OK | os.X_OK):
        return f"out: cannot write in {p}"
    return None


def _is_robustness_hydra(d: Path) -> bool:
    """DIR/.hydra was written by a run of apf-robustness (its config has a mapfamily)."""
    cfg = d / ".hydra" / "config.yaml"
    if not cfg.exists():
        return True
    try:
        import yaml

        got = yaml.safe_load(cfg.read_text())
    except Exception:  # noqa: BLE001 — a file yaml cannot read is not ours
        return False
    return isinstance(got, dict) and "mapfamily" in got


def own_files(out: Path) -> bool:
    """Does DIR hold only what a study (and Hydra's run of it) writes?"""
    return (all(p.name in OWN or p.name.startswith(".") for p in out.iterdir())
            and _is_robustness_hydra(out))


def read_study(out: Path) -> dict:
    """DIR/study.json, checked: a dict with `signature`, `meta` and `claims` (ConfigError)."""
    path = out / STUDY
    try:
        got = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise ConfigError(f"out: {path} cannot be read ({type(e).__name__}); it is not a "
                          "study this version can continue: move it aside or give another out=") from None
    if not (isinstance(got, dict) and isinstance(got.get("signature"), dict)
            and isinstance(got.get("meta"), dict) and isinstance(got.get("claims"), list)
            and all(isinstance(c, dict) and isinstance(c.get("id"), str) for c in got["claims"])):
        raise ConfigError(f"out: {path} is not a study's description (signature, meta, claims); "
                          "move it aside or give another out=")
    return got


def _canon(x: Any) -> str:
    return json.dumps(json.loads(json.dumps(x)), sort_keys=True)


def read_map(path: Path, maps: list | None = None, claims: list[str] | None = None) -> dict:
    """One DIR/maps/<i>.json, checked (ConfigError): a complete result with an index, its
    digest (when it records one) matching its content, and — given the study's `maps`
    (FamilyMap) and claim ids — the map and generator seed of that index and a verdict for
    every claim."""
    where = f"{path.parent.parent.name}/{MAPS}/{path.name}"
    try:
        r = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise ConfigError(f"resume: {where} cannot be read ({type(e).__name__}); move it aside "
                          "to study that map again") from None
    if not isinstance(r, dict) or not isinstance(r.get("index"), int) or isinstance(r["index"], bool) \
            or r.get("complete") is not True or not isinstance(r.get("verdicts"), dict):
        raise ConfigError(f"resume: {where} is not a map's result (index, verdicts, complete); "
                          "move it aside to study that map again")
    if "digest" in r and r["digest"] != digest(r):
        raise ConfigError(f"resume: {where} does not match its recorded SHA-256 digest (edited "
                          "or damaged); move it aside to study that map again")
    i = r["index"]
    if maps is not None:
        if not 0 <= i < len(maps):
            raise ConfigError(f"resume: {where} is map {i}, but the study has maps 0..{len(maps) - 1}")
        if r.get("map") != list(maps[i].rows) or r.get("seed") != maps[i].seed:
            raise ConfigError(f"resume: {where} is not map {i} of this study's family (its map or "
                              "generator seed differs); move it aside to study that map again")
    for cid in claims or []:
        v = r["verdicts"].get(cid)
        if not isinstance(v, dict) or v.get("verdict") not in VERDICTS:
            raise ConfigError(f"resume: {where} has no verdict on claim {cid}; move it aside to "
                              "study that map again")
    return r


def checked_maps(out: Path, maps: list | None = None,
                 claims: list[str] | None = None) -> dict[int, dict]:
    """Every DIR/maps/*.json, each checked by read_map (the first that does not check is a
    ConfigError); index -> result."""
    found: dict[int, dict] = {}
    for p in sorted((out / MAPS).glob("*.json")):
        r = read_map(p, maps, claims)
        if r["index"] in found:
            raise ConfigError(f"resume: {out.name}/{MAPS}/{p.name} repeats map {r['index']}; "
                              "move one of them aside")
        found[r["index"]] = r
    return found


def inspect_out(out: Path, plan, resume: bool, multirun: bool) -> dict[int, dict]:
    """May DIR hold this study? The maps it already holds that count (resume, or another
    shard of the same multirun), else none; nothing is written (ConfigError: why not)."""
    problem = out_problem(out)
    if problem:
        raise ConfigError(problem)
    if not out.is_dir():
        return {}
    if not own_files(out):
        raise ConfigError(f"out: {out} exists and is not a robustness study; refusing to write into it")
    if not (out / STUDY).exists():
        return {}
    if not (resume or multirun):
        return {}  # the same DIR studied afresh: its old maps go (prepare)
    stored = read_study(out)["signature"]
    sig = plan.signature()
    if _canon(stored) != _canon(sig):
        diff = [k for k in sig if _canon(stored.get(k)) != _canon(sig[k])]
        key = "resume" if resume else "out"
        raise ConfigError(f"{key}: {out} holds a study of another "
                          f"{'/'.join(diff) or 'kind'}; give another out="
                          + (" or drop resume" if resume else ""))
    return checked_maps(out, plan.maps, [c["id"] for c in plan.claims])


def prepare(out: Path, resume: bool, multirun: bool) -> None:
    """After inspect_out accepted DIR: a study started afresh drops the old maps."""
    if out.is_dir() and (out / STUDY).exists() and not (resume or multirun):
        for p in (out / MAPS).glob("*.json"):
            p.unlink()
