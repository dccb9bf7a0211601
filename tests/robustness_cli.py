"""`apf-robustness` run in this process, for the robustness tests: sys.argv and the SIGTERM
handler (the study installs its own) are put back afterwards."""
from __future__ import annotations

import signal
import sys

from apfcli.robustness import cli


def run_cli(args: list[str]) -> None:
    old_argv, old_term = sys.argv, signal.getsignal(signal.SIGTERM)
    sys.argv = ["apf-robustness", *args]
    try:
        cli.main()
    finally:
        sys.argv = old_argv
        signal.signal(signal.SIGTERM, old_term)
