"""REPORT.md's provenance block and claims.json's `provenance`: which code, command, machine,
seeds and settings produced the runs, read from the run directories' recorded configs
(summary.json), not from defaults; and the maps as run, drawn small."""
from __future__ import annotations

import os
import platform
import subprocess
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from .context import PRESETS, ThesisContext

# the recorded settings every preset's runs share or not (flat config keys)
SETTINGS = (("episodes", "episodes"), ("alpha", "α"), ("gamma", "γ"), ("max_steps", "step limit"),
            ("eval_every", "ε = 0 evaluation every"), ("q_init", "Q init"), ("vmax", "vmax"))
EPSILON = ("epsilon.name", "epsilon.kind", "epsilon.a", "epsilon.b", "epsilon.c")
NOT_RECORDED = "not recorded"


def _git(repo: Path, *args: str) -> str | None:
    try:
        r = subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True,
                           timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() if r.returncode == 0 else None


def code_version(repo: Path | None = None) -> dict[str, Any]:
    """The commit of the checkout this package runs from, and whether tracked files differ
    from it ("dirty"); None where it is no git checkout (an installed package)."""
    repo = repo or Path(__file__).resolve().parents[3]
    commit = _git(repo, "rev-parse", "HEAD")
    if commit is None:
        return {"commit": None, "dirty": None}
    status = _git(repo, "status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": bool(status) if status is not None else None}


def machine() -> dict[str, Any]:
    """CPU model and cores of the machine writing the report."""
    model = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": model or NOT_RECORDED, "cores": os.cpu_count(), "system": platform.platform()}


def _values(jobs, key: str) -> list[Any]:
    vals = [j.flat.get(key, NOT_RECORDED) for j in jobs]
    return list(dict.fromkeys(vals))


def _swept(jobs, key: str) -> list[Any]:
    return sorted({j.flat.get(key) for j in jobs if j.flat.get(key) is not None}, key=float)


def provenance(ctx: ThesisContext, root: Path, timing: dict | None = None,
               command: str | None = None) -> dict[str, Any]:
    """Everything the provenance block prints, as data (also claims.json's `provenance`)."""
    presets = {}
    for p in PRESETS:
        jobs = ctx.jobs.get(p, [])
        if not jobs:
            continue
        seeds = sorted({s for j in jobs for s in j.seeds})
        eps = {k.split(".", 1)[1]: _values(jobs, k) for k in EPSILON}
        levels = {}
        for j in jobs:
            lv = {k[len("level."):]: v for k, v in sorted(j.flat.items()) if k.startswith("level.")}
            levels.setdefault(str(lv.get("name")), lv)
        presets[p] = {"jobs": len(jobs), "seeds": seeds,
                      "seeds_per_job": sorted({len(j.seeds) for j in jobs}),
                      **{k: _values(jobs, k) for k, _ in SETTINGS},
                      "epsilon": eps, "levels": levels,
                      "kappa": _swept(jobs, "kappa"), "tau": _swept(jobs, "tau"), "q": _swept(jobs, "q"),
                      "apf": sorted({str((j.summary.get("versions") or {}).get("apf", NOT_RECORDED))
                                     for j in jobs})}
    maps = {}
    for p in PRESETS:
        for j in ctx.jobs.get(p, []):
            w = j.summary.get("world") or {}
            name = str(j.get("setup"))
            if w.get("map") and name not in maps:
                maps[name] = list(w["map"])
    t = timing or {}
    cmd = command or t.get("command") or (  # timing.json: written by --reproduce only
        f"python -m apfcli.report --reproduce {root}"
        + "".join(f" --set {o}" for o in t.get("overrides") or [])
        + (" --resume" if t.get("resumed") else "")
        + " (what make reproduce-thesis runs)" if t else f"python -m apfcli.report --thesis {root}")
    return {"code": code_version(), "command": cmd,
            "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
            "runs_finished": t.get("finished"), "machine": machine(), "presets": presets,
            "maps": maps}


def _one(vals: list[Any]) -> str:
    return ", ".join(str(v) for v in vals)


def _seeds(s: list[int]) -> str:
    if s and s == list(range(s[0], s[-1] + 1)) and len(s) > 2:
        return f"{s[0]}–{s[-1]}"
    return ", ".join(map(str, s)) or "—"


def provenance_md(p: dict[str, Any]) -> str:
    """The provenance block, Markdown."""
    code = p["code"]
    commit = (f"`{code['commit'][:12]}`" + (" (dirty: tracked files differ from it)" if code["dirty"]
                                              else "") if code.get("commit") else
              "unknown (not a git checkout)")
    m = p["machine"]
    out = ["## Provenance\n",
           f"- **Code:** commit {commit} (the checkout that wrote this report; each run's "
           "summary.json records its apf version, below)",
           f"- **Command:** `{p['command']}`",
           f"- **Date:** {p['date']}" + (f"; runs finished {p['runs_finished']}"
                                         if p.get("runs_finished") else ""),
           f"- **Machine:** {m['cpu']}, {m['cores']} cores ({m['system']})", ""]
    rows = []
    for name, x in p["presets"].items():
        eps = x["epsilon"]
        eps_txt = (f"{_one(eps.get('kind', []))}: a = {_one(eps.get('a', []))}, b = "
                   f"{_one(eps.get('b', []))}, c = {_one(eps.get('c', []))}")
        lv = "; ".join(f"{n}: " + ", ".join(f"{k} = {v}" for k, v in d.items() if k != "name")
                       for n, d in x["levels"].items())
        swept = ", ".join(f"{s} ∈ {{{', '.join(f'{v:g}' for v in x[s])}}}" for s in ("kappa", "tau", "q")
                          if x[s])
        rows.append(f"| {name} | {x['jobs']} | {_seeds(x['seeds'])} ({_one(x['seeds_per_job'])} per job) "
                    f"| {_one(x['episodes'])} | {_one(x['alpha'])} | {_one(x['gamma'])} | {eps_txt} "
                    f"| {_one(x['max_steps'])} | {lv} | {swept} | {_one(x['apf'])} |")
    if rows:
        out += ["| preset | jobs | seeds (ids) | episodes | α | γ | ε schedule | step limit | "
                "levels (settings) | κ, τ, q | apf |", "|" + "---|" * 11, *rows, ""]
    if p["maps"]:
        names = list(p["maps"])
        width = max(len(r) for rows_ in p["maps"].values() for r in rows_)
        height = max(len(v) for v in p["maps"].values())
        head = "   ".join(f"setup {n}".ljust(width) for n in names)
        body = ["   ".join((p["maps"][n][i] if i < len(p["maps"][n]) else "").ljust(width)
                           for n in names) for i in range(height)]
        out += ["The maps as run (from summary.json; S start, G goal, # obstacle):", "",
                "```", head, *body, "```", ""]
    return "\n".join(out) + "\n"
