"""A panel of configs whose per-seed results must never change by accident.

Recorded once (tests/data/identity_panel.json) and compared exactly by
tests/test_identity_panel.py: every level, both trainer paths (<= 8 agents: one agent at a
time; > 8: lock-step), random starts, the ε restart, the unusual settings. A change that is
meant to change the learning re-records it (`python tests/identity_panel.py --write`) and
says why in its commit message; any other change must leave it as it is.

Only the public API is used (`apfcli.train`), so the panel outlives any reorganisation.
"""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parent / "data" / "identity_panel.json"
EPISODES = 200

# name -> overrides (as apf takes them on the command line, group choices by name)
PANEL: dict[str, dict] = {
    "L1_k15_s1_fast": {"level": "1", "kappa": 15, "setup": "1", "seeds": 2},
    "L1_k0_s2_lockstep": {"level": "1", "kappa": 0, "setup": "2", "seeds": 12},
    "L2_s3_fast": {"level": "2", "q": 20, "setup": "3", "seeds": 2},
    "L2_full_prior_lockstep": {"level": "2", "q": 40, "seeds": 10, "potential.prior": "full"},
    "L3a_restart_fast": {"level": "3a", "tau": 5, "q": 40, "seeds": 2, "epsilon": "restart"},
    "L3b_restart_lockstep": {"level": "3b", "tau": 5, "q": 40, "seeds": 12, "epsilon": "restart",
                             "epsilon.b": 1.02},
    "L3c_fast": {"level": "3c", "tau": 5, "q": 40, "seeds": 2},
    "L3c_s3_lockstep": {"level": "3c", "tau": 5, "q": 40, "setup": "3", "seeds": 9},
    "L4_random_start_fast": {"level": "4", "seeds": 2, "start.random_episodes": 50},
    "L4_region_lockstep": {"level": "4", "seeds": 10, "start.random_episodes": 60,
                           "start.region": [1, 1, 6, 6]},
    "L3s_few": {"level": "3s", "tau": 5, "q": 40, "seeds": 2},
    "L3s_many": {"level": "3s", "tau": 5, "q": 40, "seeds": 10, "setup": "2"},
    "shield_few": {"level": "shield", "seeds": 2, "setup": "2"},
    "shield_many": {"level": "shield", "seeds": 10, "setup": "3"},
    "pbrs_few": {"level": "pbrs", "q": 40, "seeds": 2},
    "pbrs_many": {"level": "pbrs", "q": 40, "seeds": 10, "setup": "3"},
    "L3b_boost_lockstep": {"level": "3b", "tau": 5, "seeds": 10, "level.pnet_boost": 0.01},
    "L3b_wide_lockstep": {"level": "3b", "tau": 5, "q": 40, "seeds": 34},  # the wide sampler
    "L4_qinit_full": {"level": "4", "q": 40, "seeds": 3, "q_init": "potential",
                      "potential.prior": "full"},
    "L1_constant_eps_lockstep": {"level": "1", "kappa": 10, "seeds": 9, "epsilon": "constant"},
    "L1_stop_zero_outside": {"level": "1", "kappa": 5, "seeds": 3, "setup": "2",
                             "goal.condition": "stop", "potential.outside": "zero"},
    "L2_gamma_alpha_doubling": {"level": "2", "seeds": 3, "gamma": 0.8, "alpha": 0.3,
                                "potential": "doubling", "max_steps": 40, "eval_every": 25},
}


# other CPU kernels on the same machine (docs/model.md §10): numpy's AVX2/FMA and AVX-512 loops
# off, and glibc's FMA/AVX2 variants of its libm (old and new spellings; unknown ones are
# ignored). `make test-portable` runs the identity tests so; test_identity_panel.py runs a
# few configs so in a subprocess.
OTHER_KERNELS = {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4",
                 "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2_Usable,-FMA_Usable,-AVX2,-FMA,-AVX512F"}


def digest(run) -> str:
    """SHA-256 over every array a seed's training produces, in seed order."""
    h = hashlib.sha256()
    for r in run.results:
        for x in (r.records, r.q, r.d1, r.d_qstar, r.ptable):
            h.update(np.ascontiguousarray(x).tobytes())
        h.update(repr(r.trace).encode())
    return h.hexdigest()


def compute(name: str) -> dict:
    from apfcli import train

    run = train({**PANEL[name], "episodes": EPISODES, "plots": False, "progress": False})
    return {"digest": digest(run),
            "per_seed": {k: m["per_seed"] for k, m in sorted(run.metrics.items())}}


def main(argv: list[str]) -> int:
    if argv != ["--write"]:
        print("usage: python tests/identity_panel.py --write", file=sys.stderr)
        return 2
    out = {name: compute(name) for name in PANEL}
    DATA.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(f"wrote {DATA}: {len(out)} configs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
