"""The fast form of the LTI episode: simulation and metrics in one compiled pass per design.

:func:`fused_modal_metrics` is what the evaluator runs for an LTI loop: the
same response as :func:`~.modal.modal_response` and the same statistics as
:class:`~susp_ros.core.metrics.EpisodeAccumulator` (to rounding; tests compare
them), from the compiled kernel of :mod:`.kernel`.  numba is optional
(:data:`HAVE_FUSED`) and imported on first use only, so importing the package
(the plant node does) stays cheap; the numpy path is the reference.
"""
from __future__ import annotations

import importlib.util
from collections.abc import Sequence

import numpy as np

from ..discretize import DiscreteModel
from .modal import modal_blocks

__all__ = ["HAVE_FUSED", "fused_modal_metrics"]

#: True when the fused kernel is available (numba installed)
HAVE_FUSED = importlib.util.find_spec("numba") is not None

#: samples per time block inside the fused kernel (its buffers stay in L1/L2)
_FUSED_BLOCK = 512


def fused_modal_metrics(disc: DiscreteModel, q: np.ndarray, K: np.ndarray | None, C: np.ndarray,
                        Dq: np.ndarray, Df: np.ndarray, *, force_rows: Sequence[int], skip_rows: Sequence[int],
                        acc_rows: Sequence[int], jerk_rows: Sequence[int], sos: np.ndarray, fs: float,
                        nt: int, diverged: float, parallel: bool = True, rate_rows: Sequence[int] = (),
                        block: int = _FUSED_BLOCK) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                                            np.ndarray]:
    """Simulate the LTI closed loop and accumulate the episode metrics in one compiled pass.

    Same response as :func:`~.modal.modal_response` (modal coordinates, per-sample
    recurrence) and the same statistics as
    :class:`~susp_ros.core.metrics.EpisodeAccumulator` (to rounding), without
    ever holding more than one time block of one design.  Every design is
    computed on its own, so its numbers do not depend on the population.

    Parameters
    ----------
    disc, q, K : as :func:`~.modal.modal_response`
    C, Dq, Df : (P, r, 16), (P, r, 4), (P, r, 4) the output rows the metrics need
    force_rows : the r-indices of the rows that are the actuator forces F_1..F_4
    skip_rows : rows not computed here (jerk: from ``acc_rows``)
    acc_rows : the seat and body acceleration rows (weighted, jerk)
    jerk_rows : where their max |jerk| goes
    sos : (n, 6) second-order sections of the Wk weighting;  fs : Hz;  nt : samples of the
        MTVV window;  diverged : |y| at or above which (or NaN) a design counts as diverged.
        The evaluator passes the reference's: ``EpisodeAccumulator.filter_sos`` and ``.window``
        (:mod:`~susp_ros.core.iso2631`) and :data:`~susp_ros.core.metrics.DIVERGED`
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
    if K is not None:  # active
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
    Dm = np.ascontiguousarray(D.reshape(P, n // 2, 4).transpose(0, 2, 1))  # (P, 4, h): entries 00, 01, 10, 11
    sos = np.ascontiguousarray(sos, dtype=float)
    ymax = np.zeros((P, r))
    stats = np.zeros((P, 8))
    fin = np.zeros(P, dtype=np.bool_)
    from .kernel import kernel

    kernel(bool(parallel))(Dm, BmT, QQb, Qb, CaugT, DfA, len(frows), slot, acc_i,
                           np.array(list(jerk_rows), dtype=np.int64), tuple(sos.ravel().tolist()),
                           (0.0,) * (4 * sos.shape[0]), float(fs), int(nt), int(n1),
                           float(diverged), rate_i, ymax, stats, fin, fstats)
    return ok, ymax, stats, fin, fstats
