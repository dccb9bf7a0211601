"""`python -m apfcli.report` is `apf-report`."""
from .cli import main

main()
