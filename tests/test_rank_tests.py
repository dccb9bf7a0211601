"""The rank tests the thesis claims are decided by (apfcli/measure/stats.py), against values
counted by hand: exact Mann–Whitney, sign-flip and Spearman permutation p-values, Kendall's W,
and the spread of k-run means by resampling."""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from apfcli.measure.stats import kendall_w, mann_whitney, sign_flip, spearman_test, spread_of_cell_means


def test_mann_whitney_exact_against_hand_values():
    # complete separation of 4 vs 4: one split of C(8, 4) = 70 is as extreme
    assert mann_whitney([5, 6, 7, 8], [1, 2, 3, 4], "greater") == (16.0, 1 / 70)
    assert mann_whitney([5, 6, 7, 8], [1, 2, 3, 4], "less")[1] == 1.0
    assert mann_whitney([5, 6, 7, 8], [1, 2, 3, 4], "two-sided")[1] == pytest.approx(2 / 70)
    # ties count one half: U = 1 + 0.5 (x = 2 against y = 2) = 1.5 of 4 pairs
    assert mann_whitney([2, 3], [1, 2])[0] == 3.5
    assert mann_whitney([1, 1, 1], [1, 1, 1], "two-sided")[1] == 1.0
    # beyond EXACT_MAX (12 vs 12: C(24, 12) splits) the normal approximation, against the
    # exact tail counted by the recursion of U's distribution (no ties)
    @functools.cache
    def ways(n, m, u):
        if u < 0:
            return 0
        if n == 0 or m == 0:
            return int(u == 0)
        return ways(n - 1, m, u - m) + ways(n, m - 1, u)

    x, y = [v + 4.5 for v in range(12)], list(range(12))
    u, p = mann_whitney(x, y)
    exact = sum(ways(12, 12, k) for k in range(int(u), 145)) / math.comb(24, 12)
    assert p == pytest.approx(exact, rel=0.25)


def test_sign_flip_spearman_and_kendall_against_hand_values():
    assert sign_flip([1, 2, 3, 4, 5, 6, 7, 8]) == (4.5, 1 / 256)  # one sign pattern of 256
    assert sign_flip([1, -1, 1, -1], "two-sided")[1] == 1.0
    assert sign_flip([0.0] * 8, "greater")[1] == 1.0  # no difference at all: never significant
    rho, p = spearman_test([1, 2, 3, 4, 5], [2, 4, 6, 8, 10], "greater")
    assert rho == pytest.approx(1.0) and p == pytest.approx(1 / 120)  # one order of 5! = 120
    # within strata: the orders agree in each stratum, whatever the levels between them
    rho, p = spearman_test([1, 2, 3, 10, 20, 30], [30, 31, 32, 1, 2, 3], "greater", strata=[0] * 3 + [1] * 3)
    assert rho == pytest.approx(1.0) and p < 0.05
    assert math.isnan(spearman_test([1, 1, 2, 2], [1, 2, 3, 4], strata=[0, 0, 1, 1])[0])
    w, p = kendall_w([[1, 2, 3, 4]] * 5)
    assert w == pytest.approx(1.0) and p < 0.01
    w, p = kendall_w([[1, 2, 3, 4], [4, 3, 2, 1]] * 2)
    assert w == pytest.approx(0.0) and p > 0.5


def test_spread_of_cell_means_is_the_spread_of_k_run_means():
    assert np.all(spread_of_cell_means([[5.0] * 8] * 6, 4) == 0)
    rng = np.random.default_rng(3)
    vals = rng.normal(0, 10, 8)
    sd = spread_of_cell_means([vals] * 6, 4, reps=4000)
    # a 4-run mean drawn with replacement from 8 values has SD σ_pop / 2
    assert np.median(sd) == pytest.approx(vals.std() / 2, rel=0.2)
    rel = spread_of_cell_means([vals + 100] * 6, 4, reps=4000, relative=True)
    assert np.median(rel) == pytest.approx(vals.std() / 2 / 100, rel=0.25)
