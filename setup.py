"""Which packages the wheel holds: found in the tree, so a new folder cannot be left out
(pyproject.toml has everything else; tests/test_packaging.py checks the list).

conf/ lives at the top of the repo but ships inside the package as apfcli.conf, so Hydra
finds it from an installed wheel as well as from an editable install. hydra_plugins/ is
a namespace package (no __init__.py) that Hydra scans for plugins, shared with every other
installed Hydra plugin; it is listed so an editable install maps it to a real folder.
"""
from setuptools import find_namespace_packages, find_packages, setup

PACKAGE_DIR = {"apfcli": "apfcli", "apfcli.conf": "conf"}


def packages(root: str = ".") -> list[str]:
    """apfcli's packages, conf/'s as apfcli.conf.*, and hydra_plugins.* (the batched launcher)."""
    return [*find_packages(root, include=["apfcli", "apfcli.*"]),
            "apfcli.conf", *(f"apfcli.conf.{p}" for p in find_packages(f"{root}/conf")),
            *find_namespace_packages(root, include=["hydra_plugins", "hydra_plugins.*"],
                                     exclude=["*__pycache__*"])]


if __name__ == "__main__":
    setup(package_dir=PACKAGE_DIR, packages=packages())
