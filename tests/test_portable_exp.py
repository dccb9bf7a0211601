"""The softmax's exp and the schedule's powers: IEEE-exact operations only, so the same bits on
every CPU (docs/model.md §10); accurate; the same bits whatever the array's size or layout."""
from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numpy as np
import pytest

from apfcli.agent import portable_exp as p_equals
from apfcli.agent import shell
from apfcli.agent.epsilon import epsilon_series, inverse_powers
from apfcli.world.tables import powers, travel_rewards

TINY = 2.2250738585072014e-308  # the smallest normal double


def _points(rng, n):
    return np.concatenate([-rng.random(n) * 746, -rng.random(n // 4) * 1e-3,
                           -rng.random(n // 4) * 8, rng.random(n // 4) * 709.7,
                           -np.logspace(-300, 2.85, n // 4), np.linspace(-746, 710, n // 4)])


def _mexp(v):
    try:
        return math.exp(v)
    except OverflowError:
        return math.inf


def test_within_one_ulp_of_math_exp():
    """Measured: at most 1 ulp from glibc's math.exp over the normal range (0.2% of points differ
    at all), and within one subnormal step below it."""
    x = _points(np.random.default_rng(0), 100_000)
    with np.errstate(over="ignore"):
        got = p_equals.exp(x)
    want = np.array([_mexp(v) for v in x.tolist()])
    normal = np.isfinite(want) & (want >= TINY)
    ulps = np.abs(got[normal] - want[normal]) / np.spacing(want[normal])
    assert ulps.max() <= 1.0
    assert np.all(np.abs(got[~normal & np.isfinite(want)] - want[~normal & np.isfinite(want)])
                  <= 5e-324)
    assert np.array_equal(np.isinf(got), np.isinf(want))


def test_within_0_51_ulp_of_the_exact_value():
    """Against exp computed in 40-digit decimal arithmetic (measured: 0.509 ulp at most; a
    correctly rounded exp is within 0.5)."""
    rng = np.random.default_rng(1)
    x = np.concatenate([-rng.random(600) * 708, rng.random(200) * 709, -rng.random(200) * 0.01])
    got = p_equals.exp(x)
    with localcontext() as ctx:
        ctx.prec = 40
        err = [abs((Decimal(float(g)) - Decimal(float(v)).exp()) / Decimal(float(np.spacing(g))))
               for g, v in zip(got, x)]
    assert float(max(err)) < 0.51


def test_special_values():
    x = np.array([0.0, -0.0, -np.inf, np.inf, np.nan, -1e-320, -746.0, -1e4, 1e4, 710.0, 1.0])
    with np.errstate(over="ignore"):
        got = p_equals.exp(x)
    assert got[:2].tolist() == [1.0, 1.0] and got[2] == 0.0 and got[3] == np.inf
    assert np.isnan(got[4]) and got[5] == 1.0 and got[6] == 0.0 and got[7] == 0.0
    assert got[8] == np.inf and got[9] == np.inf and got[10] == math.e  # e itself, rounded
    assert p_equals.exp(np.array([-745.1]))[0] == 5e-324  # the smallest subnormal, as math.exp
    listed = p_equals.exp_list(x.tolist())
    assert np.array_equal(np.array(listed), got, equal_nan=True)


def test_table_is_two_to_the_j_over_n():
    with localcontext() as ctx:
        ctx.prec = 50
        for j in (1, 77, 256, 511):
            exact = (Decimal(j) / p_equals.N * Decimal(2).ln()).exp()
            assert p_equals.T_HI[j] == float(exact)
            assert abs(Decimal(p_equals.T_HI[j]) + Decimal(p_equals.T_LO[j]) - exact) < Decimal(2) ** -105


@pytest.mark.parametrize("small,halves", [(32, 2048), (0, 10**9), (0, 0), (10**9, 0)])
def test_same_bits_alone_in_a_batch_transposed_and_by_every_code_path(monkeypatch, small,
                                                                       halves):
    """Python list, ldexp, two-product scaling: one value gives one result however computed."""
    rng = np.random.default_rng(2)
    z = -rng.random((400, 9)) * rng.choice([1e-3, 1.0, 30.0, 700.0], (400, 1))
    z[::7, 2] = -np.inf
    z[::5, 0] = 0.0
    ref = np.array(p_equals.exp_list(z.ravel().tolist())).reshape(z.shape)
    monkeypatch.setattr(p_equals, "SMALL", small)
    monkeypatch.setattr(p_equals, "HALVES", halves)
    assert p_equals.exp(z).tobytes() == ref.tobytes()
    assert p_equals.exp(np.asfortranarray(z.T)).tobytes() == np.ascontiguousarray(ref.T).tobytes()
    for i in (0, 7, 399):
        assert p_equals.exp(z[i:i + 1]).tobytes() == ref[i:i + 1].tobytes()
    e = z.T.copy()
    assert p_equals.exp(e, out=e) is e and e.tobytes() == np.ascontiguousarray(ref.T).tobytes()


def test_softmax_paths_use_it():
    """The batched, the wide and the one-agent sampler all build the cdf from this exp."""
    rng = np.random.default_rng(3)
    v = rng.normal(0, 20, (64, 9))
    c = shell.softmax_cdf(v)
    assert c.tobytes() == np.cumsum(p_equals.exp(v - v.max(1, keepdims=True)), axis=1).tobytes()
    u1 = rng.random(64)
    assert np.array_equal(shell._sample_softmax_wide(v, u1), shell._sample_cdf(c, u1))


def test_powers_are_sequential_products():
    g = powers(0.99, 3)
    assert g.tolist() == [1.0, 0.99, 0.99 * 0.99, 0.99 * 0.99 * 0.99]
    assert travel_rewards(-10.0, 0.9, 3).tolist() == [-10.0, -10.0, -10.0 + -10.0 * 0.9,
                                                       (-10.0 + -10.0 * 0.9) + -10.0 * (0.9 * 0.9)]
    b = inverse_powers(1.0015, 4).tolist()
    assert b == [1.0, 1 / 1.0015, 1 / 1.0015 / 1.0015, 1 / 1.0015 / 1.0015 / 1.0015,
                 1 / 1.0015 / 1.0015 / 1.0015 / 1.0015]
    assert np.allclose(inverse_powers(1.0015, 2500), 1.0015 ** -np.arange(2501.0), rtol=1e-12)


def test_epsilon_restart_restarts_the_same_series():
    eps = {"kind": "restart", "a": 0.6, "b": 1.05, "c": 0.01, "residual": 0.05}
    e = epsilon_series(eps, 200, 10**9)
    decay = 0.6 * inverse_powers(1.05, 200)[1:] + 0.01
    n0 = int(np.flatnonzero(decay - 0.01 <= 0.05)[0]) + 1
    assert e[:n0].tobytes() == decay[:n0].tobytes()
    assert e[n0:].tobytes() == decay[:200 - n0].tobytes()


def test_results_do_not_share_the_kept_temporaries():
    rng = np.random.default_rng(4)
    big, small = -rng.random((9, 300)) * 40, -rng.random((50, 9)) * 40
    a = p_equals.exp(big)
    a_bits = a.tobytes()
    b = p_equals.exp(small)
    c = p_equals.exp(big.T)
    assert a.tobytes() == a_bits and not np.shares_memory(a, b) and not np.shares_memory(a, c)
    assert b.tobytes() == np.array(p_equals.exp_list(small.ravel().tolist())).reshape(50, 9).tobytes()
    assert c.tobytes() == np.ascontiguousarray(a.T).tobytes()


def test_the_one_pass_cumulative_sum_is_exp_list_then_accumulate():
    from itertools import accumulate

    rng = np.random.default_rng(6)
    rows = [rng.normal(0, s, 9).tolist() for s in (1e-3, 1.0, 30.0, 400.0) for _ in range(200)]
    rows += [[0.0, -800.0, 5.0, np.nan, -np.inf, 709.9, 1e4, -1e-320, 3.0]]
    for v in rows:
        m = max(x for x in v if x == x)
        want = list(accumulate(p_equals.exp_list([x - m for x in v])))
        got = p_equals.exp_cumsum_list(v, m)
        assert np.array(got).tobytes() == np.array(want).tobytes()
    with np.errstate(over="ignore"):
        v = rows[-1]
        assert np.array(p_equals.exp_cumsum_list(v, 0.0)).tobytes() == \
            np.cumsum(p_equals.exp(np.array(v))).tobytes()
