"""What the tests compare a softmax level's choice with: its probabilities, from the same
cumulative sum the shell's sampler uses (apfcli/agent/shell.py: softmax_cdf)."""
from __future__ import annotations

import numpy as np

from apfcli.agent.shell import softmax_cdf


def softmax_probs(logits: np.ndarray) -> np.ndarray:
    """Softmax probabilities of each row (via the sampler's cumulative sum)."""
    c = softmax_cdf(logits)
    return np.diff(c, axis=1, prepend=0.0) / c[:, -1:]
