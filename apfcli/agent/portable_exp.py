"""exp(x) from IEEE-exact operations only: bits that do not depend on the CPU (docs/model.md §10.1).

numpy's own exp is SIMD-dispatched (an AVX-512 kernel where the CPU has one) and otherwise
calls the C library's, which glibc itself picks per CPU (an FMA variant or not): the last
bit of exp differs between machines, and so would every softmax sample that sits on it.
This exp uses only +, −, × (each correctly rounded, never fused), an integer split, a table
lookup and an exact scaling by 2^m, so it gives the same bits everywhere:

    k = round-half-even(x · N/ln2)           N = 512 (by adding and subtracting 1.5·2^52)
    r = (x − k·L_HI) − k·L_LO                L_HI + L_LO = ln2/N (Cody–Waite split)
    q = r·(1 + r·(1/2 + r·(1/6 + r·1/24)))   exp(r) − 1, |r| ≤ ln2/(2N)
    exp(x) = ldexp(T_HI[j] + (T_LO[j] + T_HI[j]·q), m)      k = m·N + j, 0 ≤ j < N

T_HI[j] + T_LO[j] is 2^(j/N) to about 106 bits, computed at import in integer arithmetic
(the same everywhere). x is first clamped to [−746, 710] (exp is 0 below, inf above); NaN
stays NaN, −inf gives 0. The error is below 0.51 ulp over the normal range
(tests/test_portable_exp.py measures it against math.exp and a 40-digit exp).

`exp` works on arrays (any shape, optionally in place), `exp_list` on a list of Python floats
with the same operations in the same order, so both give the same bits for the same value;
`exp_cumsum_list` is exp_list's running sum (the one-agent softmax).
"""
from __future__ import annotations

import threading
from itertools import accumulate
from math import isqrt, ldexp

import numpy as np

N_BITS = 9
N = 1 << N_BITS
LO, HI = -746.0, 710.0
INV_STEP = float.fromhex("0x1.71547652b82fep+9")  # N/ln2 (only picks k: any nearby value works)
L_HI = float.fromhex("0x1.62e42fee00000p-10")  # ln2/N to 32 bits: k·L_HI exact for |k| < 2^21
L_LO = float.fromhex("0x1.a39ef35793c76p-42")  # ln2/N − L_HI, rounded
INF = float("inf")
SHIFT = 1.5 * 2.0 ** 52  # x + SHIFT rounds x to an integer (ties to even) in its low bits
C2, C3, C4 = 0.5, 1.0 / 6.0, 1.0 / 24.0


def _table(frac_bits: int = 160) -> tuple[list, list]:
    """2^(j/N), j < N, as (hi, lo) doubles, in integer fixed-point arithmetic with 160
    fractional bits (far beyond the 2·53 kept): 2^(1/N) by N_BITS integer square roots of 2,
    then its powers by products; int / int division rounds correctly."""
    one = 1 << frac_bits
    step = 2 << frac_bits
    for _ in range(N_BITS):
        step = isqrt(step << frac_bits)
    hi, lo, t = [], [], one
    for _ in range(N):
        h = t / one
        num, den = h.as_integer_ratio()
        hi.append(h)
        lo.append((t * den - num * one) / (one * den))  # (t/one − h), rounded once
        t = (t * step) >> frac_bits
    return hi, lo


_HI_LIST, _LO_LIST = _table()
T_HI, T_LO = np.array(_HI_LIST), np.array(_LO_LIST)
_M_OFFSET = np.int64(np.array(SHIFT).view(np.int64) >> N_BITS)  # SHIFT's bits >> N_BITS


SMALL = 40  # up to this many elements, exp_list is the faster of the two (same bits)
HALVES = 2048  # from this many on, 2^m as two exact products beats np.ldexp (same bits)
SCRATCH_MAX = 1 << 18  # temporaries up to this many elements are kept between calls
_local = threading.local()


def _scratch(x: np.ndarray) -> tuple:
    """Three float and two int temporaries shaped like x, kept per thread between calls: fresh
    ones would be new pages every call (the allocator hands large freed blocks back), and a
    page fault costs more than the arithmetic."""
    n = x.size
    bufs = getattr(_local, "bufs", None)
    if bufs is None or len(bufs[0]) < n:
        bufs = (np.empty(n), np.empty(n), np.empty(n), np.empty(n, np.int64),
                np.empty(n, np.int64))
        if n <= SCRATCH_MAX:
            _local.bufs = bufs
    return tuple(b[:n].reshape(x.shape) for b in bufs)


def exp(x, out: np.ndarray | None = None) -> np.ndarray:
    """exp of every element of float array x (into `out` if given, which may be x)."""
    x = np.asarray(x, dtype=float)
    if x.size <= SMALL:
        y = np.array(exp_list(x.ravel().tolist()), dtype=float).reshape(x.shape)
        if out is None:
            return y
        out[...] = y
        return out
    f1, f2, f3, i1, i2 = _scratch(x)
    xc = np.maximum(x, LO, out=f1)
    np.minimum(xc, HI, out=xc)  # NaN stays NaN through both
    kd = np.multiply(xc, INV_STEP, out=f2)
    kd += SHIFT
    k = np.subtract(kd, SHIFT, out=f3)  # round-half-even(x·N/ln2), as a float
    bits = kd.view(np.int64)  # SHIFT + k: k in the low bits (NaN: some j, NaN result anyway)
    j = np.bitwise_and(bits, N - 1, out=i1)
    m = np.right_shift(bits, N_BITS, out=i2)
    m -= _M_OFFSET  # m = floor(k / N)
    r = np.multiply(k, L_HI, out=f2)
    np.subtract(xc, r, out=r)
    k *= L_LO
    r -= k
    q = np.multiply(r, C4, out=out if out is not None else np.empty_like(xc))
    q += C3
    q *= r
    q += C2
    q *= r
    q += 1.0
    q *= r
    th = T_HI.take(j, out=f3, mode="clip")  # j is in range: "clip" only skips a copy
    q *= th
    q += T_LO.take(j, out=f1, mode="clip")
    q += th
    if x.size < HALVES:
        return np.ldexp(q, m, out=q)
    # q·2^m rounded once, as ldexp: q·2^m1 is exact (m1 = floor(m/2) is a normal exponent),
    # then ·2^m2 (m2 = m − m1, normal too) rounds once, also into the subnormals
    m1 = np.right_shift(m, 1, out=i1)
    m -= m1
    m1 += 1023
    m1 <<= 52
    q *= m1.view(float)
    m += 1023
    m <<= 52
    q *= m.view(float)
    return q


def exp_list(xs, shift: float = 0.0, _inv=INV_STEP, _shift=SHIFT, _lh=L_HI, _ll=L_LO, _c2=C2,
             _c3=C3, _c4=C4, _th=_HI_LIST, _tl=_LO_LIST, _mask=N - 1, _nb=N_BITS,
             _ldexp=ldexp) -> list:
    """`exp` of each Python float of xs (minus `shift`: x − 0.0 is x, bit for bit), the same
    bits, without numpy (for one short row)."""
    out = []
    append = out.append
    for x in xs:
        x = x - shift
        if x == 0.0:  # what the operations below give for ±0, taken short (a softmax's max)
            append(1.0)
        elif x < LO:  # what they give for LO (clamped)
            append(0.0)
        elif x <= HI:
            k = (x * _inv + _shift) - _shift
            r = (x - k * _lh) - k * _ll
            i = int(k)
            j = i & _mask
            th = _th[j]
            try:
                append(_ldexp((r * (((r * _c4 + _c3) * r + _c2) * r + 1.0)) * th + _tl[j] + th,
                              i >> _nb))
            except OverflowError:  # np.ldexp gives inf
                append(INF)
        elif x == x:  # +inf, or above HI
            append(INF)
        else:  # NaN
            append(x)
    return out


def exp_cumsum_list(xs, shift: float) -> list:
    """The running sums of exp(x − shift) over xs, added in order (np.cumsum's): the
    one-agent softmax's cdf."""
    return list(accumulate(exp_list(xs, shift)))
