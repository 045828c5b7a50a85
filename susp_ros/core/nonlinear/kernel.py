"""The compiled stepper of the nonlinear car (numba), imported by :mod:`.stepper` on first use.

Per design (``prange``) and plant step, with the law's force held (zero-order hold at the controller
rate, clipped to the force limit) and the road linear between samples::

    z_lin  = Phi z + Bq0 Q[a] + Bq1 Q[b] + Gd u              (the exact linear step, as core.simulate.stepper)
    N_a    = N(z, Q[a])                                      (the elements' corrections to the linear forces)
    z_pred = z_lin + (Bn0 + Bn1) N_a                         (corrections held over the step)
    z      = z_lin + Bn0 N_a + Bn1 N(z_pred, Q[b])           (corrections linear over the step)
           = z_pred + Bn1 (N(z_pred, Q[b]) - N_a)

an exponential integrator of second order (Cox & Matthews' ETD2RK; the linear part exact, the
corrections with the first-order-hold weights of :func:`susp_ros.core.discretize.discretize`), over
``ns`` substeps of each plant step.  With every element off, N is never evaluated and the step is
the linear stepper's.  Importing this module imports numba; nothing else in the package does.
"""
from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np

from ..iso2631.compiled import iso_step, sos_step, tuple_setitem
from ..jit import njit_variant

__all__ = ["kernel", "accumulator", "contact_block", "element_forces"]

_KERNELS: dict[bool, Callable[..., None]] = {}
_ACCUMULATORS: dict[bool, Callable[..., None]] = {}


@numba.njit(cache=True, nogil=True, inline="always")
def _curve(x, brk, sl, ic, nseg, i):  # pragma: no cover - compiled
    """Piecewise linear curve of corner i: segment j = number of interior breakpoints <= x; ``sl[i, j] x + ic[i, j]``.

    The curves' arrays are indexed whole (no row views: a view per call costs a reference count).
    """
    j = 0
    while j < nseg - 1 and x >= brk[i, j]:
        j += 1
    return sl[i, j] * x + ic[i, j]


@numba.njit(cache=True, nogil=True, inline="always")
def _contact(g, k, dt, gprev, stat, p, i):  # pragma: no cover - compiled
    """The contact statistics ``stat[p, i]`` (time airborne, lift-offs, largest gap, first lift-off) of wheel ``i``
    of design ``p`` after its gap ``g`` (m, positive: airborne) at sample ``k``, ``gprev[p, i]`` the gap at sample
    k - 1 (then set to ``g``): the time airborne with the gap linear between samples, the first lift-off time NaN
    until one.  The arrays are indexed whole (no row views, as :func:`_curve`)."""
    if k > 0:
        g0 = gprev[p, i]
        if g > 0.0 and g0 > 0.0:
            stat[p, i, 0] += dt
        elif g > 0.0 or g0 > 0.0:
            gp, gn = (g, g0) if g > 0.0 else (g0, g)
            stat[p, i, 0] += dt * gp / (gp - gn)
        if g > 0.0 and g0 <= 0.0:
            stat[p, i, 1] += 1.0
            if np.isnan(stat[p, i, 3]):
                stat[p, i, 3] = (k - 1) * dt + dt * (-g0) / (g - g0)
    stat[p, i, 2] = max(stat[p, i, 2], g)
    gprev[p, i] = g


@numba.njit(cache=True, nogil=True, inline="always")
def _corrections(z, qa, qd, u, p, susp_on, tyre_on, rate_on, Cs, Cv, iw, ivw, wgap, kt, ct, dmp_b, dmp_s, dmp_i,
                 dmp_n, spr_b, spr_s, spr_i, spr_n, cscale, kscale, stops, tau, rlim, out):  # pragma: no cover
    """The corrections N (suspension forces 4, tyre forces 4, actuator rates 4; those on) into ``out``."""
    col = 0
    if susp_on:
        s0 = s1 = s2 = s3 = 0.0
        v0 = v1 = v2 = v3 = 0.0
        for j in range(16):  # the four corners' sums side by side (Cs, Cv transposed), each in the row's order
            zj = z[j]
            s0 += Cs[j, 0] * zj
            s1 += Cs[j, 1] * zj
            s2 += Cs[j, 2] * zj
            s3 += Cs[j, 3] * zj
            v0 += Cv[j, 0] * zj
            v1 += Cv[j, 1] * zj
            v2 += Cv[j, 2] * zj
            v3 += Cv[j, 3] * zj
        for i in range(4):
            s = s0 if i == 0 else (s1 if i == 1 else (s2 if i == 2 else s3))
            v = v0 if i == 0 else (v1 if i == 1 else (v2 if i == 2 else v3))
            f = 0.0
            if dmp_n[i] > 0:  # -c (h(v) - v)
                f -= cscale[p, i] * (_curve(v, dmp_b, dmp_s, dmp_i, dmp_n[i], i) - v)
            if spr_n[i] > 0:  # -k (g(s) - s)
                f -= kscale[p, i] * (_curve(s, spr_b, spr_s, spr_i, spr_n[i], i) - s)
            d = -s - stops[i, 0]  # bump: pushes the body up
            if d > 0.0:
                f += stops[i, 1] * d + stops[i, 2] * d * d * d
            d = s - stops[i, 3]  # rebound: pulls the body down
            if d > 0.0:
                f -= stops[i, 4] * d + stops[i, 5] * d * d * d
            out[col + i] = f
        col += 4
    if tyre_on:
        for i in range(4):
            d = z[iw[i]] - qa[i]
            t = kt * (wgap[p, i] - d) - ct * (z[ivw[i]] - qd[i])  # contact force of the linear tyre
            out[col + i] = -t if (d > wgap[p, i] or t < 0.0) else 0.0
        col += 4
    if rate_on:
        for i in range(4):
            fa = z[16 + i]
            r = (u[i] - fa) / tau
            out[col + i] = min(max(r, -rlim), rlim) - r


@numba.njit(cache=True, nogil=True)
def contact_block(G, k0, dt, gprev, stat):  # pragma: no cover - compiled
    """The contact statistics after the gaps ``G`` (P, 4, nb) (m) of samples ``k0 .. k0 + nb - 1``: the rule
    the stepper applies at every sample, for gaps computed elsewhere (the ``iso_metrics`` node's states);
    ``gprev`` (P, 4) and ``stat`` (P, 4, 4) carried from block to block as :func:`_block` carries them."""
    P, _, nb = G.shape
    for p in range(P):
        for j in range(nb):
            for i in range(4):
                _contact(G[p, i, j], k0 + j, dt, gprev, stat, p, i)


@numba.njit(cache=True, nogil=True)
def element_forces(z_all, Cs, Cv, dmp_b, dmp_s, dmp_i, dmp_n, spr_b, spr_s, spr_i, spr_n, cscale, kscale, stops,
                   out):  # pragma: no cover - compiled
    """The suspension elements' correction forces (P, 4) (N) at the states ``z_all`` (P, n): what the stepper
    reports as ``Fc`` at a sample (curves beyond their linear part, stops), for a car stepped one sample at a time.
    ``Cs``, ``Cv`` transposed (16, 4), as :func:`_block` takes them."""
    P = z_all.shape[0]
    dummy = np.zeros(4)
    iw = np.zeros(4, dtype=np.int64)
    wgap = np.zeros((P, 4))
    for p in range(P):
        _corrections(z_all[p], dummy, dummy, dummy, p, True, False, False, Cs, Cv, iw, iw, wgap, 0.0, 0.0,
                     dmp_b, dmp_s, dmp_i, dmp_n, spr_b, spr_s, spr_i, spr_n, cscale, kscale, stops, 1.0, 0.0,
                     out[p])


def _block(  # noqa: C901 - the compiled loop nest, kept whole for numba
        Phi, Bq0, Bq1, Gd, Bn1, BnS, susp_on, tyre_on, rate_on, Cs, Cv, iw, ivw, wgap, kt, ct,
        dmp_b, dmp_s, dmp_i, dmp_n, spr_b, spr_s, spr_i, spr_n, cscale, kscale, stops, tau, rlim, nfa,
        kind, K, semi, Vb, Vw, cmd, every, limit, q, qd, ns, dt, k0, nb, z_all, u_all, gprev, stat,
        X, F, Fc):  # pragma: no cover - compiled
    """Samples ``k0 .. k0 + nb - 1`` of every design; state carried in ``z_all``, ``u_all``, ``gprev``, ``stat``.

    Every matrix is given transposed, (P, inputs, n): ``Phi[p].T``, ``Bq0[p].T`` ... ``Bn1[p].T``,
    ``BnS[p].T`` (with ``BnS = Bn0 + Bn1``), and so are the travel and travel-rate rows ``Cs``, ``Cv`` (16, 4).

    Writes per sample k: the car's state ``X[p, :, j]``, the actuator force ``F[p, :, j]`` (delivered;
    for the ideal actuator the force held over the step ending at k, as the linear stepper reports it)
    and the suspension elements' correction forces ``Fc[p, :, j]`` (zero where linear).  ``stat[p, i]``
    per wheel: time airborne (s, the gap interpolated linearly between samples), lift-offs, largest
    gap (m), first lift-off time (s, NaN if none).
    """
    P, n, _ = Phi.shape
    n1 = q.shape[0]
    nn = Bn1.shape[1]
    nk = K.shape[2]
    h = 1.0 / ns
    for p in numba.prange(P):
        z = z_all[p].copy()
        u = u_all[p].copy()
        zl = np.empty(n)
        zp = np.empty(n)
        Na = np.zeros(max(nn, 1))
        Nb = np.zeros(max(nn, 1))
        qa = np.empty(4)
        qb = np.empty(4)
        Ph, B0, B1, Gp = Phi[p], Bq0[p], Bq1[p], Gd[p]
        N1, NS = Bn1[p], BnS[p]
        for j in range(nb):
            k = k0 + j
            for i in range(16):
                X[p, i, j] = z[i]
            for i in range(4):
                F[p, i, j] = z[16 + i] if nfa else u[i]
            # contact: the gap of each wheel at sample k
            for i in range(4):
                _contact(z[iw[i]] - q[k, i] - wgap[p, i], k, dt, gprev, stat, p, i)
            if k + 1 >= n1:
                if susp_on:
                    _corrections(z, q[k], qd[k - 1], u, p, susp_on, False, False, Cs, Cv, iw, ivw, wgap, kt, ct,
                                 dmp_b, dmp_s, dmp_i, dmp_n, spr_b, spr_s, spr_i, spr_n, cscale, kscale, stops,
                                 tau, rlim, Na)
                for i in range(4):
                    Fc[p, i, j] = Na[i] if susp_on else 0.0
                continue
            if kind > 0 and k % every == 0:
                for i in range(4):
                    f = 0.0
                    if kind == 1:  # the car's 16 states, and the delivered forces for a gain designed on the lag
                        for m in range(nk):
                            f -= K[p, i, m] * z[m]
                    elif kind == 3:  # commanded forces given per sample (a controller elsewhere)
                        f = cmd[p, k, i]
                    else:  # semi_skyhook (core.control.ControlLaw.force)
                        vb = 0.0
                        vw = 0.0
                        for m in range(16):
                            vb += Vb[i, m] * z[m]
                            vw += Vw[i, m] * z[m]
                        v = vb - vw
                        cmin, cmax = semi[p, 0], semi[p, 1]
                        c = (-semi[p, 2] * vb) / -v if v != 0.0 else cmin
                        c = min(max(c, cmin), cmax)
                        f = -(c - cmin) * v
                    u[i] = min(max(f, -limit), limit)
            for s in range(ns):
                for i in range(4):
                    dq = q[k + 1, i] - q[k, i]
                    qa[i] = q[k, i] if s == 0 else q[k, i] + dq * (s * h)
                    qb[i] = q[k + 1, i] if s == ns - 1 else q[k, i] + dq * ((s + 1) * h)
                if nn > 0:
                    _corrections(z, qa, qd[k], u, p, susp_on, tyre_on, rate_on, Cs, Cv, iw, ivw, wgap, kt, ct,
                                 dmp_b, dmp_s, dmp_i, dmp_n, spr_b, spr_s, spr_i, spr_n, cscale, kscale, stops,
                                 tau, rlim, Na)
                    if s == 0:
                        for i in range(4):
                            Fc[p, i, j] = Na[i] if susp_on else 0.0
                # the matrices come transposed (input-major), so each inner loop is an axpy over the states
                # (vectorised), every state summed in the order of a row-by-column product
                for i in range(n):
                    zl[i] = 0.0
                for m in range(n):
                    zm = z[m]
                    for i in range(n):
                        zl[i] += Ph[m, i] * zm
                for m in range(4):
                    a, b, c = qa[m], qb[m], u[m]
                    for i in range(n):
                        zl[i] += B0[m, i] * a + B1[m, i] * b + Gp[m, i] * c
                if nn == 0:
                    for i in range(n):
                        z[i] = zl[i]
                    continue
                for i in range(n):
                    zp[i] = zl[i]
                for m in range(nn):
                    a = Na[m]
                    for i in range(n):
                        zp[i] += NS[m, i] * a
                _corrections(zp, qb, qd[k], u, p, susp_on, tyre_on, rate_on, Cs, Cv, iw, ivw, wgap, kt, ct,
                             dmp_b, dmp_s, dmp_i, dmp_n, spr_b, spr_s, spr_i, spr_n, cscale, kscale, stops,
                             tau, rlim, Nb)
                for m in range(nn):
                    Nb[m] -= Na[m]
                for i in range(n):  # zl + N0 Na + N1 Nb = z_pred + N1 (Nb - Na), as N0 + N1 = NS
                    z[i] = zp[i]
                for m in range(nn):
                    a = Nb[m]
                    for i in range(n):
                        z[i] += N1[m, i] * a
            if nn == 0:
                for i in range(4):
                    Fc[p, i, j] = 0.0
        z_all[p] = z
        u_all[p] = u


def _accumulate(  # noqa: C901 - the compiled loop nest, kept whole for numba
        M, cols, ncol, X, q, F, Fc, k0, nb, fs, nt, acc_i, jerk_i, force_i, rate_i, sos, zf0, st0, jl0,
        zf, st, jl, ring, pos, ymax, fin, fst):  # pragma: no cover - compiled
    """Every statistic of :class:`~susp_ros.core.metrics.EpisodeAccumulator` for samples ``k0 .. k0 + nb - 1``.

    Per design (``prange``) and sample: the output rows ``y = M[p] w`` with ``w = [x (16), Q (4), F (4),
    Fc (4)]`` (the output equation with the elements' forces, :func:`.stepper.corrected_outputs`;
    the products over the columns ``cols[r, :ncol[r]]`` where some design's ``M`` is not zero), their max |y|,
    and for the seat and body accelerations (rows ``acc_i``) the jerk, the Wk filter and the ISO 2631-1
    sums (:mod:`susp_ros.core.iso2631.compiled`, as the fused linear kernel), and per corner sum F^2,
    sum |F v|, max |F v| (``force_i``, ``rate_i``).  The carried state: filter ``zf`` (P, 4 n_sections),
    sums ``st`` (P, 10), jerk ``jl`` (P, 4), MTVV ring ``ring`` (P, 2, nt) and ``pos`` (P,) (tuples
    ``zf0``, ``st0``, ``jl0`` give their sizes), ``ymax`` (P, r), ``fin`` (P,) and ``fst`` (P, 12).  A
    design whose outputs are not finite feeds zeros to its filter from then on (its result is discarded).
    """
    P = X.shape[0]
    r = M.shape[1]
    for p in numba.prange(P):
        Mp = M[p]
        y = np.empty(r)
        w = np.empty(28)
        z = zf0
        for i in range(len(zf0)):
            z = tuple_setitem(z, i, zf[p, i])
        sv = st0
        for i in range(len(st0)):
            sv = tuple_setitem(sv, i, st[p, i])
        jv = jl0
        for i in range(len(jl0)):
            jv = tuple_setitem(jv, i, jl[p, i])
        ok = fin[p]
        ps = pos[p]
        rg = ring[p]
        mx = ymax[p]
        fs_ = fst[p]
        for j in range(nb):
            for i in range(16):
                w[i] = X[p, i, j]
            for i in range(4):
                w[16 + i] = q[k0 + j, i]
                w[20 + i] = F[p, i, j]
                w[24 + i] = Fc[p, i, j]
            for i in range(r):
                t = 0.0
                for c in range(ncol[i]):
                    m = cols[i, c]
                    t += Mp[i, m] * w[m]
                y[i] = t
                a = abs(t)
                if not a < np.inf:
                    ok = False
                mx[i] = max(mx[i], a)
            for c in range(4):
                f = y[force_i[c]]
                pw = abs(f * y[rate_i[c]])
                fs_[c] += f * f
                fs_[4 + c] += pw
                fs_[8 + c] = max(fs_[8 + c], pw)
            av = (y[acc_i[0]], y[acc_i[1]]) if ok else (0.0, 0.0)
            if k0 + j == 0:
                jv = (0.0, av[0], 0.0, av[1])  # j[0] = 0
            wv, z = sos_step(sos, z, av)
            jv, sv = iso_step(av, wv, jv, sv, rg, ps)
            ps += 1
            if ps == nt:
                ps = 0
        for s in range(2):
            mx[jerk_i[s]] = max(mx[jerk_i[s]], jv[2 * s] * fs)
        for i in range(len(zf0)):
            zf[p, i] = z[i]
        for i in range(len(st0)):
            st[p, i] = sv[i]
        for i in range(len(jl0)):
            jl[p, i] = jv[i]
        fin[p] = ok
        pos[p] = ps


def accumulator(parallel: bool) -> Callable[..., None]:
    """The compiled metrics of a block (``cache=True``), threaded over designs or not."""
    if parallel not in _ACCUMULATORS:
        _ACCUMULATORS[parallel] = njit_variant(_accumulate, "_accumulate_parallel" if parallel else
                                               "_accumulate_serial", parallel)
    return _ACCUMULATORS[parallel]


def kernel(parallel: bool) -> Callable[..., None]:
    """The compiled block stepper (``cache=True``), threaded over designs or not."""
    if parallel not in _KERNELS:
        _KERNELS[parallel] = njit_variant(_block, "_block_parallel" if parallel else "_block_serial", parallel)
    return _KERNELS[parallel]
