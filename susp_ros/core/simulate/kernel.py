"""The fused per-design kernel, compiled with numba (imported by :mod:`.fused` on first use).

One pass per design over the whole episode: the modal recurrence of
:mod:`.modal`, the outputs, and every statistic of
:class:`~susp_ros.core.metrics.EpisodeAccumulator` (the reference: a test
compares the two, and the Wk sections and the MTVV window come from it).
Importing this module imports numba; nothing else in the package does.
"""
from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np

from ..iso2631.compiled import iso_step, sos_step
from ..jit import njit_variant

__all__ = ["kernel"]

_KERNELS: dict[bool, Callable[..., None]] = {}


def _episode(  # noqa: C901 - the compiled kernel: one loop nest per design, kept whole for numba (states in registers)
        Dm, BmT, QQb, Qb, CaugT, DfA, nf, slot, acc_cols, jerk_slots, sos, zf0, fs, nt, n1, diverged,
        rate_cols, out_max, out_stats, out_fin, out_force):  # pragma: no cover - compiled
    """One design after another (``prange``): the whole episode, block by block, time-major.

    Per design p and time block (rows = samples): modal inputs
    ``W = [q[k], q[k+1]] @ BmT[p]`` (a gemm), the 2x2-block recurrence
    ``z[k+1] = D z[k] + w[k]`` sample by sample (``Dm[p]`` = the blocks' entries
    00, 01, 10, 11; modal coordinates ordered first components of every block,
    then second components), outputs ``Y = [z[k], q[k]] @ CaugT[p]`` (a gemm;
    the last ``nf`` columns are the forces -K x[k], shifted by one sample to the
    force acting over the step ending at k and fed through to the other columns
    with ``DfA``), then in one pass: max |y| per column, and for each of the two
    acceleration columns the backward-difference jerk, the Wk filter
    (:func:`sos_step`, both signals together), the sums of squares and fourth powers, the peak, and
    the running sum of squares over ``nt`` samples (a cumulative sum and a ring
    of its last ``nt`` values) for MTVV.
    out_stats[p] = [sum2 (2), sum4 (2), peak (2), max window sum (2)];
    out_fin[p] = every |y| < diverged and the state finite;
    out_force[p] (active, ``nf`` = 4) = per corner [sum F^2 (4), sum |F v| (4), max |F v| (4)]
    with v the extension rate in column ``rate_cols[c]``.
    """
    P, _, h = Dm.shape
    n = 2 * h
    nblk, nb, _ = QQb.shape
    m = Qb.shape[2]
    r = CaugT.shape[2]
    width = n + m
    nprim = r - nf
    for p in numba.prange(P):
        Z = np.empty((nb, width))
        za = np.zeros(h)
        zb = np.zeros(h)
        fprev = np.zeros(max(nf, 1))
        fst = np.zeros((3, max(nf, 1)))  # per corner: sum F^2, sum |F v|, max |F v|
        ring = np.zeros((2, nt))
        mx = np.zeros(r)
        zf = zf0  # filter states of the two signals
        st = (0.0,) * 10  # per signal: sum2, sum4, peak, max window sum, cumulative sum
        jl = (0.0,) * 4  # per signal: max |a[k] - a[k-1]|, the last a
        pos = 0
        ok = True
        e00, e01, e10, e11 = Dm[p, 0], Dm[p, 1], Dm[p, 2], Dm[p, 3]
        Bp = BmT[p]
        Cp = CaugT[p]
        for blk in range(nblk):
            k0 = blk * nb
            ln = min(nb, n1 - k0)
            W = np.dot(QQb[blk], Bp)
            for j in range(ln):
                for i in range(h):
                    a = za[i]
                    c = zb[i]
                    Z[j, i] = a
                    Z[j, h + i] = c
                    za[i] = e00[i] * a + e01[i] * c + W[j, i]
                    zb[i] = e10[i] * a + e11[i] * c + W[j, h + i]
                for i in range(m):
                    Z[j, n + i] = Qb[blk, j, i]
            for i in range(h):
                if not (np.isfinite(za[i]) and np.isfinite(zb[i])):
                    ok = False
            Y = np.dot(Z, Cp)
            if nf > 0:
                for j in range(ln):
                    for ci in range(nf):
                        f = fprev[ci]
                        for i in range(nprim):
                            Y[j, i] += DfA[p, i, ci] * f
                    for ci in range(nf):
                        t = Y[j, nprim + ci]
                        f = fprev[ci]
                        Y[j, nprim + ci] = f
                        fprev[ci] = t
                        fst[0, ci] += f * f
                        pw = abs(f * Y[j, rate_cols[ci]])
                        fst[1, ci] += pw
                        fst[2, ci] = max(fst[2, ci], pw)
            for j in range(ln):
                for i in range(r):
                    mx[i] = max(mx[i], abs(Y[j, i]))  # NaN is caught by the state check below
            for i in range(r):
                if not mx[i] < diverged:
                    ok = False
            if not ok:
                break
            if k0 == 0:
                jl = (0.0, Y[0, acc_cols[0]], 0.0, Y[0, acc_cols[1]])  # j[0] = 0
            for j in range(ln):
                a = (Y[j, acc_cols[0]], Y[j, acc_cols[1]])
                w, zf = sos_step(sos, zf, a)
                jl, st = iso_step(a, w, jl, st, ring, pos)
                pos += 1
                if pos == nt:
                    pos = 0
        for i in range(r):
            out_max[p, slot[i]] = mx[i]
        for s in range(2):
            out_max[p, jerk_slots[s]] = jl[2 * s] * fs
            for k in range(4):
                out_stats[p, 2 * k + s] = st[5 * s + k]
        out_fin[p] = ok
        for k in range(3):
            for ci in range(nf):
                out_force[p, k * nf + ci] = fst[k, ci]


def kernel(parallel: bool) -> Callable[..., None]:
    """The compiled kernel (``cache=True``), threaded over designs or not."""
    if parallel not in _KERNELS:
        _KERNELS[parallel] = njit_variant(_episode, "_episode_parallel" if parallel else "_episode_serial", parallel)
    return _KERNELS[parallel]
