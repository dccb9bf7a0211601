"""The `apf-report` command line: argument parsing and one-line errors (exit status 2)."""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .jobs import PROG, ReportError, warn


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (docs/model.md §9)
        raise ReportError(message)


DESCRIPTION = """\
The report of apf sweeps: for each DIR, the tables and figures of what was swept
(report.md, table.csv and report_figures/ in OUT); and the preset sweeps against
the thesis."""

EPILOG = """\
common commands:
  apf-report outputs/multirun/DATE/TIME   a sweep's report, written into it
  apf-report SWEEP_A SWEEP_B --out both   several sweeps in one report
  apf-report --job-figures SWEEP          draw a plots=false sweep's figures too
  apf-report --thesis outputs/thesis      the preset sweeps against the thesis
  apf-report --reproduce outputs/thesis   run every preset, then --thesis
  apf-report --reproduce ROOT --resume    finish an interrupted reproduction

A DIR is a run directory (with summary.json) or a sweep directory (what apf -m
wrote: multirun.yaml and a directory per job); a folder that merely holds runs
is refused. Bad input: one line on stderr, exit status 2, nothing written.
More: apf --help (runs and sweeps); docs/reproducing.md (presets, thesis)."""


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description=DESCRIPTION, epilog=EPILOG,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dirs", nargs="*", metavar="DIR", help="sweep (multirun) or run directories")
    p.add_argument("--out", metavar="OUT", help="where report.md, table.csv and report_figures/ "
                   "go (default: the first DIR)")
    p.add_argument("--thesis", metavar="ROOT", help="compare the preset sweeps under ROOT with "
                   "the thesis: ROOT/REPORT.md")
    p.add_argument("--reproduce", metavar="ROOT", help="run every preset sweep into ROOT, report "
                   "each, then write ROOT/REPORT.md (make reproduce-thesis)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="with --reproduce: an extra override for every sweep (repeatable)")
    p.add_argument("--robustness-maps", type=int, default=0, metavar="N",
                   help="with --reproduce: also each setup's map-family study on N maps "
                   "(apf-robustness, trained in the same pool), linked from REPORT.md")
    p.add_argument("--robustness-set", action="append", default=[], metavar="KEY=VALUE",
                   help="with --robustness-maps: an extra apf-robustness argument (repeatable)")
    p.add_argument("--resume", action="store_true",
                   help="with --reproduce: keep the sweeps' finished jobs under ROOT and train "
                   "only the rest (each sweep with resume=true; the studies always resume)")
    p.add_argument("--job-figures", action="store_true",
                   help="first draw each job's own figures where missing (a sweep run with "
                   "plots=false), N processes at a time (--parallel; auto: one per CPU)")
    p.add_argument("--parallel", default="auto", metavar="N",
                   help="with --reproduce: the training pool's processes (auto: one per "
                   "CPU; with --launcher basic: sweeps run at a time, auto: min(2, CPUs)); "
                   "with --job-figures: processes")
    p.add_argument("--launcher", choices=("auto", "basic", "batched"), default="auto",
                   help="with --reproduce: Hydra launcher (auto: batched if installed)")
    p.add_argument("--quiet", action="store_true", help="print nothing but warnings and errors")
    return p


def main(argv: Sequence[str] | None = None) -> None:
    """The `apf-report` command: parse, run, one-line errors (exit 2 on bad input)."""
    from ..figures import style
    from ..run.config import FiguresConf
    from ..run.ui.console import make

    style.configure(FiguresConf())  # what a figure of no run's config is written as
    a = None
    try:
        a = _parser().parse_args(argv)
        console = None if a.quiet else make()
        if a.parallel == "auto":
            par = 0
        elif a.parallel.isdigit() and int(a.parallel) >= 1:
            par = int(a.parallel)
        else:
            raise ReportError(f"--parallel: must be auto or an integer >= 1, got {a.parallel!r}")
        if a.resume and not a.reproduce:
            raise ReportError("--resume goes with --reproduce")
        if a.job_figures and (a.reproduce or a.thesis):
            raise ReportError("--job-figures goes with DIRs, not --reproduce or --thesis")
        if a.reproduce:
            if a.dirs or a.thesis:
                raise ReportError("--reproduce takes no DIR and no --thesis")
            from .reproduce import reproduce

            if a.robustness_maps < 0:
                raise ReportError(f"--robustness-maps: must be >= 0, got {a.robustness_maps}")
            reproduce(a.reproduce, overrides=a.set, parallel=par, console=console,
                      launcher=a.launcher, robustness_maps=a.robustness_maps,
                      robustness_set=a.robustness_set, resume=a.resume)
        elif a.thesis:
            if a.dirs:
                raise ReportError("--thesis takes no DIR")
            from .thesis.report import thesis_report

            thesis_report(a.thesis, console=console)
        else:
            if not a.dirs:
                raise ReportError("give at least one run or multirun DIR (or --thesis ROOT)")
            if a.job_figures:
                from .job_figures import job_figures
                from .jobs import load_jobs

                load_jobs(a.dirs, quiet=True)  # every run verifies before one figure is drawn

                drawn = job_figures(a.dirs, par, console=console)
                for d, err in drawn["failed"]:
                    warn(f"no figures for {d}: {err}")
            from .sweep import report

            report(a.dirs, a.out, console=console)
    except ReportError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        sys.exit(2)
    except RuntimeError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        sys.exit(1)
    except OSError as e:  # what it writes besides --out (--thesis, --reproduce, figures)
        from ..run.lock import location_error

        where = e.filename or "the output"
        print(f"{PROG}: error: {location_error('output', where, e)}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        again = ""
        if a is not None and a.reproduce:  # its finished jobs and maps are on disk
            again = (f"; finish it with {PROG} --reproduce {a.reproduce} --resume "
                     "(make reproduce-thesis THESIS_RESUME=1)")
        print(f"{PROG}: interrupted{again}", file=sys.stderr)
        sys.exit(130)
