"""8-DOF full-car model: structure, an independent Newton force balance, rigid-body
motion, stability over the Table 2 box, zero input, energy.

Every oracle here is written from first principles (free-body diagrams, the
geometry of the sign conventions in ``susp_ros.core.model``'s docstring); none of
it reuses the code under test or the paper's printed equations (which have typos).
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from susp_ros.core.discretize import discretize
from susp_ros.core.evaluate import EpisodeConfig, evaluate, time_histories
from susp_ros.core.lqr import log_weights, lqr_gain
from susp_ros.core.metrics import CORNER_KEYS
from susp_ros.core.model import N_DOF, N_STATE, STATE_NAMES, build_model
from susp_ros.core.params import DESIGN_BOUNDS, DESIGN_NAMES, PAPER_DESIGNS, Design, Vehicle
from susp_ros.core.road import MeasuredRoad, Step
from susp_ros.core.simulate import Stepper

VEH = Vehicle()
LO = np.array([DESIGN_BOUNDS[n][0] for n in DESIGN_NAMES])
HI = np.array([DESIGN_BOUNDS[n][1] for n in DESIGN_NAMES])


def box_designs(n_random: int = 200, seed: int = 1) -> np.ndarray:
    """The 64 corners of the Table 2 box plus ``n_random`` uniform random designs."""
    corners = np.array(list(itertools.product(*zip(LO, HI, strict=True))))
    rnd = LO + (HI - LO) * np.random.default_rng(seed).random((n_random, len(DESIGN_NAMES)))
    return np.vstack([corners, rnd])


# ---------------------------------------------------------------------------
# independent free-body model
# ---------------------------------------------------------------------------
def corners_xy(v: Vehicle) -> list[tuple[float, float]]:
    """(x forward, y left) of the corners FL, RL, FR, RR."""
    return [(v.a, v.w), (-v.b, v.w), (v.a, -v.w), (-v.b, -v.w)]


def body_point(Z: float, phi: float, theta: float, x: float, y: float) -> float:
    """Vertical displacement of the body point (x, y): nose-down pitch, left-up roll."""
    return Z - x * theta + y * phi


def free_body_accelerations(v: Vehicle, d: Design, pos: np.ndarray, vel: np.ndarray,
                            Q: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Accelerations of [Zp, Z, phi, theta, Z1..Z4] from Newton's laws on each body."""
    Zp, Z, phi, th = pos[:4]
    Zpd, Zd, phid, thd = vel[:4]
    Zw, Zwd = pos[4:], vel[4:]
    k = [d.kf, d.kr, d.kf, d.kr]
    c = [d.cf, d.cr, d.cf, d.cr]

    # seat spring/damper between the seat mass and the body point (Xp ahead, Yp right)
    xs, ys = v.xp, -v.yp
    zs = body_point(Z, phi, th, xs, ys)
    zsd = body_point(Zd, phid, thd, xs, ys)
    f_seat_on_seat = -d.kp * (Zp - zs) - d.cp * (Zpd - zsd)
    f_on_body = [(xs, ys, -f_seat_on_seat)]  # reaction on the body at the seat point

    f_wheel = np.zeros(4)
    for i, (x, y) in enumerate(corners_xy(v)):
        zc = body_point(Z, phi, th, x, y)
        zcd = body_point(Zd, phid, thd, x, y)
        spring_damper = k[i] * (zc - Zw[i]) + c[i] * (zcd - Zwd[i])  # tension when extended
        f_body_i = -spring_damper + F[i]  # extension pulls the body down; actuator pushes it up
        f_on_body.append((x, y, f_body_i))
        tyre = -v.kt * (Zw[i] - Q[i])  # tyre pushes the wheel up when compressed
        f_wheel[i] = spring_damper - F[i] + tyre

    fz = sum(f for _, _, f in f_on_body)
    m_roll = sum(y * f for _, y, f in f_on_body)       # left side up positive
    m_pitch = -sum(x * f for x, _, f in f_on_body)     # nose down positive
    masses_w = np.array([v.m_front, v.m_rear, v.m_front, v.m_rear])
    return np.concatenate([[f_seat_on_seat / v.mp, fz / v.m, m_roll / v.ix, m_pitch / v.iy],
                           f_wheel / masses_w])


def elongations(v: Vehicle, pos: np.ndarray, Q: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Seat, suspension (4) and tyre (4) elongations from positions and road."""
    Zp, Z, phi, th = pos[:4]
    seat = Zp - body_point(Z, phi, th, v.xp, -v.yp)
    susp = np.array([body_point(Z, phi, th, x, y) - pos[4 + i] for i, (x, y) in enumerate(corners_xy(v))])
    tyre = pos[4:] - Q
    return seat, susp, tyre


def mechanical_energy(v: Vehicle, d: Design, pos: np.ndarray, vel: np.ndarray) -> float:
    """Kinetic + elastic energy (zero road), from the connections' elongations."""
    masses = np.array([v.mp, v.m, v.ix, v.iy, v.m_front, v.m_rear, v.m_front, v.m_rear])
    seat, susp, tyre = elongations(v, pos, np.zeros(4))
    k = np.array([d.kf, d.kr, d.kf, d.kr])
    return 0.5 * (masses @ vel ** 2) + 0.5 * (d.kp * seat ** 2 + k @ susp ** 2 + v.kt * tyre @ tyre)


def split(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return x[0::2], x[1::2]


# ---------------------------------------------------------------------------
# structure
# ---------------------------------------------------------------------------
def test_state_order_is_the_papers():
    assert N_DOF == 8 and N_STATE == 16
    assert STATE_NAMES == ("Zp", "Zp'", "Z", "Z'", "phi", "phi'", "theta", "theta'",
                           "Z1", "Z1'", "Z2", "Z2'", "Z3", "Z3'", "Z4", "Z4'")


def test_mass_matrix_is_table_1():
    m = build_model(VEH, PAPER_DESIGNS["paper-ga-passive"])
    np.testing.assert_array_equal(m.M, np.diag([100.0, 2160.0, 946.0, 4140.0, 85.0, 60.0, 85.0, 60.0]))


def test_matrices_symmetric_and_stiffness_positive_definite():
    x = box_designs()
    m = build_model(VEH, x)
    assert m.K.shape == (len(x), 8, 8) and m.C.shape == (len(x), 8, 8)
    np.testing.assert_array_equal(m.M, m.M.T)
    np.testing.assert_allclose(m.K, m.K.transpose(0, 2, 1), rtol=0, atol=1e-9 * np.abs(m.K).max())
    np.testing.assert_allclose(m.C, m.C.transpose(0, 2, 1), rtol=0, atol=1e-9 * np.abs(m.C).max())
    lam_k = np.linalg.eigvalsh(m.K)
    assert lam_k.min() > 0, "K must be positive definite (the tyres ground every DOF)"
    # the damping matrix is only semi-definite (no tyre damping) but never negative
    lam_c = np.linalg.eigvalsh(m.C)
    assert lam_c.min() > -1e-9 * lam_c.max(axis=1).min()


def test_newton_force_balance_at_random_states():
    rng = np.random.default_rng(42)
    designs = [PAPER_DESIGNS["paper-ga-active"]] + [Design.from_array(x) for x in box_designs(5, seed=3)[-5:]]
    # a non-default geometry too, so that a, b, W, Xp, Yp are not accidentally symmetric
    vehicles = [VEH, Vehicle(a=1.3, b=1.4, w=0.8, xp=-0.3, yp=0.45, ix=900.0, iy=3800.0,
                             m_front=70.0, m_rear=55.0)]
    for v in vehicles:
        model = build_model(v, designs)
        for p, d in enumerate(designs):
            for _ in range(10):
                x = rng.normal(size=16) * np.tile([0.05, 0.5], 8)
                Q = rng.normal(size=4) * 0.03
                F = rng.normal(size=4) * 1000.0
                pos, vel = split(x)
                xdot = model.A[p] @ x + model.B @ Q + model.G @ F
                acc_ref = free_body_accelerations(v, d, pos, vel, Q, F)
                np.testing.assert_allclose(xdot[0::2], vel, rtol=1e-14, atol=0)
                scale = np.abs(acc_ref).max()
                np.testing.assert_allclose(xdot[1::2], acc_ref, rtol=1e-10, atol=1e-10 * scale)
                # second-order form: M q'' + C q' + K q = Bq Q + Bf F
                lhs = model.M @ acc_ref + model.C[p] @ vel + model.K[p] @ pos
                rhs = model.Bq @ Q + model.Bf @ F
                np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-10 * np.abs(rhs).max())


def test_actuator_force_pair_cancels_in_total_vertical_force():
    """Actuators are internal forces: total (mass-weighted) vertical force is zero."""
    model = build_model(VEH, PAPER_DESIGNS["paper-ga-active"])
    masses = np.diag(model.M)
    vert = np.array([1, 1, 0, 0, 1, 1, 1, 1], dtype=float)  # vertical DOFs
    for i in range(4):
        f_gen = masses * model.G[1::2, i]
        assert abs(vert @ f_gen) < 1e-12


# ---------------------------------------------------------------------------
# rigid-body motion on shaped roads
# ---------------------------------------------------------------------------
def rigid_roads(v: Vehicle) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Road shapes Q and the rigid-body positions they must produce."""
    h, th0, ph0 = 0.04, 0.01, -0.015
    xy = np.array(corners_xy(v))
    out = {}
    # uniform lift: everything rises by h
    out["lift"] = (np.full(4, h), np.array([h, h, 0, 0, h, h, h, h]))
    # pitch-shaped road Q_i = h - x_i th0: body pitches by th0 nose-down
    Q = h - xy[:, 0] * th0
    out["pitch"] = (Q, np.array([h - v.xp * th0, h, 0.0, th0, *Q]))
    # roll-shaped road Q_i = y_i ph0: body rolls by ph0
    Q = xy[:, 1] * ph0
    out["roll"] = (Q, np.array([-v.yp * ph0, 0.0, ph0, 0.0, *Q]))
    # all three at once
    Q = h - xy[:, 0] * th0 + xy[:, 1] * ph0
    out["combined"] = (Q, np.array([h - v.xp * th0 - v.yp * ph0, h, ph0, th0, *Q]))
    return out


@pytest.mark.parametrize("shape", ["lift", "pitch", "roll", "combined"])
def test_shaped_road_static_solution_is_rigid(shape):
    x = box_designs(20)
    model = build_model(VEH, x)
    Q, q_rigid = rigid_roads(VEH)[shape]
    for p in range(len(x)):
        q = np.linalg.solve(model.K[p], model.Bq @ Q)
        np.testing.assert_allclose(q, q_rigid, rtol=1e-9, atol=1e-12)
        seat, susp, tyre = elongations(VEH, q, Q)
        assert abs(seat) < 1e-12 and np.abs(susp).max() < 1e-12 and np.abs(tyre).max() < 1e-12
    # and the rigid motion is an equilibrium of the state space
    xr = np.zeros(16)
    xr[0::2] = q_rigid
    xdot = model.A @ xr + model.B @ Q
    assert np.abs(xdot).max() < 1e-9


def test_shaped_roads_settle_to_rigid_motion_in_simulation():
    """Long simulation from rest with each road shape held: springs end unloaded."""
    d = PAPER_DESIGNS["paper-ga-passive"]
    roads = rigid_roads(VEH)
    names = list(roads)
    model = build_model(VEH, [d] * len(names))
    dt = 1e-3
    disc = discretize(model.A, model.B, model.G, dt)
    Qs = np.stack([roads[n][0] for n in names])  # (P, 4)
    st = Stepper(disc)
    zero_f = np.zeros((len(names), 4))
    n_ramp = 500  # 0.5 s linear ramp up to the road shape
    for k in range(25000):
        q0 = Qs * min(k / n_ramp, 1.0)
        q1 = Qs * min((k + 1) / n_ramp, 1.0)
        st.step(q0, q1, zero_f)
    for p, n in enumerate(names):
        pos, vel = split(st.x[p])
        seat, susp, tyre = elongations(VEH, pos, Qs[p])
        scale = 0.04
        assert abs(seat) < 1e-8 * scale, n
        assert np.abs(susp).max() < 1e-8 * scale, n
        assert np.abs(tyre).max() < 1e-8 * scale, n
        assert np.abs(vel).max() < 1e-8, n
        np.testing.assert_allclose(pos, roads[n][1], atol=1e-9)


# ---------------------------------------------------------------------------
# stability
# ---------------------------------------------------------------------------
def test_passive_eigenvalues_stable_over_table2_box():
    x = box_designs(200)
    model = build_model(VEH, x)
    lam = np.linalg.eigvals(model.A)
    worst = lam.real.max(axis=1)
    assert worst.max() < 0, f"unstable design {x[np.argmax(worst)]}: max Re = {worst.max()}"


def test_active_closed_loop_stable_for_default_lqr():
    x = box_designs(3, seed=7)[[0, 21, 42, 63, 64, 65, 66]]
    model = build_model(VEH, x)
    w = log_weights()
    for p in range(len(x)):
        K = lqr_gain(model.A[p], model.G, w)
        lam = np.linalg.eigvals(model.A[p] - model.G @ K)
        assert lam.real.max() < 0


# ---------------------------------------------------------------------------
# zero road, energy
# ---------------------------------------------------------------------------
ZERO_ROADS = {
    "step0": Step(height=0.0),
    "measured0": MeasuredRoad(x=np.linspace(0.0, 100.0, 11), left=np.zeros(11), right=np.zeros(11)),
}
_RESPONSE_KEYS = ("seat_wrms", "body_wrms", "seat_acc_max", "body_acc_max", "seat_disp_max",
                  "body_disp_max", "pitch_max_rad", "pitch_acc_max", "roll_max_rad", "roll_acc_max",
                  "seat_jerk_max", "body_jerk_max", "seat_mtvv", "seat_vdv", "body_mtvv", "body_vdv")


@pytest.mark.parametrize("road", list(ZERO_ROADS))
@pytest.mark.parametrize("mode", ["passive", "active"])
def test_zero_road_gives_exactly_zero_response(road, mode):
    designs = [PAPER_DESIGNS["paper-ga-passive"], PAPER_DESIGNS["paper-sa-active"]]
    cfg = EpisodeConfig(road=ZERO_ROADS[road], duration=1.0, mode=mode)
    for method in ("modal", "stepper"):
        r = evaluate(designs, cfg, method=method)
        for k in _RESPONSE_KEYS:
            assert np.all(r.metrics[k] == 0.0), (k, method)
        for k in CORNER_KEYS:
            assert np.all(r.metrics[k] == 0.0), (k, method)
        assert np.all(r.metrics["feasible"])
    t, y = time_histories(designs[0], cfg)
    assert np.all(y["x"] == 0.0)


def test_passive_energy_never_increases():
    d = PAPER_DESIGNS["paper-ga-passive"]
    model = build_model(VEH, d)
    disc = discretize(model.A, model.B, model.G, 1e-3)
    rng = np.random.default_rng(5)
    x0 = rng.normal(size=16) * np.tile([0.02, 0.3], 8)
    st = Stepper(disc, x0[None])
    z4 = np.zeros(4)
    e = [mechanical_energy(VEH, d, *split(x0))]
    for _ in range(3000):
        st.step(z4, z4, np.zeros((1, 4)))
        e.append(mechanical_energy(VEH, d, *split(st.x[0])))
    e = np.array(e)
    assert np.all(np.diff(e) <= 1e-12 * e[0])
    assert e[-1] < 1e-2 * e[0]  # and it does dissipate (3 s)
    # energy balance rate: dE/dt = -v^T C v (the dampers), at the initial state
    pos, vel = split(x0)
    acc = free_body_accelerations(VEH, d, pos, vel, np.zeros(4), np.zeros(4))
    masses = np.diag(model.M)
    de_dt = masses @ (vel * acc) + (model.K[0] @ pos) @ vel
    np.testing.assert_allclose(de_dt, -vel @ model.C[0] @ vel, rtol=1e-9)
