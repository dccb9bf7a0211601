"""Doc generators: the commands that write the generated blocks of README.md and docs/.

Run from the repository's root (`python -m tools.readme README.md`, the Makefile's docs-*
targets); they read apf's outputs through the installed package and are not part of the
wheel (setup.py ships apfcli and hydra_plugins only).
"""
