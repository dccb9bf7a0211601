"""The exploration schedule (docs/model.md §5): ε per episode, thesis Eq. 5.4 and its variants."""
from __future__ import annotations

import numpy as np


def epsilon_series(eps: dict, episodes: int, eval_every: int) -> np.ndarray:
    """ε per episode (Eq. 5.4: a·b^(-n) + c, n from 1), 0 on every eval_every-th episode."""
    n = np.arange(1, episodes + 1, dtype=float)
    kind = eps.get("kind", "decay")
    if kind == "constant":
        e = np.full(episodes, float(eps["value"]))
    else:
        a, b, c = float(eps["a"]), float(eps["b"]), float(eps.get("c", 0.0))
        e = a * b ** (-n) + c
        if kind == "restart":  # Fig. 5.11: raise once on first reaching the residual
            low = np.flatnonzero(e - c <= float(eps.get("residual", 0.05)))
            if len(low):
                n0 = low[0] + 1
                e[n0:] = a * b ** (-(n[n0:] - n0)) + c
    e[(np.arange(1, episodes + 1) % eval_every) == 0] = 0.0
    return e
