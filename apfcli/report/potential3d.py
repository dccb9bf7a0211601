"""`python -m apfcli.report.potential3d RUN_DIR...`: Φ of each run's map as a 3-D surface.

The option beside a run's 2-D potential.png (apfcli/figures/surface.py): writes
RUN_DIR/figures/potential_3d.png for every complete run directory given (or every job of a
multirun directory). Bad input: one line, exit status 2.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from ..errors import ConfigError
from ..run import rundir
from .jobs import ReportError, job_dirs


def main(argv: Sequence[str] | None = None) -> int:
    """Write figures/potential_3d.png into every run directory under the DIRs given."""
    p = argparse.ArgumentParser(prog="python -m apfcli.report.potential3d",
                                description="Φ of a run's map as a 3-D terraced surface")
    p.add_argument("dirs", nargs="+", type=Path, metavar="DIR", help="run or multirun directories")
    args = p.parse_args(argv)
    from ..figures import style
    from ..figures.canvas import save_figure
    from ..figures.registry import map_caption
    from ..figures.surface import fig_potential_3d
    from ..run.config import FiguresConf

    style.configure(FiguresConf())  # written as the schema's figures.format and .dpi

    try:
        runs = [j for d in args.dirs for j in job_dirs(d)]
    except ReportError as e:
        print(f"{p.prog}: error: {e}", file=sys.stderr)
        return 2
    if not runs:
        print(f"{p.prog}: error: no complete run under {' '.join(map(str, args.dirs))}",
              file=sys.stderr)
        return 2
    for d in runs:
        try:
            config, world, _ = rundir.load_results(d)
        except (ValueError, ConfigError) as e:
            print(f"{p.prog}: error: {e}", file=sys.stderr)
            return 2
        out = d / "figures" / "potential_3d.png"
        out.parent.mkdir(exist_ok=True)
        print(save_figure(fig_potential_3d(world, map_caption(config)), out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
