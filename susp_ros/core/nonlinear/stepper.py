"""The nonlinear car's episode for P designs at once, through the compiled stepper of :mod:`.kernel`.

:class:`NonlinearCar` takes the matrices of the linear model (:func:`susp_ros.core.model.build_model`,
the same model every other path uses) and the options (:class:`~.options.CarOptions`), and adds what
the elements need: the correction inputs (suspension forces enter through the actuator matrix G, tyre
forces on the wheels, actuator rates on the actuator's states) and their discretisation, the static
wheel loads (:func:`~susp_ros.core.metrics.static_wheel_loads`) and the curves per corner.
:func:`nonlinear_response` runs an episode and hands blocks of states and forces to a callback;
:func:`nonlinear_metrics` accumulates every episode metric of them in compiled form (the statistics of
:class:`~susp_ros.core.metrics.EpisodeAccumulator`, the reference) and returns the accumulator with the
per-wheel contact statistics.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...errors import ParameterError
from ..control import ControlLaw
from ..discretize import discretize
from ..metrics import NEEDED_OUTPUTS, EpisodeAccumulator, static_wheel_loads
from ..model import OUT, FullCarModel, output_matrices, outputs
from ..params import DESIGN_NAMES
from .options import CarOptions, Curve

__all__ = ["NonlinearCar", "Contact", "CarStepper", "ContactTracker", "nonlinear_response", "nonlinear_metrics",
           "corrected_outputs"]

#: per wheel statistics of :class:`Contact`, in this order
CONTACT_KEYS = ("time_airborne", "liftoffs", "gap_max", "first_liftoff_t")


@dataclass(frozen=True)
class Contact:
    """Per design and wheel (P, 4), corner order FL, RL, FR, RR.

    ``time_airborne`` (s, the gap interpolated linearly between samples), ``liftoffs`` (count of
    contact -> air transitions), ``gap_max`` (m, largest gap between tyre and road, 0 if it never
    left), ``first_liftoff_t`` (s, NaN if never).  Computed from the gap ``Z_i - Q_i - W_i / kt``
    whether lift-off is modelled or not: with ``tyre_liftoff`` off they say when the linear tyre
    pulled the wheel down (the linear model's validity).
    """

    time_airborne: np.ndarray
    liftoffs: np.ndarray
    gap_max: np.ndarray
    first_liftoff_t: np.ndarray

    @staticmethod
    def new_stat(P: int) -> tuple[np.ndarray, np.ndarray]:
        """The stepper's carried contact state of P designs: the previous gaps (P, 4) and the statistics (P, 4, 4)."""
        stat = np.zeros((P, 4, 4))
        stat[:, :, 3] = np.nan
        return np.zeros((P, 4)), stat

    @classmethod
    def from_stat(cls, stat: np.ndarray) -> Contact:
        """The statistics the stepper accumulated (``stat`` (P, 4, 4), in the order of :data:`CONTACT_KEYS`)."""
        out = stat.copy()
        out[:, :, 2] = np.maximum(out[:, :, 2], 0.0)
        return cls(*(out[:, :, i].copy() for i in range(4)))


def _pack(curves: tuple[Curve | None, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Curves of the four corners as arrays: interior breakpoints, slopes, intercepts, segment counts (0: linear)."""
    nseg = max([len(c.slope) for c in curves if c is not None] + [1])
    brk = np.zeros((4, max(nseg - 1, 1)))
    sl = np.zeros((4, nseg))
    ic = np.zeros((4, nseg))
    cnt = np.zeros(4, dtype=np.int64)
    for i, c in enumerate(curves):
        if c is None:
            continue
        m = len(c.slope)
        cnt[i] = m
        brk[i, :m - 1] = c.x[1:-1]
        sl[i, :m] = c.slope
        ic[i, :m] = c.intercept
    return brk, sl, ic, cnt


class NonlinearCar:
    """The discretised nonlinear car of P designs at plant step ``dt`` (``substeps`` integration steps each).

    Parameters
    ----------
    model : the linear model of the designs the plant simulates (``ControlLaw.plant_designs`` applied)
    options : the elements
    dt : plant step (s)
    substeps : integration steps per plant step (>= 1); 1 at 1 kHz is within 0.1 % of an
        event-located reference on the tests' roads (tests/core/test_nonlinear.py)
    """

    def __init__(self, model: FullCarModel, options: CarOptions, dt: float, substeps: int = 1) -> None:
        if int(substeps) != substeps or substeps < 1:
            raise ParameterError(f"substeps must be an integer >= 1, got {substeps!r}")
        self.model, self.options, self.dt, self.substeps = model, options, float(dt), int(substeps)
        o = options
        P = model.size
        v = model.vehicle
        tau = o.actuator_tau
        self.nfa = 4 if tau > 0.0 else 0
        n = 16 + self.nfa
        A = np.zeros((P, n, n))
        A[:, :16, :16] = model.A
        B = np.zeros((n, 4))
        B[:16] = model.B
        Bd = np.zeros((n, 4))
        Bd[:16] = model.Bd
        Gu = np.zeros((n, 4))
        if self.nfa:  # F' = (u - F) / tau, F drives the car through G
            A[:, :16, 16:] = model.G
            A[:, 16:, 16:] = -np.eye(4) / tau
            Gu[16:] = np.eye(4) / tau
        else:
            Gu[:16] = model.G
        self.susp_on = o.has_stops or o.has_curves
        self.tyre_on = o.tyre_liftoff
        self.rate_on = o.actuator_rate_limit > 0.0
        cols = []
        if self.susp_on:  # a suspension force acts as the actuator does
            cols.append(np.vstack([model.G, np.zeros((self.nfa, 4))]))
        if self.tyre_on:  # a force on wheel i: e_Zi through M^-1 (Bq = kt e_Zi, so Bq / kt = e_Zi)
            g = np.zeros((n, 4))
            g[1:16:2] = (model.Bq / v.kt) / np.diag(model.M)[:, None]
            cols.append(g)
        if self.rate_on:
            g = np.zeros((n, 4))
            g[16:] = np.eye(4)
            cols.append(g)
        h = self.dt / self.substeps
        d = discretize(A, B, Gu, h, Bd=Bd)
        self.Phi, self.Bq0, self.Bq1, self.Gd = d.Phi, d.Bq0, d.Bq1, d.Gd
        if cols:
            Gn = np.hstack(cols)
            dn = discretize(A, Gn, np.zeros((n, 1)), h)
            self.Bn0, self.Bn1 = dn.Bq0, dn.Bq1
        else:
            self.Bn0 = self.Bn1 = np.zeros((P, n, 0))
        self.BnS = np.ascontiguousarray(self.Bn0 + self.Bn1)
        Cx, _, _ = output_matrices(model)
        self.Cs = np.ascontiguousarray(Cx[0, [OUT[f"travel_{i}"] for i in range(1, 5)]])
        self.Cv = np.ascontiguousarray(Cx[0, [OUT[f"travel_rate_{i}"] for i in range(1, 5)]])
        self.iw = np.array([np.argmax(Cx[0, OUT[f"wheel_disp_{i}"]]) for i in range(1, 5)], dtype=np.int64)
        self.ivw = np.array([np.argmax(Cx[0, OUT[f"wheel_vel_{i}"]]) for i in range(1, 5)], dtype=np.int64)
        self.wgap = np.ascontiguousarray(static_wheel_loads(model) / v.kt)  # static tyre compression (m)
        x = model.designs
        ax = [0, 1, 0, 1]
        self.cscale = np.ascontiguousarray(x[:, [DESIGN_NAMES.index(("cf", "cr")[a]) for a in ax]])
        self.kscale = np.ascontiguousarray(x[:, [DESIGN_NAMES.index(("kf", "kr")[a]) for a in ax]])
        self.damper = _pack(o.curves("damper"))
        self.spring = _pack(o.curves("spring"))
        self.stops = np.ascontiguousarray(o.stops())
        self.tau = tau if tau > 0.0 else 1.0
        self.rlim = o.actuator_rate_limit if self.rate_on else np.inf

    @property
    def size(self) -> int:
        return int(self.Phi.shape[0])


def _control(law: ControlLaw | np.ndarray | None, P: int) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(kind, K, semi-active parameters, Vb, Vw): kind 0 passive, 1 F = -K x, 2 semi_skyhook."""
    K = np.zeros((P, 4, 16))
    semi = np.zeros((P, 3))
    Vb = Vw = np.zeros((4, 16))
    if law is None:
        return 0, K, semi, Vb, Vw
    if isinstance(law, np.ndarray):
        return 1, np.ascontiguousarray(np.broadcast_to(law, (P, 4, law.shape[-1])), dtype=float), semi, Vb, Vw
    if law.K is not None:
        return 1, np.ascontiguousarray(law.K, dtype=float), semi, Vb, Vw
    if law.name != "semi_skyhook":
        raise ParameterError(f"law {law.name!r} has no gain and is not semi_skyhook")
    semi = np.ascontiguousarray(np.stack([law.params["c_min"], law.params["c_max"], law.params["c_sky"]], axis=1))
    return 2, K, semi, np.ascontiguousarray(law.Vb), np.ascontiguousarray(law.Vw)


def nonlinear_response(car: NonlinearCar, q: np.ndarray, on_block: Callable[[int, np.ndarray, np.ndarray, np.ndarray],
                                                                            None],
                       law: ControlLaw | np.ndarray | None = None, *, every: int = 1, limit: float | None = None,
                       block: int = 1000, parallel: bool = True, command: np.ndarray | None = None,
                       x0: np.ndarray | None = None) -> Contact:
    """Run one episode on road samples ``q`` (N+1, 4) (m) at the car's plant step.

    ``law``: None (passive), gains K (P, 4, 16) (``F = -K x``; (P, 4, 20) ``u = -K [x; F]`` with the
    delivered forces, a gain designed on the lag, :func:`susp_ros.core.lqr.lqr_gain`) or a :class:`ControlLaw` (a linear
    law's gain, or ``semi_skyhook`` computed in the kernel); held for ``every`` plant steps and
    clipped to +-``limit`` (N, None: none) as :class:`susp_ros.core.simulate.Controller` does.
    ``command`` (N+1, 4) or (P, N+1, 4) instead of a law: the commanded forces (N) taken at the
    controller's samples (a controller outside, as the plant node's command topic gives them).
    ``x0`` (16,) or (P, 16): the car's initial state (default rest; the actuator starts at 0 N).
    ``on_block(k0, X, F, Fc)`` gets the states (P, 16, nb), the actuator forces (P, 4, nb) and the
    suspension elements' correction forces (P, 4, nb) of samples k0 .. k0 + nb - 1 (arrays reused).
    Returns the per-wheel :class:`Contact`.
    """
    from .kernel import kernel

    q = np.ascontiguousarray(q, dtype=float)
    n1 = q.shape[0]
    if n1 < 2 or q.shape[1] != 4:
        raise ParameterError(f"road samples must be (N+1, 4) with N >= 1, got {q.shape}")
    P = car.size
    kind, K, semi, Vb, Vw = _control(law, P)
    if K.shape[2] not in (16, car.Phi.shape[1]):
        raise ParameterError(f"a gain on {K.shape[2]} states needs the actuator's lag (vehicle.actuator_bandwidth_hz "
                             "> 0): the stepper carries the delivered forces only then")
    cmd = np.zeros((1, 1, 4))
    if command is not None:
        if law is not None:
            raise ParameterError("give a law or commanded forces, not both")
        kind = 3
        cmd = np.ascontiguousarray(np.broadcast_to(np.asarray(command, dtype=float), (P, n1, 4)))
    n = car.Phi.shape[1]
    qd = np.ascontiguousarray(np.diff(q, axis=0) / car.dt)
    z = np.zeros((P, n))
    if x0 is not None:
        z[:, :16] = x0
    u = np.zeros((P, 4))
    gprev, stat = Contact.new_stat(P)
    b = max(1, min(int(block), n1))
    X = np.empty((P, 16, b))
    F = np.empty((P, 4, b))
    Fc = np.empty((P, 4, b))
    run = kernel(bool(parallel))
    lim = np.inf if limit is None else float(limit)
    o = car
    T = _transposed(car)
    CsT, CvT = _rows_transposed(car)
    for k0 in range(0, n1, b):
        nb = min(b, n1 - k0)
        run(*T, o.susp_on, o.tyre_on, o.rate_on, CsT, CvT, o.iw,
            o.ivw, o.wgap, float(o.model.vehicle.kt), float(o.model.vehicle.ct), *o.damper, *o.spring, o.cscale,
            o.kscale, o.stops, float(o.tau), float(o.rlim), o.nfa, kind, K, semi, Vb, Vw, cmd, int(every), lim, q, qd,
            o.substeps, o.dt, k0, nb, z, u, gprev, stat, X, F, Fc)
        on_block(k0, X[:, :, :nb], F[:, :, :nb], Fc[:, :, :nb])
    return Contact.from_stat(stat)


def _transposed(car: NonlinearCar) -> list[np.ndarray]:
    """The car's step matrices as the kernel takes them, (P, inputs, n)."""
    return [np.ascontiguousarray(a.transpose(0, 2, 1)) for a in (car.Phi, car.Bq0, car.Bq1, car.Gd, car.Bn1, car.BnS)]


def _rows_transposed(car: NonlinearCar) -> tuple[np.ndarray, np.ndarray]:
    """The car's travel and travel-rate rows ``Cs``, ``Cv`` as the kernel takes them, (16, 4)."""
    return np.ascontiguousarray(car.Cs.T), np.ascontiguousarray(car.Cv.T)


class CarStepper:
    """The nonlinear car stepped one plant step at a time with commanded forces: the plant node's lockstep.

    The same compiled kernel as :func:`nonlinear_response` (a controller outside: commanded forces, held by
    the caller), called for one sample at a time: :meth:`step` integrates sample k to k + 1 from the road
    samples ``q_k``, ``q_k1`` (m) with the commanded forces ``f_k`` (N) over the step, through the actuator's
    lag and rate limit when they are on.  After it :attr:`x` is the car's state at k + 1, :attr:`force` the
    actuator's delivered force there (what :func:`nonlinear_response` reports at that sample) and
    :meth:`element_forces` the suspension elements' correction forces there (its ``Fc``).  Episodes of
    at most ``n_steps`` steps from rest.
    """

    def __init__(self, car: NonlinearCar, n_steps: int) -> None:
        from .kernel import kernel

        self.car = car
        P, n = car.size, car.Phi.shape[1]
        n1 = int(n_steps) + 1
        self.k = 0
        self.q = np.zeros((max(n1, 2), 4))
        self.qd = np.zeros((max(n1 - 1, 1), 4))
        self.cmd = np.zeros((P, max(n1, 2), 4))
        self.z = np.zeros((P, n))
        self.u = np.zeros((P, 4))
        self.gprev, self.stat = Contact.new_stat(P)
        self._X = np.empty((P, 16, 1))
        self._F = np.empty((P, 4, 1))
        self._Fc = np.empty((P, 4, 1))
        self._fc = np.zeros((P, 4))
        self._fc_k = -1  # the sample whose element forces _fc holds
        self._T = _transposed(car)
        self._CsT, self._CvT = _rows_transposed(car)
        self._K = np.zeros((P, 4, 16))
        self._semi = np.zeros((P, 3))
        self._V = np.zeros((4, 16))
        self._run = kernel(False)

    @property
    def x(self) -> np.ndarray:
        """(P, 16) the car's state at the current sample."""
        return self.z[:, :16]

    @property
    def force(self) -> np.ndarray:
        """(P, 4) the actuator's force at the current sample (N): the lag's state, or (ideal actuator) the
        commanded force held over the step that ended there."""
        return self.z[:, 16:20] if self.car.nfa else self.u

    def step(self, q_k: np.ndarray, q_k1: np.ndarray, f_k: np.ndarray) -> None:
        """Integrate from the current sample k to k + 1 (road ``q_k`` -> ``q_k1`` (4,), commanded forces ``f_k``
        (4,) or (P, 4) held over the step)."""
        o, k = self.car, self.k
        if k + 1 >= self.q.shape[0]:
            raise ParameterError(f"the episode has {self.q.shape[0] - 1} steps; step {k + 1} is beyond it")
        self.q[k] = q_k
        self.q[k + 1] = q_k1
        self.qd[k] = (self.q[k + 1] - self.q[k]) / o.dt
        self.cmd[:, k] = f_k
        v = o.model.vehicle
        self._run(*self._T, o.susp_on, o.tyre_on, o.rate_on, self._CsT, self._CvT, o.iw, o.ivw, o.wgap,
                  float(v.kt), float(v.ct), *o.damper, *o.spring, o.cscale, o.kscale, o.stops, float(o.tau),
                  float(o.rlim), o.nfa, 3, self._K, self._semi, self._V, self._V, self.cmd, 1, np.inf, self.q,
                  self.qd, o.substeps, o.dt, k, 1, self.z, self.u, self.gprev, self.stat, self._X, self._F, self._Fc)
        self.k = k + 1

    def element_forces(self) -> np.ndarray:
        """(P, 4) the suspension elements' correction forces at the current sample (N; zero where linear)."""
        o = self.car
        if not o.susp_on or self._fc_k == self.k:  # none, or already computed at this sample
            return self._fc
        from .kernel import element_forces

        element_forces(self.z, self._CsT, self._CvT, *o.damper, *o.spring, o.cscale, o.kscale, o.stops, self._fc)
        self._fc_k = self.k
        return self._fc


class ContactTracker:
    """The per-wheel :class:`Contact` of an episode from its gaps, block by block (states recorded elsewhere).

    The stepper's rule (:func:`~.kernel.contact_block`), applied to the gaps ``Z_i - Q_i - W_i / kt`` that
    :meth:`gaps` computes as the stepper does: the ``iso_metrics`` node's contact from the plant's states, and
    (one block) :func:`~susp_ros.core.evaluate.metrics_from_states`' of a recorded episode.
    """

    def __init__(self, car: NonlinearCar) -> None:
        self.car = car
        self.gprev, self.stat = Contact.new_stat(car.size)

    def gaps(self, X: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(P, 4, nb) the gap between each tyre and the road (m, positive: airborne) of states ``X`` (P, 16, nb)
        over road samples ``q`` (nb, 4)."""
        return np.ascontiguousarray(X[:, self.car.iw, :] - q.T[None] - self.car.wgap[:, :, None])

    def update(self, k0: int, X: np.ndarray, q: np.ndarray) -> None:
        """Samples ``k0 .. k0 + nb - 1``: states ``X`` (P, 16, nb) over road ``q`` (nb, 4), in order."""
        from .kernel import contact_block

        if X.shape[2]:
            contact_block(self.gaps(X, q), int(k0), float(self.car.dt), self.gprev, self.stat)

    def contact(self) -> Contact:
        return Contact.from_stat(self.stat)


def corrected_outputs(Cx: np.ndarray, Dq: np.ndarray, Df: np.ndarray, force_rows: np.ndarray, X: np.ndarray,
                      q: np.ndarray, F: np.ndarray, Fc: np.ndarray) -> np.ndarray:
    """The output equation with the suspension elements' forces: ``y = Cx x + Dq Q + Df F + Df' Fc``.

    ``Df'`` is ``Df`` without its force rows (which report the actuator's force ``F`` alone): the
    elements' forces act where the actuator's do (body and wheel accelerations).  Shapes as
    :func:`~susp_ros.core.model.outputs` takes them.
    """
    y = outputs(Cx, Dq, Df, X, q, F)
    if np.any(Fc):
        Dc = Df.copy()
        Dc[:, force_rows] = 0.0
        y += Dc @ Fc
    return y


def nonlinear_metrics(car: NonlinearCar, q: np.ndarray, law: ControlLaw | np.ndarray | None = None, *,
                      every: int = 1, limit: float | None = None, fs: float | None = None,
                      parallel: bool = True, block: int = 1000,
                      command: np.ndarray | None = None,
                      watch: Callable[[int, np.ndarray, np.ndarray, np.ndarray], None] | None = None,
                      ) -> tuple[EpisodeAccumulator, Contact]:
    """The episode's :class:`EpisodeAccumulator` (its ``result(car.model)`` gives every metric) and contact.

    The statistics are those of :meth:`EpisodeAccumulator.update` fed the output rows of
    :func:`corrected_outputs` (to rounding: a test compares them), computed block by block in the
    compiled accumulator of :mod:`.kernel` (threaded over designs as the stepper is) and handed to the
    accumulator with :meth:`~EpisodeAccumulator.set_totals`, as the fused linear kernel does; only
    ``result`` may follow.  ``watch(k0, X, F, Fc)``, if given, also sees every block (as ``on_block`` of
    :func:`nonlinear_response`).
    """
    from .kernel import accumulator

    fs = 1.0 / car.dt if fs is None else fs
    Cx, Dq, Df = output_matrices(car.model)
    rows = list(NEEDED_OUTPUTS)
    Cx, Dq, Df = Cx[:, rows], Dq[:, rows], Df[:, rows]
    P = car.size
    acc = EpisodeAccumulator(P, fs)
    Dc = Df.copy()
    Dc[:, acc.force_rows] = 0.0  # the elements' forces act where the actuator's do, but are not its force
    M = np.ascontiguousarray(np.concatenate([np.broadcast_to(a, (P,) + a.shape[-2:]) for a in (Cx, Dq, Df, Dc)],
                                            axis=2), dtype=float)
    nz = np.any(M != 0.0, axis=0)
    ncol = nz.sum(axis=1).astype(np.int64)
    cols = np.zeros((M.shape[1], max(int(ncol.max()), 1)), dtype=np.int64)
    for i in range(M.shape[1]):
        cols[i, :ncol[i]] = np.nonzero(nz[i])[0]
    sos = tuple(np.asarray(acc.filter_sos, dtype=float).ravel().tolist())
    zf0, st0, jl0 = (0.0,) * (4 * (len(sos) // 6)), (0.0,) * 10, (0.0,) * 4
    nt = int(acc.window)
    zf, st, jl = np.zeros((P, len(zf0))), np.zeros((P, 10)), np.zeros((P, 4))
    ring, pos = np.zeros((P, 2, nt)), np.zeros(P, dtype=np.int64)
    ymax, fin, fst = np.zeros((P, M.shape[1])), np.ones(P, dtype=np.bool_), np.zeros((P, 12))
    run = accumulator(bool(parallel))
    ix = [np.array(v, dtype=np.int64) for v in (acc.acc_rows, acc.jerk_rows, acc.force_rows, acc.rate_rows)]
    qc = np.ascontiguousarray(q, dtype=float)

    def take(k0: int, X: np.ndarray, F: np.ndarray, Fc: np.ndarray) -> None:
        run(M, cols, ncol, X, qc, F, Fc, k0, X.shape[2], float(fs), nt, *ix, sos, zf0, st0, jl0, zf, st, jl, ring,
            pos, ymax, fin, fst)
        if watch is not None:
            watch(k0, X, F, Fc)

    with np.errstate(over="ignore", invalid="ignore"):
        contact = nonlinear_response(car, q, take, law, every=every, limit=limit, block=block, parallel=parallel,
                                     command=command)
    stats = np.concatenate([st[:, [5 * s + k for s in range(2)]] for k in range(4)], axis=1)
    acc.set_totals(ymax, stats, fin, samples=qc.shape[0], force=fst)
    return acc, contact
