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
from pathlib import Path
from typing import Sequence

from ..atomic import atomic_write_bytes
from ..report.docblock import replace_block
from ..errors import ConfigError
from . import outputs

DOC_BLOCK = "make robustness-doc"
REPORT_BLOCK = "apf-robustness"


def studies(dirs: Sequence[Path]) -> list[tuple[Path, dict]]:
    """(dir, robustness.json) of every study among dirs; a missing one is skipped with a
    warning. Each is checked before a page is built on it: its study.json and every map
    file (apfcli/robustness/store.py), and the maps and verdicts it summarises must be
    those files' (ConfigError naming the file)."""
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
        out.append((d, stored))
    return out


def doc_block(found: Sequence[tuple[Path, dict]]) -> str:
    """Each family's header and claim table."""
    parts = []
    for _, s in found:
        parts.append(f"#### Family `{s['family']}`\n\n{outputs.header(s)}\n{outputs.table(s)}")
    return "\n".join(parts) or "*No study yet: run `make robustness`.*\n"


def report_block(found: Sequence[tuple[Path, dict]], report: Path) -> str:
    """Per family: a link to its ROBUSTNESS.md and each claim's fraction [interval]."""
    lines = ["How often each claim holds on other maps of the same family (apf-robustness, "
             "the same rules as above; docs/robustness.md):", ""]
    for d, s in found:
        rel = os.path.relpath(d / outputs.MARKDOWN, report.parent)
        lines.append(f"- **[{s['family']}]({rel})** — {s['maps_done']} maps, {s['seeds']} seeds × "
                     f"{s['episodes']} episodes: " + "; ".join(
                         f"`{c['id']}` {outputs._pct(c['fraction'])} [{outputs._pct(c['ci95'][0])}, "
                         f"{outputs._pct(c['ci95'][1])}] ({c['class']})" for c in s["claims"]))
    return "\n".join(lines) + "\n"


def link_report(report: Path, dirs: Sequence[Path]) -> None:
    """Put (or replace) the robustness block in REPORT.md."""
    text = report_block(studies(dirs), report)
    src = report.read_text(encoding="utf-8")
    begin = f"<!-- begin generated: {REPORT_BLOCK} -->"
    if begin not in src:
        src = (src.rstrip("\n") + f"\n\n## Across map families\n\n{begin}\n\n<!-- end generated -->\n")
        atomic_write_bytes(report, src.encode("utf-8"))
    replace_block(report, REPORT_BLOCK, text)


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
