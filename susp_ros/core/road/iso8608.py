"""ISO 8608 random road roughness, synthesised by superposition of sinusoids.

The sinusoids' frequencies are jittered inside their sub-bands (to avoid a periodic profile),
so they lie on no uniform grid and the sum is a non-uniform discrete Fourier sum: numpy's FFT
cannot evaluate it exactly.  :func:`_sinusoid_sums` evaluates it exactly (to rounding) with a
block factorisation on uniform positions, directly elsewhere.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from ...errors import ConfigError
from ..rules import Rule
from .base import (
    AXLE,
    DEFAULT_A,
    DEFAULT_B,
    SPEED,
    TWO_PI,
    Road,
    as_time,
    choice,
    integer,
    normalise_floats,
    readonly,
    rule,
    set_field,
)

__all__ = ["ISO8608_CLASSES", "ISO8608_N0", "ISO8608Road"]

ISO8608_N0: float = 0.1
"""Reference spatial frequency of ISO 8608, n0 = 0.1 cycle/m."""

ISO8608_CLASSES: Mapping[str, float] = MappingProxyType({
    "A": 16e-6,
    "B": 64e-6,
    "C": 256e-6,
    "D": 1024e-6,
    "E": 4096e-6,
    "F": 16384e-6,
    "G": 65536e-6,
    "H": 262144e-6,
})
"""Geometric-mean displacement PSD Gd(n0) of each ISO 8608 class, m^3.

Values are per spatial frequency n in cycle/m at n0 = 0.1 cycle/m (one-sided
PSD, m^2 per cycle/m).  They are *not* the values per angular spatial
frequency at Omega0 = 1 rad/m (which are 16 times smaller for w = 2).
"""


_UNIFORM_MIN_POINTS = 64
_CHUNK_ELEMENTS = 1 << 20


def _uniform_step(x: np.ndarray) -> float | None:
    """Return the step if ``x`` is (to rounding) an arithmetic progression."""
    n = x.size
    if n < _UNIFORM_MIN_POINTS:
        return None
    dx = (x[-1] - x[0]) / (n - 1)
    if not math.isfinite(dx) or dx == 0.0:
        return None
    scale = max(1.0, float(np.max(np.abs(x))))
    dev = np.max(np.abs(x - (x[0] + dx * np.arange(n))))
    if not dev <= 1e-12 * scale:
        return None
    return float(dx)


def _sinusoid_sums(x: np.ndarray, n: np.ndarray, coef: np.ndarray,
                   use_imag: np.ndarray) -> np.ndarray:
    """Real parts of complex exponential sums.

    Computes, for every position ``x_j`` and column ``s``::

        F_js = Im(sum_k coef[k, s] exp(i 2 pi n_k x_j))   if use_imag[s]
        F_js = Re(sum_k coef[k, s] exp(i 2 pi n_k x_j))   otherwise

    exactly (to floating-point rounding).  Uniformly spaced ``x`` use a
    block factorisation ``x_j = x_0 + (B p + r) dx`` so that only
    ``O((N/B + B) K)`` complex exponentials are needed and the sum becomes a
    real matrix product; other ``x`` are evaluated directly in chunks.

    Parameters
    ----------
    x : (N,) float array, positions, m
    n : (K,) float array, spatial frequencies, cycle/m
    coef : (K, S) complex array
    use_imag : (S,) bool array

    Returns
    -------
    (N, S) float array
    """
    N = x.size
    K, S = coef.shape
    if N == 0:
        return np.empty((0, S))
    dx = _uniform_step(x)
    if dx is None:
        out = np.empty((N, S))
        chunk = max(1, _CHUNK_ELEMENTS // K)
        # Im(c e) = c_r sin + c_i cos ; Re(c e) = c_r cos - c_i sin
        ws = np.where(use_imag, coef.real, -coef.imag)   # weight of sin
        wc = np.where(use_imag, coef.imag, coef.real)    # weight of cos
        for i in range(0, N, chunk):
            th = np.multiply.outer(x[i:i + chunk], TWO_PI * n)
            out[i:i + chunk] = np.sin(th) @ ws + np.cos(th) @ wc
        return out

    B = max(1, int(math.ceil(math.sqrt(N))))
    n_blocks = -(-N // B)
    w = TWO_PI * n
    th_r = np.multiply.outer(dx * np.arange(B), w)
    right = np.concatenate([np.cos(th_r), np.sin(th_r)], axis=1).T   # (2K, B)
    # With P = Pc + i Ps = exp(i w X_p) and E = R_c + i R_s = exp(i w r dx):
    #   Im(c P E) = [Im(cP), Re(cP)] . [R_c; R_s],  Re(c P E) = [Re(cP), -Im(cP)] . [R_c; R_s]
    # and Re(cP) = c_r Pc - c_i Ps, Im(cP) = c_i Pc + c_r Ps, so every row of the
    # left factor is [Pc, Pc] * u_s + [Ps, Ps] * v_s with fixed vectors u_s, v_s.
    cr, ci = coef.real.T, coef.imag.T                                  # (S, K)
    u = np.where(use_imag[:, None], np.concatenate([ci, cr], axis=1),
                 np.concatenate([cr, -ci], axis=1))                    # (S, 2K)
    v = np.where(use_imag[:, None], np.concatenate([cr, -ci], axis=1),
                 np.concatenate([-ci, -cr], axis=1))                   # (S, 2K)
    p_chunk = max(1, _CHUNK_ELEMENTS // (S * K))
    full = np.empty((n_blocks * B, S))
    for p0 in range(0, n_blocks, p_chunk):
        p = np.arange(p0, min(n_blocks, p0 + p_chunk))
        th_p = np.multiply.outer(x[0] + (B * dx) * p, w)
        pc, ps = np.cos(th_p), np.sin(th_p)
        pc2 = np.concatenate([pc, pc], axis=1)[:, None, :]              # (np, 1, 2K)
        ps2 = np.concatenate([ps, ps], axis=1)[:, None, :]
        left = pc2 * u[None] + ps2 * v[None]                           # (np, S, 2K)
        blk = left.reshape(-1, 2 * K) @ right                          # (np*S, B)
        blk = blk.reshape(p.size, S, B).transpose(0, 2, 1)             # (np, B, S)
        full[p0 * B:(p0 + p.size) * B] = blk.reshape(-1, S)
    return full[:N]


@dataclass(frozen=True)
class ISO8608Road(Road):
    """Random road roughness following ISO 8608.

    Each track (left, right) is an independent realisation of the one-sided
    displacement PSD::

        Gd(n) = Gd(n0) * (n / n0) ** (-waviness),   n0 = 0.1 cycle/m

    with ``Gd(n0)`` the geometric mean of the class (:data:`ISO8608_CLASSES`,
    e.g. class C: 256e-6 m^3), generated by superposition of sinusoids::

        z(x) = sum_k A_k sin(2 pi n_k x + phi_k)

    The band ``[n_min, n_max]`` is divided into ``n_components`` sub-bands
    (logarithmic or linear spacing).  Each sub-band ``[e_k, e_k+1]`` holds one
    sinusoid whose power ``A_k**2 / 2`` equals the exact integral of ``Gd``
    over the sub-band, at a frequency ``n_k`` drawn uniformly inside it
    (this frequency jitter prevents periodicity), with a uniform random
    phase.  The mean square of the profile therefore equals
    ``integral of Gd over [n_min, n_max]`` exactly.  Left and right tracks
    draw their own frequencies and phases and are independent.

    Random numbers come from ``numpy.random.default_rng(seed)`` in this
    order: left jitter, left phases, right jitter, right phases (each
    ``n_components`` values).

    The front axle is at ``x = V t``; the rear wheel of each side follows
    its front wheel at ``x - (a + b)``, i.e. delayed by ``(a + b) / V``.
    The profile is defined for every ``x`` (so also for the rear wheels at
    ``t < (a+b)/V``); ``length`` only sets :attr:`duration_hint`.  With
    ``fade_in > 0`` the profile is multiplied by a half-cosine window rising
    from 0 at ``x = 0`` to 1 at ``x = fade_in`` (and is 0 for ``x < 0``), so
    the simulation can start from a flat road.  ``q`` and ``qdot`` are exact:
    ``qdot = V dz/dx`` analytically.

    Parameters
    ----------
    road_class : str
        ISO 8608 class "A" .. "H" (case-insensitive).
    speed : float
        Forward speed V, m/s.
    length : float
        Nominal road length, m (sets ``duration_hint = (length + a + b) / V``).
    seed : int or None
        Seed of ``numpy.random.default_rng``; ``None`` draws fresh entropy.
    n_min, n_max : float
        Spatial frequency band, cycle/m (default 0.011 .. 2.83, the range of
        ISO 8608 octave bands).
    n_components : int
        Number of sinusoids per track (default 1000, so 2000 in total).
    spacing : {"log", "linear"}
        Sub-band spacing; "linear" gives a constant ``dn = (n_max - n_min) /
        n_components``.
    waviness : float
        Exponent w of the PSD (ISO 8608: 2).
    fade_in : float
        Length of the fade-in window, m (0: none).
    a, b : float
        CG to front / rear axle distances, m.
    """

    road_class: str = "C"
    speed: float = 20.0
    length: float = 1000.0
    seed: int | None = 0
    n_min: float = 0.011
    n_max: float = 2.83
    n_components: int = 1000
    spacing: str = "log"
    waviness: float = 2.0
    fade_in: float = 0.0
    a: float = DEFAULT_A
    b: float = DEFAULT_B

    _n: np.ndarray = field(init=False, repr=False, compare=False)
    _amp: np.ndarray = field(init=False, repr=False, compare=False)
    _phase: np.ndarray = field(init=False, repr=False, compare=False)

    MAX_COMPONENTS: ClassVar[int] = 20000
    FLOAT_RULES: ClassVar[Mapping[str, Rule]] = {
        "speed": SPEED, "length": rule("m", positive=True), "n_min": rule("cycle/m", positive=True),
        "n_max": rule("cycle/m", positive=True), "waviness": rule(positive=True),
        "fade_in": rule("m", nonnegative=True), "a": AXLE, "b": AXLE}

    def __post_init__(self) -> None:
        cls = self.road_class.strip().upper() if isinstance(self.road_class, str) else None
        if cls not in ISO8608_CLASSES:
            raise ConfigError(
                f"ISO8608Road.road_class must be one of {', '.join(ISO8608_CLASSES)}, "
                f"got {self.road_class!r}"
            )
        set_field(self, "road_class", cls)
        normalise_floats(self)
        if not self.n_max > self.n_min:
            raise ConfigError(
                f"ISO8608Road.n_max must be > n_min = {self.n_min!r}, got {self.n_max!r}"
            )
        set_field(self, "n_components", integer("ISO8608Road", "n_components", self.n_components,
                                            minimum=1, maximum=self.MAX_COMPONENTS))
        choice("ISO8608Road", "spacing", self.spacing, ("log", "linear"))
        if self.seed is not None:
            set_field(self, "seed", integer("ISO8608Road", "seed", self.seed, minimum=0))

        K = self.n_components
        if self.spacing == "log":
            edges = np.geomspace(self.n_min, self.n_max, K + 1)
        else:
            edges = np.linspace(self.n_min, self.n_max, K + 1)
        edges[0], edges[-1] = self.n_min, self.n_max
        power = self._band_integral(edges[:-1], edges[1:])       # m^2 per band
        amp = np.sqrt(2.0 * power)
        rng = np.random.default_rng(self.seed)
        n_tracks, ph_tracks = [], []
        for _ in range(2):                                       # left, right
            u = rng.random(K)
            n_tracks.append(edges[:-1] + u * np.diff(edges))
            ph_tracks.append(rng.uniform(0.0, TWO_PI, K))
        set_field(self, "_n", readonly(np.stack(n_tracks)))
        set_field(self, "_amp", readonly(amp))
        set_field(self, "_phase", readonly(np.stack(ph_tracks)))

    # -- spectral description ---------------------------------------------
    @property
    def gd_n0(self) -> float:
        """Gd(n0) of the class, m^3 (per cycle/m at n0 = 0.1 cycle/m)."""
        return ISO8608_CLASSES[self.road_class]

    def psd(self, n: np.ndarray) -> np.ndarray:
        """Target one-sided displacement PSD Gd(n), m^3, at ``n`` (cycle/m)."""
        n = np.asarray(n, dtype=float)
        return self.gd_n0 * (n / ISO8608_N0) ** (-self.waviness)

    def _band_integral(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        w = self.waviness
        c = self.gd_n0 * ISO8608_N0 ** w
        if w == 1.0:
            return c * np.log(hi / lo)
        return c * (hi ** (1.0 - w) - lo ** (1.0 - w)) / (1.0 - w)

    @property
    def variance(self) -> float:
        """Mean square elevation of each track, m^2 (integral of Gd over the band)."""
        return float(self._band_integral(np.array(self.n_min), np.array(self.n_max)))

    @property
    def components(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(n, amplitude, phase)``: frequencies (2, K) cycle/m, amplitudes (K,) m,
        phases (2, K) rad; row 0 left track, row 1 right track (read-only)."""
        return self._n, self._amp, self._phase

    @property
    def duration_hint(self) -> float:
        return (self.length + self.a + self.b) / self.speed

    # -- evaluation ---------------------------------------------------------
    def _window(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        L = self.fade_in
        inside = (x >= 0.0) & (x <= L)
        ph = (math.pi / L) * np.where(inside, x, 0.0)
        w = np.where(x > L, 1.0, np.where(inside, 0.5 * (1.0 - np.cos(ph)), 0.0))
        dw = np.where(inside, 0.5 * (math.pi / L) * np.sin(ph), 0.0)
        return w, dw

    def _track_columns(self, x: np.ndarray, side: int, offsets: tuple[float, ...]
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Elevation and slope of track ``side`` at ``x - offset`` for each offset.

        Returns two arrays of shape (N, len(offsets)): z (m) and dz/dx (-).
        """
        n = self._n[side]
        c = self._amp * np.exp(1j * self._phase[side])
        cols = [c * np.exp(-1j * TWO_PI * n * off) for off in offsets]
        coef = np.stack(cols + [(TWO_PI * n) * cc for cc in cols], axis=1)
        m = len(offsets)
        use_imag = np.array([True] * m + [False] * m)
        F = _sinusoid_sums(x, n, coef, use_imag)
        z, dz = F[:, :m], F[:, m:]
        if self.fade_in > 0.0:
            xs = x[:, None] - np.asarray(offsets)[None, :]
            w, dw = self._window(xs)
            z, dz = w * z, w * dz + dw * z
        return z, dz

    def profile(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Track elevations and slopes at road positions ``x``.

        Parameters
        ----------
        x : array_like of float
            Positions along the road, m.

        Returns
        -------
        z : numpy.ndarray
            Elevation of (left, right) track, m, shape ``x.shape + (2,)``.
        dzdx : numpy.ndarray
            Analytic slope dz/dx (dimensionless), same shape.
        """
        xx = np.asarray(x, dtype=float)
        flat = xx.reshape(-1)
        zs, ds = [], []
        for side in (0, 1):
            z, dz = self._track_columns(flat, side, (0.0,))
            zs.append(z[:, 0])
            ds.append(dz[:, 0])
        return (np.stack(zs, axis=-1).reshape(xx.shape + (2,)),
                np.stack(ds, axis=-1).reshape(xx.shape + (2,)))

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tt = as_time(t)
        x = self.speed * tt.reshape(-1)
        wb = self.a + self.b
        q = np.empty((x.size, 4))
        qd = np.empty((x.size, 4))
        for side, (front, rear) in ((0, (0, 1)), (1, (2, 3))):
            z, dz = self._track_columns(x, side, (0.0, wb))
            q[:, front], q[:, rear] = z[:, 0], z[:, 1]
            qd[:, front], qd[:, rear] = self.speed * dz[:, 0], self.speed * dz[:, 1]
        return q.reshape(tt.shape + (4,)), qd.reshape(tt.shape + (4,))
