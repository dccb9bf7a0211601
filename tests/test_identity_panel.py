"""The learning results of a panel of configs are exactly those recorded before (model §10).

tests/identity_panel.py lists the panel (every level, both trainer paths, random starts, the
ε restart, the unusual settings) and records it; a refactoring must leave every per-seed
metric and every array digest as recorded. The bits must not depend on the CPU either: a few
configs are also run with other CPU kernels (numpy's and glibc's AVX2/FMA/AVX-512 code off)
in a subprocess, and `make test-portable` runs the whole panel so.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import identity_panel as panel
import numpy as np
import pytest

RECORDED = json.loads(panel.DATA.read_text())
compute = functools.lru_cache(maxsize=None)(panel.compute)  # shared by the tests below


def test_the_panel_is_the_recorded_panel():
    assert sorted(RECORDED) == sorted(panel.PANEL)


@pytest.mark.parametrize("name", sorted(panel.PANEL))
def test_same_results_as_recorded(name):
    got = compute(name)
    want = RECORDED[name]
    # every recorded metric exactly as recorded (a metric added since may join them)
    assert {k: got["per_seed"].get(k) for k in want["per_seed"]} == want["per_seed"], name
    assert got["digest"] == want["digest"], name


# a fast-path softmax level (one agent at a time), a row-wise and a wide lock-step one, the ε
# decay and restart, and the discounts of every run
ACROSS_KERNELS = ["L1_k15_s1_fast", "L3c_fast", "L3b_restart_lockstep", "L3b_wide_lockstep"]


def _kernel_digest() -> str:
    """The portable exp and softmax on a batch wide enough for every code path, ε schedules
    and discounts: what pow and exp once computed."""
    from apfcli.agent import portable_exp, shell
    from apfcli.agent.epsilon import epsilon_series
    from apfcli.world.tables import powers, travel_rewards

    z = np.random.default_rng(5).normal(0, 40, (400, 9))
    h = hashlib.sha256(portable_exp.exp(np.minimum(z, 0.0)).tobytes())
    h.update(shell.softmax_cdf(z).tobytes())
    for b in (1.0015, 1.02, 1.05):
        h.update(epsilon_series({"kind": "restart", "a": 0.6, "b": b}, 2500, 100).tobytes())
    for g in (0.8, 0.9, 0.95, 0.99):
        h.update(powers(g, 3).tobytes() + travel_rewards(-10.0, g, 3).tobytes())
    return h.hexdigest()


SCRIPT = """
import json, sys
import numpy as np
import identity_panel as panel, test_identity_panel as t
try:
    from numpy._core._multiarray_umath import __cpu_features__ as feats
except ImportError:
    feats = {}
print(json.dumps({"x86_v3": feats.get("X86_V3"), "kernel": t._kernel_digest(),
                  "digests": {n: panel.compute(n)["digest"] for n in sys.argv[1:]}}))
"""


def test_same_bits_with_other_cpu_kernels():
    """Run with numpy's SIMD loops and glibc's FMA variants off, the same configs give the
    same bits as here (with the old pow/exp, the ε decay and the softmax levels did not)."""
    tests = Path(__file__).resolve().parent
    env = {**os.environ, **panel.OTHER_KERNELS,
           "PYTHONPATH": os.pathsep.join([str(tests), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", SCRIPT, *ACROSS_KERNELS], env=env, cwd=tests,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    there = json.loads(out.stdout.strip().splitlines()[-1])
    assert there["x86_v3"] in (False, None)  # numpy did turn its AVX2/FMA loops off (x86)
    assert there["kernel"] == _kernel_digest()
    assert there["digests"] == {n: compute(n)["digest"] for n in ACROSS_KERNELS}


def test_make_test_portable_turns_off_the_same_kernels():
    make = (Path(__file__).resolve().parents[1] / "Makefile").read_text()
    values = dict(re.findall(r"^PORTABLE_(NPY|GLIBC)\s*:=\s*(.+)$", make, re.M))
    assert values == {"NPY": panel.OTHER_KERNELS["NPY_DISABLE_CPU_FEATURES"],
                      "GLIBC": panel.OTHER_KERNELS["GLIBC_TUNABLES"]}
    assert "make test-portable" in (Path(__file__).resolve().parents[1] / ".ci" / "run").read_text()
