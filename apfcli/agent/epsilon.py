"""The exploration schedule (docs/model.md §5): ε per episode, thesis Eq. 5.4 and its variants."""
from __future__ import annotations

import numpy as np


def inverse_powers(b: float, n: int) -> np.ndarray:
    """b^(-i) for i = 0..n as ((1/b)/b)/b…: one correctly rounded division per step, so the
    same bits on every CPU, where pow's are not (docs/model.md §5.3, §10.1)."""
    return np.divide.accumulate(np.r_[1.0, np.full(n, float(b))])


def epsilon_series(eps: dict, episodes: int, eval_every: int) -> np.ndarray:
    """ε per episode (Eq. 5.4: a·b^(-n) + c, n from 1), 0 on every eval_every-th episode."""
    kind = eps.get("kind", "decay")
    if kind == "constant":
        e = np.full(episodes, float(eps["value"]))
    else:
        a, b, c = float(eps["a"]), float(eps["b"]), float(eps.get("c", 0.0))
        decay = a * inverse_powers(b, episodes)[1:]  # a·b^(-n), n = 1..episodes
        e = decay + c
        if kind == "restart":  # Fig. 5.11: raise once on first reaching the residual
            low = np.flatnonzero(e - c <= float(eps.get("residual", 0.05)))
            if len(low):
                n0 = low[0] + 1
                e[n0:] = decay[:episodes - n0] + c  # episode n0 + i: a·b^(-i) + c
    e[(np.arange(1, episodes + 1) % eval_every) == 0] = 0.0
    return e
