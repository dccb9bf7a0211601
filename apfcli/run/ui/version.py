"""`apf --version`: apf's version, then Python's and those of the packages apf requires.

The packages are the ones apf's own metadata requires (pyproject.toml's `dependencies`, no
extra), so the list cannot fall behind them; an installed optional integration is named
on a line of its own. Nothing else is imported: the answer costs no Hydra start-up.
"""
from __future__ import annotations

import platform
import re
from importlib import metadata

OPTIONAL = ("gymnasium", "optuna", "submitit", "hydra-joblib-launcher", "mlflow-skinny",
            "tensorboard", "wandb", "pandas", "pyarrow")


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return ""


def required() -> list[str]:
    """The names of the packages apf requires (not those of an extra), in its order."""
    out = []
    for req in metadata.requires("apf") or []:
        if "extra ==" in req:
            continue
        out.append(re.match(r"[A-Za-z0-9_.\-]+", req).group(0))
    return out


def version_text() -> str:
    """`apf 0.1.0`, then `python … · numpy … · hydra-core …` and the optional packages."""
    deps = " · ".join(f"{n} {_version(n) or 'missing'}" for n in required())
    extra = " · ".join(f"{n} {v}" for n in OPTIONAL if (v := _version(n)))
    lines = [f"apf {_version('apf') or 'unknown'}",
             f"python {platform.python_version()} · {deps}"]
    if extra:
        lines.append(f"optional: {extra}")
    return "\n".join(lines)


def print_version() -> None:
    """Print version_text(), each line broken between its parts to fit the console."""
    import os
    import shutil

    from .console import fit_parts  # rich's Console is not needed: plain lines

    width = shutil.get_terminal_size((int(os.environ.get("COLUMNS", 0) or 100), 24)).columns
    for line in version_text().splitlines():
        print(fit_parts(line.split(" · "), width))
