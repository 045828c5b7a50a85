"""Time-domain simulation of P designs over one road, and the plant's one-step update.

Two paths give the same response:

* :class:`Stepper` advances x[k+1] = Phi x[k] + Bq0 Q[k] + Bq1 Q[k+1] + Gd F[k]
  one step at a time for a population.  The plant node uses it (P = 1) and so
  does the evaluator whenever the loop is not linear time-invariant at the
  plant rate (controller slower than the plant, or a force limit).
* :func:`modal_response` handles the linear time-invariant case (passive, or
  LQR at the plant rate without saturation) in real modal coordinates:
  the closed-loop transition matrix is diagonalised, complex-conjugate pairs
  become real 2x2 rotation-scaling blocks, and each block is advanced many
  samples at a time by a vectorised scan (cumulative sum); outputs are then
  one batched matrix product per time block.  Same numbers as
  :class:`Stepper` to rounding (a test proves it).
* :func:`fused_modal_metrics` is the fast form of the same LTI case used by the
  evaluator: one compiled (numba) pass per design over the whole episode that
  also accumulates every metric of :class:`~susp_ros.core.metrics.EpisodeAccumulator`
  (same numbers to rounding); numba is optional (:data:`HAVE_FUSED`), the numpy
  path above is the reference.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from .discretize import DiscreteModel

__all__ = ["Controller", "Stepper", "HAVE_FUSED", "fused_modal_metrics", "modal_blocks", "modal_response",
           "stepper_response"]


@dataclass(frozen=True)
class Controller:
    """A control law held for ``every`` plant steps, clipped to +-limit.

    Either full-state feedback F = -K x (``K``), or any law ``law(x) -> F``
    (P, 16) -> (P, 4) (the semi-active dampers of :mod:`susp_ros.core.control`).

    Attributes
    ----------
    K : (P, 4, 16) gains (N per state unit); None for passive or a law.
    every : int
        Controller period in plant steps (plant rate / controller rate).
    limit : float or None
        Force limit per actuator (N), None = unlimited.
    law : callable or None
        Unclipped forces (P, 4) of states (P, 16); used instead of ``K``.
    """

    K: np.ndarray | None = None
    every: int = 1
    limit: float | None = None
    law: Callable[[np.ndarray], np.ndarray] | None = None

    @property
    def active(self) -> bool:
        return self.K is not None or self.law is not None

    def force(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forces (P, 4) for states x (P, 16) and whether each design saturated (P,)."""
        if self.law is not None:
            f = self.law(x)
        elif self.K is None:
            return np.zeros((x.shape[0], 4)), np.zeros(x.shape[0], dtype=bool)
        else:
            f = -np.einsum("pij,pj->pi", self.K, x)
        if self.limit is None:
            return f, np.zeros(x.shape[0], dtype=bool)
        sat = np.any(np.abs(f) > self.limit, axis=1)
        return np.clip(f, -self.limit, self.limit), sat


class Stepper:
    """One-step exact update of the discretised plant for P designs.

    Parameters
    ----------
    disc : DiscreteModel
        Discrete matrices (P designs).
    x0 : (P, 16) array, optional
        Initial state (default: rest).
    """

    def __init__(self, disc: DiscreteModel, x0: np.ndarray | None = None) -> None:
        self.disc = disc
        P, n, _ = disc.Phi.shape
        self.x = np.zeros((P, n)) if x0 is None else np.array(x0, dtype=float)
        # one matrix [Phi | Bq0 | Bq1 | Gd] so a step is one batched product
        self._M = np.concatenate([disc.Phi, disc.Bq0, disc.Bq1, disc.Gd], axis=2)
        self._u = np.zeros((P, self._M.shape[2], 1))

    def step(self, q_k: np.ndarray, q_k1: np.ndarray, f_k: np.ndarray) -> np.ndarray:
        """Advance one plant step.

        Parameters
        ----------
        q_k, q_k1 : (4,) or (P, 4) road elevations at t_k and t_k+1 (m).
        f_k : (P, 4) or (4,) actuator forces held over the step (N).

        Returns
        -------
        (P, 16) the new state x[k+1] (also stored in ``self.x``).
        """
        u = self._u
        n = self.x.shape[1]
        u[:, :n, 0] = self.x
        u[:, n:n + 4, 0] = q_k
        u[:, n + 4:n + 8, 0] = q_k1
        u[:, n + 8:n + 12, 0] = f_k
        self.x = np.matmul(self._M, u)[:, :, 0]
        return self.x


def stepper_response(disc: DiscreteModel, q: np.ndarray, ctrl: Controller,
                     block: int = 1000) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
    """Simulate with :class:`Stepper`, yielding time blocks.

    Parameters
    ----------
    disc : DiscreteModel
    q : (N+1, 4) road samples at t_k = k dt (m).
    ctrl : Controller
    block : int
        Samples per yielded block.

    Yields
    ------
    (k0, X, F) : start index, states (P, 16, nb) at samples k0..k0+nb-1 and
        the forces (P, 4, nb) that acted over the step ending at each sample
        (zero at k = 0): the value a sensor sampled at t_k sees before the
        controller updates (left limit).
    """
    n1 = q.shape[0]
    st = Stepper(disc)
    P = disc.Phi.shape[0]
    f = np.zeros((P, 4))
    for k0 in range(0, n1, block):
        nb = min(block, n1 - k0)
        X = np.empty((P, 16, nb))
        F = np.empty((P, 4, nb))
        for j in range(nb):
            k = k0 + j
            X[:, :, j] = st.x
            F[:, :, j] = f
            if k + 1 < n1:
                if ctrl.active and k % ctrl.every == 0:
                    f, _ = ctrl.force(st.x)
                st.step(q[k], q[k + 1], f)
        yield k0, X, F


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
        for a, b in zip(real[0::2], real[1::2]):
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
        for g, (pw, ip) in zip(groups, powers):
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


# ---------------------------------------------------------------------------
# fused per-design kernel (numba): modal recursion + outputs + episode metrics
# ---------------------------------------------------------------------------
import importlib.util as _importlib_util
import types as _types

#: True when the fused kernel is available (numba installed); numba itself is imported
#: on first use only, so importing this module (the plant node does) stays cheap
HAVE_FUSED = _importlib_util.find_spec("numba") is not None
_prange = range  # numba.prange once the kernel is built
_KERNELS: dict[bool, Callable[..., None]] = {}


#: samples per time block inside the fused kernel (its buffers stay in L1/L2)
_FUSED_BLOCK = 512


def _fused_kernel(t00, t01, t10, t11, BmT, QQb, Qb, CaugT, DfA, nf, slot, acc_cols, jerk_slots,
                  sos, fs, nt, n1, diverged, out_max, out_stats, out_fin, rate_cols, out_force):  # pragma: no cover - compiled
    """One design after another (``prange``): the whole episode, block by block, time-major.

    Per design p and time block (rows = samples): modal inputs
    ``W = [q[k], q[k+1]] @ BmT[p]`` (a gemm), the 2x2-block recurrence
    ``z[k+1] = D z[k] + w[k]`` sample by sample (modal coordinates ordered
    first components of every block, then second components), outputs
    ``Y = [z[k], q[k]] @ CaugT[p]`` (a gemm; the last ``nf`` columns are the
    forces -K x[k], shifted by one sample to the force acting over the step
    ending at k and fed through to the other columns with ``DfA``), then in
    one pass: max |y| per column, backward-difference jerk and the ISO 2631-1
    Wk filter (scipy's sosfilt recurrence, direct form II transposed, exactly 4
    sections) of the two acceleration columns, their sums of squares and
    fourth powers, peaks, and the running sum of squares over ``nt`` samples
    (a cumulative sum and a ring of its last ``nt`` values) for MTVV.
    out_stats[p] = [sum2 (2), sum4 (2), peak (2), max window sum (2)];
    out_fin[p] = every |y| < diverged and the state finite;
    out_force[p] (active, ``nf`` = 4) = per corner [sum F^2 (4), sum |F v| (4), max |F v| (4)]
    with v the extension rate in column ``rate_cols[c]``.
    """
    P, h = t00.shape
    n = 2 * h
    nblk, nb, _ = QQb.shape
    m = Qb.shape[2]
    r = CaugT.shape[2]
    width = n + m
    nprim = r - nf
    ca = acc_cols[0]
    cb = acc_cols[1]
    b00, b01, b02, a01, a02 = sos[0, 0], sos[0, 1], sos[0, 2], sos[0, 4], sos[0, 5]
    b10, b11, b12, a11, a12 = sos[1, 0], sos[1, 1], sos[1, 2], sos[1, 4], sos[1, 5]
    b20, b21, b22, a21, a22 = sos[2, 0], sos[2, 1], sos[2, 2], sos[2, 4], sos[2, 5]
    b30, b31, b32, a31, a32 = sos[3, 0], sos[3, 1], sos[3, 2], sos[3, 4], sos[3, 5]
    for p in _prange(P):
        Z = np.empty((nb, width))
        za = np.zeros(h)
        zb = np.zeros(h)
        fprev = np.zeros(max(nf, 1))
        fsum = np.zeros(max(nf, 1))
        psum = np.zeros(max(nf, 1))
        pmax = np.zeros(max(nf, 1))
        ring = np.zeros((2, nt))
        mx = np.zeros(r)
        # filter states (section, 2 values) of the two signals, and the running sums
        u00 = u01 = u10 = u11 = u20 = u21 = u30 = u31 = 0.0
        v00 = v01 = v10 = v11 = v20 = v21 = v30 = v31 = 0.0
        Sa = Sb = 0.0
        s2a = s2b = s4a = s4b = pka = pkb = wma = wmb = 0.0
        jma = jmb = 0.0
        lasta = lastb = 0.0
        pos = 0
        ok = True
        e00 = t00[p]
        e01 = t01[p]
        e10 = t10[p]
        e11 = t11[p]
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
                        fsum[ci] += f * f
                        pw = abs(f * Y[j, rate_cols[ci]])
                        psum[ci] += pw
                        if pw > pmax[ci]:
                            pmax[ci] = pw
            for j in range(ln):
                for i in range(r):
                    mx[i] = max(mx[i], abs(Y[j, i]))  # NaN is caught by the state check below
            for i in range(r):
                if not mx[i] < diverged:
                    ok = False
            if not ok:
                break
            if k0 == 0:
                lasta = Y[0, ca]
                lastb = Y[0, cb]
            for j in range(ln):
                xa = Y[j, ca]
                xb = Y[j, cb]
                d = abs(xa - lasta)
                if d > jma:
                    jma = d
                d = abs(xb - lastb)
                if d > jmb:
                    jmb = d
                lasta = xa
                lastb = xb
                # Wk: four second-order sections, scipy's sosfilt order of operations
                y = b00 * xa + u00
                u00 = b01 * xa - a01 * y + u01
                u01 = b02 * xa - a02 * y
                xa = y
                y = b00 * xb + v00
                v00 = b01 * xb - a01 * y + v01
                v01 = b02 * xb - a02 * y
                xb = y
                y = b10 * xa + u10
                u10 = b11 * xa - a11 * y + u11
                u11 = b12 * xa - a12 * y
                xa = y
                y = b10 * xb + v10
                v10 = b11 * xb - a11 * y + v11
                v11 = b12 * xb - a12 * y
                xb = y
                y = b20 * xa + u20
                u20 = b21 * xa - a21 * y + u21
                u21 = b22 * xa - a22 * y
                xa = y
                y = b20 * xb + v20
                v20 = b21 * xb - a21 * y + v21
                v21 = b22 * xb - a22 * y
                xb = y
                y = b30 * xa + u30
                u30 = b31 * xa - a31 * y + u31
                u31 = b32 * xa - a32 * y
                xa = y
                y = b30 * xb + v30
                v30 = b31 * xb - a31 * y + v31
                v31 = b32 * xb - a32 * y
                xb = y
                d = abs(xa)
                if d > pka:
                    pka = d
                d = abs(xb)
                if d > pkb:
                    pkb = d
                x2 = xa * xa
                s2a += x2
                s4a += x2 * x2
                Sa += x2
                x2 = xb * xb
                s2b += x2
                s4b += x2 * x2
                Sb += x2
                d = Sa - ring[0, pos]
                ring[0, pos] = Sa
                if d > wma:
                    wma = d
                d = Sb - ring[1, pos]
                ring[1, pos] = Sb
                if d > wmb:
                    wmb = d
                pos += 1
                if pos == nt:
                    pos = 0
        for i in range(r):
            out_max[p, slot[i]] = mx[i]
        out_max[p, jerk_slots[0]] = jma * fs
        out_max[p, jerk_slots[1]] = jmb * fs
        out_stats[p, 0] = s2a
        out_stats[p, 1] = s2b
        out_stats[p, 2] = s4a
        out_stats[p, 3] = s4b
        out_stats[p, 4] = pka
        out_stats[p, 5] = pkb
        out_stats[p, 6] = wma
        out_stats[p, 7] = wmb
        out_fin[p] = ok
        for ci in range(nf):
            out_force[p, ci] = fsum[ci]
            out_force[p, nf + ci] = psum[ci]
            out_force[p, 2 * nf + ci] = pmax[ci]


def _kernel(parallel: bool) -> Callable[..., None]:
    """The compiled fused kernel (numba, ``cache=True``), threaded over designs or not."""
    if parallel not in _KERNELS:
        global _prange
        import numba

        _prange = numba.prange
        if parallel:
            # a distinct function object (own qualname, so its own cache file) for the threaded build
            fn = _types.FunctionType(_fused_kernel.__code__, _fused_kernel.__globals__, "_fused_kernel_parallel")
            fn.__qualname__ = "_fused_kernel_parallel"
            _KERNELS[True] = numba.njit(cache=True, nogil=True, parallel=True)(fn)
        else:
            _KERNELS[False] = numba.njit(cache=True, nogil=True)(_fused_kernel)
    return _KERNELS[parallel]


def fused_modal_metrics(disc: DiscreteModel, q: np.ndarray, K: np.ndarray | None, C: np.ndarray,
                        Dq: np.ndarray, Df: np.ndarray, *, force_rows: Sequence[int], skip_rows: Sequence[int],
                        acc_rows: Sequence[int], jerk_rows: Sequence[int], sos: np.ndarray, fs: float,
                        nt: int, diverged: float, parallel: bool = True, rate_rows: Sequence[int] = (),
                        block: int = _FUSED_BLOCK) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                                            np.ndarray]:
    """Simulate the LTI closed loop and accumulate the episode metrics in one compiled pass.

    Same response as :func:`modal_response` (modal coordinates, per-sample
    recurrence) and the same statistics as
    :class:`~susp_ros.core.metrics.EpisodeAccumulator` (to rounding), without
    ever holding more than one time block of one design.  Every design is
    computed on its own, so its numbers do not depend on the population.

    Parameters
    ----------
    disc, q, K : as :func:`modal_response`
    C, Dq, Df : (P, r, 16), (P, r, 4), (P, r, 4) the output rows the metrics need
    force_rows : the r-indices of the rows that are the actuator forces F_1..F_4
    skip_rows : rows not computed here (jerk: from ``acc_rows``)
    acc_rows : the seat and body acceleration rows (weighted, jerk)
    jerk_rows : where their max |jerk| goes
    sos : Wk second-order sections;  fs : Hz;  nt : samples of the MTVV window
    diverged : |y| at or above which (or NaN) a design counts as diverged
    parallel : designs on all numba threads (else one thread)
    rate_rows : the rows of the suspension extension rates (actuator power); not computed
        in a passive episode (their max is left 0 there)

    Returns
    -------
    ok : (P,) modal form usable (else redo with the stepper)
    ymax : (P, r) max |y| per row (jerk rows: max |jerk|)
    stats : (P, 8) sum of squares (seat, body), sum of fourth powers, peak
        |weighted|, largest running window sum of squares
    finite : (P,) no output reached ``diverged`` or NaN
    force : (P, 12) per corner sum F^2, sum |F v|, max |F v| (zeros when passive)
    """
    Phi = disc.Phi if K is None else disc.Phi - disc.Gd @ K
    V, Vinv, D, ok = modal_blocks(Phi)
    P, n, _ = Phi.shape
    n1, m = q.shape
    r = C.shape[1]
    # modal coordinates reordered: first components of the 2x2 blocks, then second ones
    perm = np.r_[0:n:2, 1:n:2]
    V, Vinv = V[:, :, perm], Vinv[:, perm, :]
    BmT = np.ascontiguousarray(np.concatenate([Vinv @ disc.Bq0, Vinv @ disc.Bq1], axis=2).transpose(0, 2, 1))
    nblk = -(-n1 // block)
    qpad = np.zeros((nblk * block + 1, m))
    qpad[:n1] = q
    qpad[n1:] = q[-1]
    QQb = np.ascontiguousarray(np.hstack([qpad[:-1], qpad[1:]]).reshape(nblk, block, 2 * m))  # q[k], q[k+1]
    Qb = np.ascontiguousarray(qpad[:-1].reshape(nblk, block, m))
    active = K is not None
    frows = list(force_rows) if active else []
    skip = set(skip_rows) | (set() if active else set(force_rows) | set(rate_rows))
    prim = [i for i in range(r) if i not in skip and i not in frows]
    parts = [np.concatenate([C[:, prim] @ V, Dq[:, prim]], axis=2)]
    if active:
        parts.append(np.concatenate([-(K @ V), np.zeros((P, K.shape[1], m))], axis=2))
    CaugT = np.ascontiguousarray(np.concatenate(parts, axis=1).transpose(0, 2, 1))  # (P, n + m, r')
    DfA = np.ascontiguousarray(Df[:, prim] if active else np.zeros((P, len(prim), 1)))  # force c -> column c
    order = prim + frows
    slot = np.array(order, dtype=np.int64)
    acc_i = np.array([order.index(i) for i in acc_rows], dtype=np.int64)
    if active and len(rate_rows) != len(frows):
        raise ValueError("an active episode needs one extension-rate row per force row (actuator power)")
    rate_i = np.array([order.index(i) for i in rate_rows] if active else [0], dtype=np.int64)
    fstats = np.zeros((P, 12))
    t00, t01, t10, t11 = (np.ascontiguousarray(D[:, :, i, j]) for i in (0, 1) for j in (0, 1))
    sos = np.asarray(sos, dtype=float)
    if sos.shape[0] > 4:
        raise ValueError("the fused kernel takes at most 4 second-order sections")
    sos4 = np.zeros((4, 6))
    sos4[:, 0] = sos4[:, 3] = 1.0  # identity sections (exact: y = x, state stays 0)
    sos4[:sos.shape[0]] = sos
    ymax = np.zeros((P, r))
    stats = np.zeros((P, 8))
    fin = np.zeros(P, dtype=np.bool_)
    kern = _kernel(bool(parallel))
    kern(t00, t01, t10, t11, BmT, QQb, Qb, CaugT, DfA, len(frows), slot, acc_i,
         np.array(list(jerk_rows), dtype=np.int64), sos4, float(fs), int(nt), int(n1), float(diverged),
         ymax, stats, fin, rate_i, fstats)
    return ok, ymax, stats, fin, fstats
