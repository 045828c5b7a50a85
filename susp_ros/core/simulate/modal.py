"""The linear time-invariant closed loop in real modal coordinates (numpy).

:func:`modal_response` handles the LTI case (passive, or a linear law at the
plant rate without saturation): the closed-loop transition matrix is
diagonalised (:func:`modal_blocks`), complex-conjugate pairs become real 2x2
rotation-scaling blocks, and each block is advanced many samples at a time by
a vectorised scan (cumulative sum); outputs are then one batched matrix
product per time block.  Same numbers as :class:`~.stepper.Stepper` to
rounding (a test proves it); the reference of the fused kernel
(:mod:`.fused`).
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..discretize import DiscreteModel

__all__ = ["modal_blocks", "modal_response"]


def modal_blocks(Phi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Real block-diagonal form of P transition matrices.

    Returns
    -------
    V : (P, n, n) real basis with Phi = V D V^-1
    Vinv : (P, n, n)
    D : (P, n/2, 2, 2) the 2x2 blocks of D (complex pairs as [[s, w], [-w, s]],
        real eigenvalues paired as diagonal blocks)
    order_ok : (P,) bool, False where the decomposition is unusable
        (defective or ill-conditioned), to be done with the stepper instead.
    """
    P, n, _ = Phi.shape
    lam, vec = np.linalg.eig(Phi)
    V = np.zeros((P, n, n))
    D = np.zeros((P, n // 2, 2, 2))
    ok = np.ones(P, dtype=bool)
    tol = 1e-12
    h = n // 2
    pos_im = lam.imag > tol
    # the usual case, every eigenvalue complex: one vectorised gather (same numbers as the loop)
    allc = (pos_im.sum(axis=1) == h) & ((lam.imag < -tol).sum(axis=1) == h)
    if allc.any():
        sel = np.where(allc)[0]
        ic = np.argsort(~pos_im[sel], axis=1, kind="stable")[:, :h]  # positive-imag, in index order
        lc = np.take_along_axis(lam[sel], ic, axis=1)
        vc = np.take_along_axis(vec[sel], ic[:, None, :], axis=2)
        V[sel, :, 0::2] = vc.real
        V[sel, :, 1::2] = vc.imag
        D[sel, :, 0, 0] = D[sel, :, 1, 1] = lc.real
        D[sel, :, 0, 1] = lc.imag
        D[sel, :, 1, 0] = -lc.imag
    for p in np.where(~allc)[0]:
        lp, vp = lam[p], vec[:, :][p]
        cplx = np.where(lp.imag > tol)[0]
        real = np.where(np.abs(lp.imag) <= tol)[0]
        neg = np.where(lp.imag < -tol)[0]
        if len(cplx) != len(neg) or len(real) % 2:
            ok[p] = False
            continue
        col = 0
        blk = 0
        for i in cplx:
            s, w = lp[i].real, lp[i].imag
            V[p, :, col] = vp[:, i].real
            V[p, :, col + 1] = vp[:, i].imag
            D[p, blk] = [[s, w], [-w, s]]
            col += 2
            blk += 1
        real = real[np.argsort(lp[real].real)]
        for a, b in zip(real[0::2], real[1::2], strict=True):
            V[p, :, col] = vp[:, a].real
            V[p, :, col + 1] = vp[:, b].real
            D[p, blk] = [[lp[a].real, 0.0], [0.0, lp[b].real]]
            col += 2
            blk += 1
    with np.errstate(all="ignore"):
        cond = np.linalg.cond(np.where(ok[:, None, None], V, np.eye(n)))
    ok &= np.isfinite(cond) & (cond < 1e8)
    Vinv = np.zeros_like(V)
    Vinv[ok] = np.linalg.inv(V[ok])
    return V, Vinv, D, ok


#: samples advanced per vectorised scan step of :func:`modal_response`
_SCAN = 64
#: largest growth of the back-propagated inputs D^-(j+1) w[j] allowed within one scan
#: step (its rounding error is about this times machine epsilon); designs with a faster
#: mode (|lambda|^-_SCAN above it) run the plain per-step recurrence instead
_SCAN_GAIN = 1e4
#: designs scanned together (keeps the scan's temporaries in cache)
_SCAN_GROUP = 16


def _block_powers(s00: np.ndarray, s01: np.ndarray, s10: np.ndarray, s11: np.ndarray,
                  L: int) -> tuple[np.ndarray, np.ndarray]:
    """Entries of D^i (i = 0..L), shape (4, L+1, P, h), and D^-(j+1) (j = 0..L-1), (4, L, P, h).

    D are the 2x2 blocks [[s00, s01], [s10, s11]]; entry order 00, 01, 10, 11.
    """
    P, h = s00.shape
    pw = np.zeros((4, L + 1, P, h))
    pw[0, 0] = 1.0
    pw[3, 0] = 1.0
    for i in range(L):
        a, b, c, d = pw[:, i]
        pw[0, i + 1] = s00 * a + s01 * c
        pw[1, i + 1] = s00 * b + s01 * d
        pw[2, i + 1] = s10 * a + s11 * c
        pw[3, i + 1] = s10 * b + s11 * d
    det = s00 * s11 - s01 * s10
    i00, i01, i10, i11 = s11 / det, -s01 / det, -s10 / det, s00 / det
    ip = np.empty((4, L, P, h))
    ip[:, 0] = (i00, i01, i10, i11)
    for j in range(L - 1):
        a, b, c, d = ip[:, j]
        ip[0, j + 1] = i00 * a + i01 * c
        ip[1, j + 1] = i00 * b + i01 * d
        ip[2, j + 1] = i10 * a + i11 * c
        ip[3, j + 1] = i10 * b + i11 * d
    return pw, ip


def modal_response(disc: DiscreteModel, q: np.ndarray, K: np.ndarray | None, C: np.ndarray,
                   Dq: np.ndarray, consume: Callable[[int, np.ndarray], None],
                   block: int = 512, Cprev: np.ndarray | None = None) -> np.ndarray:
    """Outputs ``y[k] = C x[k] + Cprev x[k-1] + Dq Q[k]`` of the LTI closed loop, in time blocks.

    The closed loop is x[k+1] = (Phi - Gd K) x[k] + Bq0 Q[k] + Bq1 Q[k+1].
    The force acting over the step ending at sample k is F[k-1] = -K x[k-1]
    (zero at k = 0), so callers pass ``Cprev = -Df K`` for its feed-through.

    In modal coordinates z (x = V z) every 2x2 block follows
    z[k+1] = D z[k] + w[k] with w[k] = V^-1 (Bq0 Q[k] + Bq1 Q[k+1]).  It is
    advanced ``_SCAN`` samples at a time without a per-sample Python loop:
    z[k0+i] = D^i (z[k0] + sum_{j<i} D^-(j+1) w[k0+j]) (a cumulative sum);
    designs with a very fast mode, for which D^-(j+1) would grow too much,
    use the per-sample recurrence.  The modal inputs of a block are one
    matrix product for the whole population, and the outputs one batched
    product ``[C V | Cprev V | Dq] @ [z[k]; z[k-1]; Q[k]]``.

    Parameters
    ----------
    disc : DiscreteModel
    q : (N+1, 4) road samples (m)
    K : (P, 4, 16) gains or None (passive)
    C : (P, r, 16) output matrix;  Dq : (P, r, 4) road feed-through
    consume : callable(k0, Y) receiving output blocks Y (P, r, nb)
    block : samples per block (a multiple of the scan step keeps a design's numbers
        independent of the population it is evaluated with, bit for bit)
    Cprev : (P, r, 16) or None, feed-through of the previous state

    Returns
    -------
    ok : (P,) bool, False for designs whose modal form was unusable (their
        outputs are zeros; the caller must redo them with the stepper).
    """
    Phi = disc.Phi if K is None else disc.Phi - disc.Gd @ K
    V, Vinv, D, ok = modal_blocks(Phi)
    P, n, _ = Phi.shape
    h = n // 2
    n1, m = q.shape
    # modal inputs of a block: [q[k], q[k+1]] (nb, 2m) @ (2m, P n) -> (nb, P, n)
    Bm = np.concatenate([Vinv @ disc.Bq0, Vinv @ disc.Bq1], axis=2)  # (P, n, 2m)
    Bflat = np.ascontiguousarray(Bm.reshape(P * n, 2 * m).T)
    qq = np.hstack([q, np.vstack([q[1:], q[-1:]])])  # q[k], q[k+1] (the last one unused)
    parts = [C @ V] + ([] if Cprev is None else [Cprev @ V]) + [Dq]
    Caug = np.ascontiguousarray(np.concatenate(parts, axis=2))  # (P, r, n [+ n] + m)
    width = Caug.shape[2]
    s00, s01, s10, s11 = (np.ascontiguousarray(D[:, :, i, j]) for i in (0, 1) for j in (0, 1))
    # smallest eigenvalue modulus per design: complex blocks |s + i w|, real pairs min(|l1|, |l2|)
    modulus = np.where(s01 != 0.0, np.hypot(s00, s01), np.minimum(np.abs(s00), np.abs(s11)))
    L = _SCAN
    scan = modulus.min(axis=1) > _SCAN_GAIN ** (-1.0 / L)
    idx = np.where(scan)[0]
    groups = [idx[i:i + _SCAN_GROUP] for i in range(0, len(idx), _SCAN_GROUP)]
    powers = [_block_powers(s00[g], s01[g], s10[g], s11[g], L) for g in groups]
    slow = np.where(~scan)[0]
    za = np.zeros((P, h))
    zb = np.zeros((P, h))
    zlast = np.zeros((P, n))  # z[k0 - 1]
    for k0 in range(0, n1, block):
        nb = min(block, n1 - k0)
        W = (qq[k0:k0 + nb] @ Bflat).reshape(nb, P, n)
        X = np.empty((P, width, nb))  # [z[k]; z[k-1]; q[k]] per design
        for g, (pw, ip) in zip(groups, powers, strict=True):
            Wa, Wb = W[:, g, 0::2], W[:, g, 1::2]
            Za = np.empty((nb, len(g), h))
            Zb = np.empty((nb, len(g), h))
            ta = np.empty((L + 1, len(g), h))
            tb = np.empty((L + 1, len(g), h))
            a0, b0 = za[g], zb[g]
            for j0 in range(0, nb, L):
                ln = min(L, nb - j0)
                wa, wb = Wa[j0:j0 + ln], Wb[j0:j0 + ln]
                ua, ub = ta[:ln + 1], tb[:ln + 1]
                ua[0] = a0
                ub[0] = b0
                np.multiply(ip[0, :ln], wa, out=ua[1:])
                ua[1:] += ip[1, :ln] * wb
                np.multiply(ip[2, :ln], wa, out=ub[1:])
                ub[1:] += ip[3, :ln] * wb
                np.cumsum(ua, axis=0, out=ua)
                np.cumsum(ub, axis=0, out=ub)
                ra = pw[0, :ln + 1] * ua
                ra += pw[1, :ln + 1] * ub
                rb = pw[2, :ln + 1] * ua
                rb += pw[3, :ln + 1] * ub
                Za[j0:j0 + ln] = ra[:ln]
                Zb[j0:j0 + ln] = rb[:ln]
                a0, b0 = ra[ln], rb[ln]
            za[g], zb[g] = a0, b0
            X[g, 0:n:2, :] = Za.transpose(1, 2, 0)
            X[g, 1:n:2, :] = Zb.transpose(1, 2, 0)
        if len(slow):
            Wa, Wb = W[:, slow, 0::2], W[:, slow, 1::2]
            Xs = np.empty((len(slow), n, nb))
            Za, Zb = Xs[:, 0::2, :], Xs[:, 1::2, :]
            t00, t01, t10, t11 = s00[slow], s01[slow], s10[slow], s11[slow]
            a, b = za[slow], zb[slow]
            for j in range(nb):
                Za[:, :, j] = a
                Zb[:, :, j] = b
                na = t00 * a
                na += t01 * b
                na += Wa[j]
                nbv = t10 * a
                nbv += t11 * b
                nbv += Wb[j]
                a, b = na, nbv
            za[slow], zb[slow] = a, b
            X[slow, :n, :] = Xs
        if Cprev is not None:
            X[:, n:2 * n, 0] = zlast
            X[:, n:2 * n, 1:] = X[:, :n, :-1]
            zlast = X[:, :n, -1].copy()
        X[:, width - m:, :] = q[k0:k0 + nb].T
        consume(k0, np.matmul(Caug, X))
    return ok
