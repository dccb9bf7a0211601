"""Robustness studies into pages: docs/robustness.md's generated block, and a link from the
thesis report (REPORT.md) to each setup family's study.

    python -m apfcli.robustness.link --doc docs/robustness.md DIR...
    python -m apfcli.robustness.link --report outputs/thesis/REPORT.md DIR...

Each DIR is a study (apf-robustness out=DIR). The report's block is appended to REPORT.md
the first time and replaced after that, so the thesis report's own code never needs to
know about robustness studies.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from ..atomic import atomic_write_bytes
from ..errors import ConfigError
from ..report.docblock import replace_block
from . import outputs

DOC_BLOCK = "make robustness-doc"
REPORT_BLOCK = "apf-robustness"


def studies(dirs: Sequence[Path]) -> list[tuple[Path, dict]]:
    """(dir, summary) of every study among dirs, summarised from its map files by this code
    (with robustness.json's run times); a missing one is skipped with a warning. Each is
    checked before a page is built on it: its study.json and every map file
    (apfcli/robustness/store.py), and the maps and verdicts it summarises must be those
    files' (ConfigError naming the file)."""
    from .store import checked_maps, read_study

    out = []
    for d in map(Path, dirs):
        f = d / outputs.JSON
        if not f.exists():
            print(f"apf-robustness: warning: {d}: no {outputs.JSON} (not studied yet)", file=sys.stderr)
            continue
        study = read_study(d)
        results = checked_maps(d, claims=[c["id"] for c in study["claims"]])
        try:
            stored = json.loads(f.read_text())
        except (OSError, ValueError) as e:
            raise ConfigError(f"{f}: cannot be read ({type(e).__name__})") from None
        want = json.loads(json.dumps(outputs.summarize(study["meta"], study["claims"],
                                                       list(results.values()))))
        # the maps and their verdicts (what every number of the page is counted from); the
        # claims' summaries are derived, and an older study's may be laid out otherwise
        keys = ("index", "seed", "map", "verdicts")
        if not isinstance(stored, dict) or stored.get("maps_done") != want["maps_done"] \
                or not isinstance(stored.get("maps"), list) or [
                    {k: m.get(k) for k in keys} if isinstance(m, dict) else m for m in stored["maps"]
                ] != [{k: m[k] for k in keys} for m in want["maps"]]:
            raise ConfigError(f"{f}: does not match the study's maps/ (edited, or left by an "
                              "older run); rerun apf-robustness with resume=true to rewrite it")
        # the page shows the claims summarised by this code from the maps' own verdicts and
        # effects (a robustness.json of an older apf may summarise them otherwise)
        out.append((d, {**want, **{k: stored[k] for k in ("wall_time_s", "map_wall_s") if k in stored}}))
    return out


def doc_block(found: Sequence[tuple[Path, dict]]) -> str:
    """Each family's header, power and claim table."""
    parts = []
    for _, s in found:
        parts.append(f"#### Family `{s['family']}`\n\n{outputs.header(s)}\n{outputs.power_text(s)}\n"
                     f"{outputs.table(s)}")
    return "\n".join(parts) or "*No study yet: run `make robustness`.*\n"


def _code(s: dict) -> str:
    c = (s.get("code") or {}).get("commit")
    if not c:
        return "rules of an unknown commit"
    return f"rules of commit {c[:10]}" + (" with local changes" if (s.get("code") or {}).get("dirty") else "")


def report_block(found: Sequence[tuple[Path, dict]], report: Path) -> str:
    """Per claim, its verdict in this report (claims.json beside REPORT.md) beside its verdicts
    over other maps of its family: holds / not / undecided maps, the fraction among decided
    maps [interval], the sign test across maps, the class; a link per family."""
    verdicts = {c["id"]: c for c in _claims_json(report).get("claims", [])}
    lines = ["How each claim fares on other maps of the same family (apf-robustness, the same "
             "rules as above; docs/robustness.md explains power, the test across maps and the "
             "classes), beside its verdict here:", ""]
    for d, s in found:
        rel = os.path.relpath(d / outputs.MARKDOWN, report.parent)
        weak = sum(1 for p in (s.get("power") or {}).values() if not p.get("decides", True))
        lines.append(f"- **[{s['family']}]({rel})** — {s['maps_done']} maps, {s['seeds']} seeds × "
                     f"{s['episodes']} episodes, {_code(s)}"
                     + (f"; **{weak} claims cannot reach α with {s['seeds']} seeds**" if weak else ""))
    lines += ["", "| claim | verdict here (basis) | effect here | family | holds / not / undecided "
              "| holds among decided [95% interval] | sign test across maps | class |",
              "|---|---|---|---|---|---|---|---|"]
    for _, s in found:
        for c in s["claims"]:
            v = verdicts.get(c["id"], {})
            here = f"{v['verdict']} ({v.get('basis') or 'test'})" if v.get("verdict") else "—"
            eff = outputs._g(v.get("effect")) if v.get("effect") is not None else "—"
            k, a = c["counts"], c["effect"]["across_maps"]
            lines.append(f"| `{c['id']}` | {here} | {eff} | {s['family']} | {k['holds']} / "
                         f"{k['does not hold']} / {k['unclear']} | {outputs._pct(c['fraction'])} "
                         f"[{outputs._pct(c['ci95'][0])}, {outputs._pct(c['ci95'][1])}] | "
                         f"{outputs._p(a['p_beyond'])} | {outputs._class_text(c)} |")
    return "\n".join(lines) + "\n"


def _claims_json(report: Path) -> dict:
    try:
        doc = json.loads((report.parent / "claims.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) else {}


def _record_in_claims_json(report: Path, found: Sequence[tuple[Path, dict]]) -> None:
    """claims.json's claims get `map_sensitivity`: per family, the counts, the fraction of
    decided maps on which the claim holds, its interval, the sign test across maps, its class
    and the study's size and commit."""
    doc = _claims_json(report)
    if not isinstance(doc.get("claims"), list):
        return
    per: dict[str, dict] = {}
    for _, s in found:
        for c in s["claims"]:
            per.setdefault(c["id"], {})[s["family"]] = {
                "fraction": c["fraction"], "ci95": c["ci95"], "class": c["class"],
                "leaning": c["leaning"], "counts": c["counts"],
                "p_across_maps": c["effect"]["across_maps"]["p_beyond"],
                "effect_median": c["effect"]["across_maps"]["median"],
                "smallest_p": (c.get("power") or {}).get("smallest_p"),
                "maps": s["maps_done"], "seeds": s["seeds"], "episodes": s["episodes"],
                "commit": (s.get("code") or {}).get("commit")}
    for c in doc["claims"]:
        if isinstance(c, dict):
            c["map_sensitivity"] = per.get(c.get("id")) or None
    atomic_write_bytes(report.parent / "claims.json",
                       (json.dumps(doc, indent=2, ensure_ascii=False) + "\n").encode("utf-8"))


def link_report(report: Path, dirs: Sequence[Path]) -> None:
    """Put (or replace) the robustness block in REPORT.md, and each claim's map sensitivity
    into claims.json."""
    found = studies(dirs)
    text = report_block(found, report)
    src = report.read_text(encoding="utf-8")
    begin = f"<!-- begin generated: {REPORT_BLOCK} -->"
    if begin not in src:
        src = (src.rstrip("\n") + f"\n\n## Across map families\n\n{begin}\n\n<!-- end generated -->\n")
        atomic_write_bytes(report, src.encode("utf-8"))
    replace_block(report, REPORT_BLOCK, text)
    _record_in_claims_json(report, found)


def main(argv: Sequence[str] | None = None) -> None:
    """The command line of this module."""
    ap = argparse.ArgumentParser(prog="python -m apfcli.robustness.link", description=__doc__.split("\n")[0])
    ap.add_argument("dirs", nargs="+", type=Path, help="study directories (apf-robustness out=DIR)")
    ap.add_argument("--doc", type=Path, help="write the generated block of this page (docs/robustness.md)")
    ap.add_argument("--report", type=Path, help="link the studies from this REPORT.md")
    a = ap.parse_args(argv)
    if not a.doc and not a.report:
        ap.error("give --doc PAGE and/or --report REPORT.md")
    for p in (a.doc, a.report):
        if p is not None and not p.exists():
            ap.error(f"{p}: no such file")
    try:
        found = studies(a.dirs)
    except ConfigError as e:
        print(f"{ap.prog}: error: {e}", file=sys.stderr)
        sys.exit(2)
    if a.doc:
        replace_block(a.doc, DOC_BLOCK, doc_block(found))
    if a.report:
        link_report(a.report, a.dirs)


if __name__ == "__main__":
    main()
