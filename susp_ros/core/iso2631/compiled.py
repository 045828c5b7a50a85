"""The ISO 2631-1 sums of :class:`~.evaluation.RunningAssessment` one sample at a time, compiled with numba.

The Wk cascade (:func:`sos_step`) and the jerk and metric sums (:func:`iso_step`) that the compiled
episode kernels (``core.simulate``'s fused linear kernel, ``core.nonlinear``'s accumulator) run per
sample, and the cascade over a block (:func:`sos_block`, a compiled
:class:`~susp_ros.core.iso2631.WeightingFilter`'s); :mod:`.evaluation` stays the reference (tests compare
them).  Importing this module imports
numba; nothing in :mod:`susp_ros.core.iso2631` imports it.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numba
from numba.cpython.unsafe.tuple import tuple_setitem as _tuple_setitem

__all__ = ["sos_step", "sos_block", "iso_step", "tuple_setitem"]

#: numba's intrinsic (the same object, which the jitted code resolves): its stub's signature includes the
#: typing context, so mypy would reject the calls ``tuple_setitem(tup, idx, val)`` the kernel makes
tuple_setitem = cast(Callable[..., Any], _tuple_setitem)

@numba.njit(cache=True, nogil=True)
def sos_step(sos, z, x):  # pragma: no cover - compiled
    """One sample of each signal of ``x`` (a tuple) through the same cascade of second-order sections.

    ``sos`` is the (n, 6) array of sections flattened to a tuple, ``z`` the filter
    states as a tuple (2 per section: every section of signal 0, then of signal 1, ...);
    returns the outputs and the new states.  scipy's ``sosfilt`` recurrence and order of
    operations (direct form II transposed, ``a0`` = 1), so the numbers are those of
    :class:`~susp_ros.core.iso2631.WeightingFilter` bit for bit.

    Tuples, not arrays: their sizes are compile-time constants, so the loops unroll and
    the states stay in registers (as fast as the cascade written out by hand; states in
    an array cost 20-40 % of the kernel's time).
    """
    n = len(sos) // 6
    for k in range(n):
        b0, b1, b2, a1, a2 = sos[6 * k], sos[6 * k + 1], sos[6 * k + 2], sos[6 * k + 4], sos[6 * k + 5]
        for c in range(len(x)):
            i = 2 * (c * n + k)
            xc = x[c]
            y = b0 * xc + z[i]
            z = tuple_setitem(z, i, b1 * xc - a1 * y + z[i + 1])
            z = tuple_setitem(z, i + 1, b2 * xc - a2 * y)
            x = tuple_setitem(x, c, y)
    return x, z


@numba.njit(cache=True, nogil=True)
def sos_block(sos, z, x):  # pragma: no cover - compiled
    """Each row of ``x`` (C, n) through the cascade ``sos`` (S, 6), in place; ``z`` (S, C, 2) the states, updated.

    ``scipy.signal.sosfilt``'s recurrence and order of operations (direct form II transposed,
    ``a0`` = 1), so the numbers are scipy's bit for bit (a test compares them).
    """
    for c in range(x.shape[0]):
        for k in range(x.shape[1]):
            xc = x[c, k]
            for s in range(sos.shape[0]):
                y = sos[s, 0] * xc + z[s, c, 0]
                z[s, c, 0] = sos[s, 1] * xc - sos[s, 4] * y + z[s, c, 1]
                z[s, c, 1] = sos[s, 2] * xc - sos[s, 5] * y
                xc = y
            x[c, k] = xc


@numba.njit(cache=True, nogil=True)
def iso_step(a, w, jl, st, ring, pos):  # pragma: no cover - compiled
    """One sample of the jerk and ISO 2631-1 sums of each signal (tuples, as :func:`sos_step`).

    ``a`` the raw signals, ``w`` their Wk-weighted values; ``jl`` = (max |a[k] - a[k-1]|,
    the last a) per signal; ``st`` = (sum of squares, of fourth powers, peak, largest
    window sum, cumulative sum S) per signal of the weighted values, ``ring[c]`` the last
    ``nt`` values of S of signal c, the oldest at ``pos``.  Returns the new ``jl``, ``st``.
    """
    for c in range(len(a)):
        jl = tuple_setitem(jl, 2 * c, max(jl[2 * c], abs(a[c] - jl[2 * c + 1])))
        jl = tuple_setitem(jl, 2 * c + 1, a[c])
        x2 = w[c] * w[c]
        i = 5 * c
        S = st[i + 4] + x2
        st = tuple_setitem(st, i, st[i] + x2)
        st = tuple_setitem(st, i + 1, st[i + 1] + x2 * x2)
        st = tuple_setitem(st, i + 2, max(st[i + 2], abs(w[c])))
        st = tuple_setitem(st, i + 3, max(st[i + 3], S - ring[c, pos]))
        st = tuple_setitem(st, i + 4, S)
        ring[c, pos] = S
    return jl, st
