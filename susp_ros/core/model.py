"""8-DOF full-car model derived from Newton's laws (not copied from the paper).

Degrees of freedom, in the paper's order: ``q = [Zp, Z, phi, theta, Z1, Z2, Z3, Z4]``
and the state ``X1..X16 = Zp, Zp', Z, Z', phi, phi', theta, theta', Z1, Z1', Z2,
Z2', Z3, Z3', Z4, Z4'`` (position of DOF j at index 2j, its velocity at 2j+1).

Sign conventions
----------------
* Every vertical coordinate is measured upward from static equilibrium
  (gravity and static spring forces cancel and are left out).
* A body point at ``x`` (m, positive forward of the CG) and ``y`` (m, positive
  to the left) moves by ``z(x, y) = Z - x*theta + y*phi``: pitch ``theta``
  (rad) is positive nose-down (front down, rear up), roll ``phi`` (rad) is
  positive when the left side rises.  This matches the paper's corner terms
  ``Z - a theta + W phi`` (front-left) and seat term ``Z - Xp theta - Yp phi``.
* Corners: 1 FL at (a, W), 2 RL at (-b, W), 3 FR at (a, -W), 4 RR at (-b, -W).
  The seat sits at (Xp, -Yp): Xp ahead of and Yp to the right of the CG.
* Suspension travel ``s_i = z_body(corner i) - Z_i`` (positive = extension),
  tyre deflection ``d_i = Z_i - Q_i`` (negative = compression).
* Actuator force ``F_i`` (N) acts between body corner and wheel, positive
  pushing the body up and the wheel down.

Derivation
----------
Each spring/damper connects two points whose displacements are linear in q.
Writing its elongation as ``u_j . q - r_j`` (r_j = road input for a tyre), the
spring force enters the generalised forces as ``-k_j u_j (u_j . q - r_j)``
(virtual work), so ``K = sum_j k_j u_j u_j^T`` and ``C = sum_j c_j u_j u_j^T``
are symmetric by construction, the road enters as ``Kt e_Zi Q_i`` and the
actuator of corner i as ``u_i F_i`` where ``u_i`` is the suspension's vector.
Tyre damping ``ct`` acts on the tyre's elongation rate ``Z_i' - Q_i'``, so the
road also enters through its rate: ``Bqd = ct e_Zi``.
Then ``M q'' + C q' + K q = Bq Q + Bqd Q' + Bf F`` and ``x' = A x + B Q + Bd Q' + G F``.
A test checks this against an independent free-body force balance.

Everything is vectorised over a leading population axis P.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .params import DESIGN_NAMES, Design, Vehicle, design_matrix

__all__ = [
    "N_DOF",
    "N_STATE",
    "STATE_NAMES",
    "DOF_NAMES",
    "OUTPUT_NAMES",
    "FullCarModel",
    "build_model",
    "corner_positions",
    "body_point_vector",
    "output_matrices",
    "outputs",
]

N_DOF = 8
N_STATE = 16
DOF_NAMES = ("Zp", "Z", "phi", "theta", "Z1", "Z2", "Z3", "Z4")
STATE_NAMES = tuple(n for d in DOF_NAMES for n in (d, d + "'"))

# DOF indices
_ZP, _Z, _PHI, _TH, _W0 = 0, 1, 2, 3, 4


def corner_positions(v: Vehicle) -> np.ndarray:
    """Body attachment points of the four corners, shape (4, 2): (x forward, y left) in m."""
    return np.array([[v.a, v.w], [-v.b, v.w], [v.a, -v.w], [-v.b, -v.w]], dtype=float)


def _body_point(x: float, y: float) -> np.ndarray:
    """Row vector u with u . q = displacement of body point (x, y)."""
    u = np.zeros(N_DOF)
    u[_Z] = 1.0
    u[_TH] = -x
    u[_PHI] = y
    return u


def body_point_vector(x: float, y: float) -> np.ndarray:
    """Row vector u (8,) with u . q = vertical displacement of the body point (x forward, y left), m."""
    return _body_point(x, y)


def _connections(v: Vehicle) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Connection vectors of seat, four suspensions and four tyres.

    Returns
    -------
    u_seat : (8,) seat elongation vector, elongation = Zp - z_body(seat)
    u_susp : (4, 8) suspension elongation vectors, z_body(corner) - Z_i
    u_tyre : (4, 8) tyre elongation vectors (minus road), Z_i
    """
    u_seat = -_body_point(v.xp, -v.yp)
    u_seat[_ZP] += 1.0
    u_susp = np.zeros((4, N_DOF))
    u_tyre = np.zeros((4, N_DOF))
    for i, (x, y) in enumerate(corner_positions(v)):
        u_susp[i] = _body_point(x, y)
        u_susp[i, _W0 + i] -= 1.0
        u_tyre[i, _W0 + i] = 1.0
    return u_seat, u_susp, u_tyre


@dataclass(frozen=True)
class FullCarModel:
    """Second-order and state-space matrices for a population of P designs.

    Attributes
    ----------
    M : (8, 8) mass matrix (kg, kg m^2), the same for every design.
    K, C : (P, 8, 8) stiffness (N/m, N m/rad ...) and damping matrices.
    Bq : (8, 4) road-input matrix of the second-order form (N/m).
    Bf : (8, 4) actuator matrix of the second-order form (-).
    A : (P, 16, 16) state matrix.
    B : (16, 4) road-input matrix of the state space (1/s^2), design independent.
    G : (16, 4) actuator matrix of the state space (1/kg ...), design independent.
    vehicle : the fixed parameters used.
    designs : (P, 6) the design variables used (:data:`DESIGN_NAMES`).
    Bqd : (8, 4) road-rate input matrix of the second-order form (N s/m): ``ct`` on each wheel.
    Bd : (16, 4) road-rate input matrix of the state space, design independent; zero for
        ``ct = 0`` (the paper).  The full equations are ``M q'' + C q' + K q = Bq Q + Bqd Q' + Bf F``
        and ``x' = A x + B Q + Bd Q' + G F``; only the wheel rows of ``Bd`` are non-zero, so no
        output of :func:`output_matrices` (seat, body, roll, pitch) depends on ``Q'`` directly.
    """

    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    Bq: np.ndarray
    Bf: np.ndarray
    A: np.ndarray
    B: np.ndarray
    G: np.ndarray
    vehicle: Vehicle
    designs: np.ndarray
    Bqd: np.ndarray
    Bd: np.ndarray

    @property
    def size(self) -> int:
        """Population size P."""
        return int(self.A.shape[0])


def build_model(vehicle: Vehicle, designs: Design | np.ndarray | Sequence[Design]) -> FullCarModel:
    """Assemble the 8-DOF model for one or many designs.

    Parameters
    ----------
    vehicle : Vehicle
        Fixed parameters (Table 1).
    designs : Design, list of Design or array (P, 6)
        Design variables ``kp, cp, kf, cf, kr, cr`` (N/m, N s/m).

    Returns
    -------
    FullCarModel
        Matrices with a leading population axis P.
    """
    x = design_matrix(designs)  # validates finite, positive
    P = x.shape[0]
    kp, cp, kf, cf, kr, cr = (x[:, j] for j in range(len(DESIGN_NAMES)))
    v = vehicle
    u_seat, u_susp, u_tyre = _connections(v)

    # stiffness/damping per connection: seat, susp 1..4 (F, R, F, R), tyre 1..4
    U = np.concatenate([u_seat[None], u_susp, u_tyre])  # (9, 8)
    outer = U[:, :, None] * U[:, None, :]  # (9, 8, 8)
    kt = np.full(P, v.kt)
    ct = np.full(P, v.ct)
    kvec = np.stack([kp, kf, kr, kf, kr, kt, kt, kt, kt], axis=1)  # (P, 9)
    cvec = np.stack([cp, cf, cr, cf, cr, ct, ct, ct, ct], axis=1)
    K = np.einsum("pj,jab->pab", kvec, outer)
    C = np.einsum("pj,jab->pab", cvec, outer)

    M = np.diag([v.mp, v.m, v.ix, v.iy, v.m_front, v.m_rear, v.m_front, v.m_rear])
    Minv = np.diag(1.0 / np.diag(M))
    # road: tyre force -kt (Z_i - Q_i) - ct (Z_i' - Q_i'); the ct Z_i' part is in C
    # (the tyre's connection), the road enters through Q (Bq) and its rate Q' (Bqd)
    Bq = v.kt * u_tyre.T  # (8, 4)
    Bqd = v.ct * u_tyre.T  # (8, 4), zero in the paper (ct = 0)
    Bf = u_susp.T.copy()  # (8, 4): +F on the body corner, -F on the wheel

    A = np.zeros((P, N_STATE, N_STATE))
    pos = np.arange(N_DOF) * 2
    vel = pos + 1
    A[:, pos, vel] = 1.0
    A[:, vel[:, None], pos[None, :]] = -Minv @ K
    A[:, vel[:, None], vel[None, :]] = -Minv @ C
    B = np.zeros((N_STATE, 4))
    B[vel] = Minv @ Bq
    G = np.zeros((N_STATE, 4))
    G[vel] = Minv @ Bf
    Bd = np.zeros((N_STATE, 4))
    Bd[vel] = Minv @ Bqd
    return FullCarModel(M=M, K=K, C=C, Bq=Bq, Bf=Bf, A=A, B=B, G=G, vehicle=v, designs=x, Bqd=Bqd, Bd=Bd)


# --------------------------------------------------------------------------
# outputs: every derived signal is y = Cx x + Dq Q + Df F
# --------------------------------------------------------------------------
OUTPUT_NAMES: tuple[str, ...] = (
    "seat_disp", "seat_vel", "seat_acc", "seat_jerk",
    "body_disp", "body_vel", "body_acc", "body_jerk",
    "roll", "roll_rate", "roll_acc",
    "pitch", "pitch_rate", "pitch_acc",
    *(f"wheel_disp_{i}" for i in range(1, 5)),
    *(f"wheel_vel_{i}" for i in range(1, 5)),
    *(f"travel_{i}" for i in range(1, 5)),
    *(f"tyre_defl_{i}" for i in range(1, 5)),
    *(f"road_{i}" for i in range(1, 5)),
    *(f"force_{i}" for i in range(1, 5)),
    *(f"travel_rate_{i}" for i in range(1, 5)),
)
OUT = {n: i for i, n in enumerate(OUTPUT_NAMES)}


def output_matrices(model: FullCarModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Matrices of every derived signal: ``y = Cx x + Dq Q + Df F``.

    Accelerations are rows of ``x' = A x + B Q + G F``.  The jerk rows
    (``seat_jerk``, ``body_jerk``) are left zero here: jerk is the backward
    difference of the sampled acceleration, ``j[k] = (a[k] - a[k-1]) / dt``
    with ``j[0] = 0`` (see :func:`susp_ros.core.metrics.backward_jerk`), which
    keeps the effect of actuator force steps that an analytic derivative with
    the force held constant would miss.

    Returns
    -------
    Cx : (P, n_out, 16), Dq : (P, n_out, 4), Df : (P, n_out, 4)
        With n_out = len(OUTPUT_NAMES); units follow each signal.
    """
    A, B, G = model.A, model.B, model.G
    P = A.shape[0]
    n = len(OUTPUT_NAMES)
    Cx = np.zeros((P, n, N_STATE))
    Dq = np.zeros((P, n, 4))
    Df = np.zeros((P, n, 4))

    def state(name: str, idx: int) -> None:
        Cx[:, OUT[name], idx] = 1.0

    def accel(name: str, dof: int) -> None:
        r = 2 * dof + 1
        Cx[:, OUT[name]] = A[:, r]
        Dq[:, OUT[name]] = B[r]
        Df[:, OUT[name]] = G[r]

    for nm, dof in (("seat", _ZP), ("body", _Z)):
        state(f"{nm}_disp", 2 * dof)
        state(f"{nm}_vel", 2 * dof + 1)
        accel(f"{nm}_acc", dof)
    state("roll", 2 * _PHI)
    state("roll_rate", 2 * _PHI + 1)
    accel("roll_acc", _PHI)
    state("pitch", 2 * _TH)
    state("pitch_rate", 2 * _TH + 1)
    accel("pitch_acc", _TH)
    corners = corner_positions(model.vehicle)
    for i in range(4):
        w = _W0 + i
        state(f"wheel_disp_{i + 1}", 2 * w)
        state(f"wheel_vel_{i + 1}", 2 * w + 1)
        x, y = corners[i]
        o = OUT[f"travel_{i + 1}"]
        Cx[:, o, 2 * _Z] = 1.0
        Cx[:, o, 2 * _TH] = -x
        Cx[:, o, 2 * _PHI] = y
        Cx[:, o, 2 * w] = -1.0
        o = OUT[f"travel_rate_{i + 1}"]  # extension rate zb_i' - zw_i' (m/s)
        Cx[:, o, 2 * _Z + 1] = 1.0
        Cx[:, o, 2 * _TH + 1] = -x
        Cx[:, o, 2 * _PHI + 1] = y
        Cx[:, o, 2 * w + 1] = -1.0
        o = OUT[f"tyre_defl_{i + 1}"]
        Cx[:, o, 2 * w] = 1.0
        Dq[:, o, i] = -1.0
        Dq[:, OUT[f"road_{i + 1}"], i] = 1.0
        Df[:, OUT[f"force_{i + 1}"], i] = 1.0
    return Cx, Dq, Df


def outputs(Cx: np.ndarray, Dq: np.ndarray, Df: np.ndarray, x: np.ndarray, q: np.ndarray,
            f: np.ndarray) -> np.ndarray:
    """The output equation ``y = Cx x + Dq Q + Df F``: the one place it is written.

    The matrices are those of :func:`output_matrices` (or a selection of their
    rows), with or without the leading design axis; states, road elevations and
    forces are column vectors, so one sample or a block of samples in columns:
    ``x`` (16,) or (..., 16, k), ``q`` and ``f`` (4,) or (..., 4, k) (m, N),
    broadcast as matrix products do.  Returns ``y`` (n_out,) or (..., n_out, k).
    The plant node, the ``iso_metrics`` node and the batch evaluator all call it.
    """
    return Cx @ x + Dq @ q + Df @ f
