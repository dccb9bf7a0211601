"""`apf-report DIR...`: the report of a sweep — every registered section, greedy paths, all runs.

It reads every job's `summary.json` (skipping incomplete jobs with a warning), finds what
was swept from the jobs' resolved configs, runs the sections that recognise the sweep
(apfcli/report/sections/) and writes `report.md`, `table.csv`, `report_figures/*.png` (or
.svg, .pdf: the runs' figures.format) and the tidy tables `results.parquet` and
`episodes.parquet` (apfcli/report/tidy.py) into OUT (default: the first DIR).
"""
from __future__ import annotations

import contextlib
import os
import secrets
import shutil
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

from ..run.lock import location_error
from .charts import fig_paths
from .jobs import PROG, Job, ReportError, fmt_value, job_label, level_label, load_jobs, swept_keys
from .numbers import CI_NOTE
from .render import write_text
from .sections import ordered
from .sections.generic import generic_section, metric_names, table_csv
from .tidy import write_tidy

FIGDIR = "report_figures"


def _fixed_summary(jobs: Sequence[Job], swept: Sequence[str]) -> str:
    j = jobs[0]
    fixed = [k for k in ("setup", "level", "kappa", "tau", "q", "episodes", "seeds", "seed",
                         "alpha", "gamma") if k not in swept]
    return ", ".join(f"{k} = {fmt_value(j.get(k))}" for k in fixed)


def build_report(jobs: Sequence[Job], out: Path, sources: Sequence[Path | str]) -> dict[str, Any]:
    """Write OUT/report.md, OUT/table.csv and OUT/report_figures/; return what was found."""
    out = Path(out)
    figdir = out / FIGDIR
    figdir.mkdir(parents=True, exist_ok=True)
    for old in (f for ext in ("png", "svg", "pdf") for f in figdir.glob(f"*.{ext}")):
        old.unlink()  # a previous report's figures, in whichever format it wrote them
    from ..figures import style
    from ..run.config import FiguresConf

    # the figures in the format and resolution the runs were made with (figures.*; runs
    # older than that key: the schema's)
    runs = (jobs[0].summary.get("config") or {}).get("figures") if jobs else None
    style.configure(runs or FiguresConf())
    swept = swept_keys(jobs)
    metrics = metric_names(jobs)
    sections = [s for s in (r.build(jobs, swept, figdir) for r in ordered()) if s is not None]
    paths = None
    if len(jobs) <= 12:
        labels = [level_label(j, swept) if "level" in swept else job_label(j, swept) for j in jobs]
        paths = fig_paths(jobs, labels, figdir / "greedy_paths.png", "Greedy paths")
    generic = generic_section(jobs, swept, metrics)
    md = ["# Sweep report\n",
          f"Sources: {', '.join(f'`{s}`' for s in sources)} — {len(jobs)} complete job(s). "
          f"Written by `{PROG}` on {datetime.now().strftime('%Y-%m-%d %H:%M')}.\n",
          f"Swept: {', '.join(f'`{k}`' for k in swept) or 'nothing (one configuration)'}. "
          f"Fixed: {_fixed_summary(jobs, swept)}.\n",
          f"Recognised: {', '.join(s.title for s in sections) or 'no thesis analysis (generic table only)'}.\n",
          CI_NOTE + "\n"]
    for s in sections:
        md.append(f"## {s.title}\n\n{s.md}")
        md += [f"![{f.stem}]({FIGDIR}/{f.name})\n" for f in s.figures]
    if paths:
        md.append(f"## Greedy paths\n\n![greedy paths]({FIGDIR}/{paths.name})\n")
    md.append(f"## All runs\n\n{generic.md}")
    write_text(out / "report.md", "\n".join(md))
    write_text(out / "table.csv", table_csv(jobs, swept, metrics))
    tidy = write_tidy(jobs, swept, out)  # results.parquet, episodes.parquet for pandas
    return {"swept": swept, "sections": sections, "generic": generic, "out": out, "tidy": tidy,
            "figures": [f for s in sections for f in s.figures] + ([paths] if paths else [])}


def report(dirs: Sequence[Path | str], out: Path | str | None = None, *, console=None,
           quiet: bool = False) -> dict[str, Any]:
    """Load the jobs of `dirs`, write the report into `out` (default dirs[0]), print it.

    The report is written whole or not at all: into a temporary folder inside OUT, then
    moved into place (no space is needed for that). An OUT that cannot be written — a
    file, inside a file, read-only, full, a name too long — is a ReportError naming it,
    and nothing is left of the attempt (not even the folders it made)."""
    jobs = load_jobs(dirs, quiet=quiet)
    key = "--out" if out is not None else "DIR"
    out = Path(out) if out is not None else Path(dirs[0])
    stage = out / f".apf-report.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    made: list[Path] = []
    try:
        if out.exists() and not out.is_dir():
            raise ReportError(f"{out}: --out must be a directory")
        made = [d for d in (out, *out.parents) if not d.exists()]
        out.mkdir(parents=True, exist_ok=True)
        stage.mkdir()
        res = build_report(jobs, stage, dirs)
        _publish(stage, out)
    except OSError as e:
        shutil.rmtree(stage, ignore_errors=True)
        for d in made:  # innermost first
            with contextlib.suppress(OSError):
                d.rmdir()
        name = str(e.filename or "")
        for tmp in (str(stage.absolute()), str(stage)):  # the file by the name it would have
            name = name.replace(tmp, str(out.absolute() if tmp.startswith("/") else out))
        e = OSError(e.errno, e.strerror, name or None)
        raise ReportError(location_error(key, out, e)) from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    moved = lambda p: out / Path(p).relative_to(stage)  # noqa: E731
    res = {**res, "out": out, "tidy": [moved(p) for p in res["tidy"]],
           "figures": [moved(p) for p in res["figures"]]}
    if console is not None:
        for s in res["sections"]:
            for t in s.console:
                console.print(t)
        if not res["sections"]:
            for t in res["generic"].console:
                console.print(t)
        from ..run.ui.console import fit_parts

        wrote = [f"wrote {out / 'report.md'}", str(out / "table.csv"), *map(str, res["tidy"]),
                 f"{len(res['figures'])} figure(s) in {out / FIGDIR}"]
        console.print(fit_parts(wrote, console.width, sep=", "), highlight=False, markup=False,
                      soft_wrap=True)
    return res


# what a report owns in OUT: replaced by the new report's, or removed if it has none
OWNED = ("report.md", "table.csv", "results.parquet", "results.csv", "episodes.parquet",
         "episodes.csv")


def _publish(stage: Path, out: Path) -> None:
    """Move the report written in `stage` into `out`, file by file (renames), and remove
    what an earlier report left that this one did not write."""
    new = {p.relative_to(stage) for p in stage.rglob("*") if p.is_file()}
    old = {Path(n) for n in OWNED} | {p.relative_to(out) for ext in ("png", "svg", "pdf")
                                      for p in (out / FIGDIR).glob(f"*.{ext}")}
    (out / FIGDIR).mkdir(exist_ok=True)
    for rel in sorted(new):
        os.replace(stage / rel, out / rel)
    for rel in old - new:
        (out / rel).unlink(missing_ok=True)
