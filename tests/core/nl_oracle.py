"""An independent integration of the nonlinear full car, written here from Newton's laws (not from core.model).

Seven bodies (seat, the body's bounce / roll / pitch, four wheels), their connections written as
forces between points, gravity and the static preloads in the static equilibrium (the test's own
linear solve), and every element of ``core.nonlinear`` as its physics says: a tyre that only
pushes, stops beyond their clearance, piecewise linear curves, an actuator lag with a rate limit.
Integrated with ``scipy.integrate.solve_ivp`` (DOP853, tight tolerances) one plant step at a time
(the road is linear between samples, the command held), in *modes*: within a mode every force is
smooth, and an event ends the mode at each switch (a wheel leaving or touching the road, a stop
engaging or releasing, a curve's breakpoint, the rate limit starting or ending), located by the
solver's root finding, after which the integration restarts in the new mode.

Used by tests/core/test_nonlinear.py and, as the baseline, by bench/bench_nonlinear.py.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

G = 9.80665
#: how far beyond a curve's breakpoint its segment is used (m or m/s)
EPS = 1e-12


@dataclass
class Car:
    """Parameters (SI) of the car: vehicle, design and elements (as CarOptions holds them)."""

    mp: float
    m: float
    mf: float
    mr: float
    ix: float
    iy: float
    kt: float
    a: float
    b: float
    w: float
    xp: float
    yp: float
    kp: float
    cp: float
    kf: float
    cf: float
    kr: float
    cr: float
    liftoff: bool = False
    stops: np.ndarray | None = None  # (4, 6): bump clearance, k, k3, rebound clearance, k, k3
    damper: tuple | None = None  # per corner: (xs, ys) of the curve or None
    spring: tuple | None = None
    tau: float = 0.0
    rate: float = np.inf

    @classmethod
    def of(cls, vehicle, design, options) -> Car:
        v, d, o = vehicle, design, options

        def pts(kind):
            cs = o.curves(kind)
            return tuple(None if c is None else (np.array(c.x), np.array(c.y)) for c in cs)

        return cls(mp=v.mp, m=v.m, mf=v.m_front, mr=v.m_rear, ix=v.ix, iy=v.iy, kt=v.kt, a=v.a, b=v.b, w=v.w,
                   xp=v.xp, yp=v.yp, kp=d.kp, cp=d.cp, kf=d.kf, cf=d.cf, kr=d.kr, cr=d.cr, liftoff=o.tyre_liftoff,
                   stops=o.stops(), damper=pts("damper"), spring=pts("spring"), tau=o.actuator_tau,
                   rate=o.actuator_rate_limit if o.actuator_rate_limit > 0 else np.inf)

    def __post_init__(self) -> None:
        self.corners = np.array([[self.a, self.w], [-self.b, self.w], [self.a, -self.w], [-self.b, -self.w]])
        self.kc = np.array([self.kf, self.kr, self.kf, self.kr])
        self.cc = np.array([self.cf, self.cr, self.cf, self.cr])
        self.mass = np.array([self.mp, self.m, self.ix, self.iy, self.mf, self.mr, self.mf, self.mr])
        if self.stops is None:
            self.stops = np.tile([1.0, 0.0, 0.0, 1.0, 0.0, 0.0], (4, 1))
        self.damper = self.damper or (None,) * 4
        self.spring = self.spring or (None,) * 4
        self.W = np.zeros(4)  # the linear forces below do not depend on it
        self.W = self._static_loads()

    # -- kinematics: body point (x, y) moves by Z - x theta + y phi; DOFs Zp, Z, phi, theta, Z1..Z4
    def body_point(self, pos, x, y):
        return pos[1] - x * pos[3] + y * pos[2]

    def travel(self, pos):
        return np.array([self.body_point(pos, x, y) for x, y in self.corners]) - pos[4:8]

    def _linear_forces(self, pos):
        """Generalised forces of the linear springs (no dampers, no gravity, bilateral tyres) at displacement pos."""
        return self.forces(pos, np.zeros(8), np.zeros(4), np.zeros(4), linear=True)

    def _static_loads(self):
        # gravity [Mp, M, 0, 0, M1..M4] g down, balanced at the static deflection q0 by the linear springs
        K = -np.column_stack([self._linear_forces(e) for e in np.eye(8)])
        fg = -G * np.array([self.mp, self.m, 0, 0, self.mf, self.mr, self.mf, self.mr])
        q0 = np.linalg.solve(K, fg)  # -K q0 + fg = 0
        return -self.kt * q0[4:8]  # the tyres' static loads (N), compressed by -q0

    @staticmethod
    def _curve(pts, x, j=None):
        """The curve through ``pts`` (identity if None) on its segment j (found from x if None), extended."""
        if pts is None:
            return x
        xs, ys = pts
        if j is None:
            j = int(np.searchsorted(xs[1:-1], x, side="right"))
        return ys[j] + (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j]) * (x - xs[j])

    def forces(self, pos, vel, Q, Fa, md=None, linear=False):
        """Generalised forces (8,) about the static equilibrium (gravity and preloads cancel there).

        The suspension force on body corner i (positive up): -k g(s) - c h(v) + bump - rebound + Fa;
        its reaction on the wheel.  The tyre's total force W + (-kt d) when in contact, 0 in the air;
        about the equilibrium the wheel gets that minus W.  ``md``: the mode (contact, stops engaged,
        curve segments) held whatever the state; None: from the state.
        """
        f = np.zeros(8)
        zs = self.body_point(pos, self.xp, -self.yp)
        vs = self.body_point(vel, self.xp, -self.yp)
        fs = -self.kp * (pos[0] - zs) - self.cp * (vel[0] - vs)  # on the seat, up
        f[0] += fs
        self._on_body(f, -fs, self.xp, -self.yp)
        s = self.travel(pos)
        v = self.travel(vel)
        for i, (x, y) in enumerate(self.corners):
            if linear:
                p = -self.kc[i] * s[i]
            else:
                dj = None if md is None else md["dseg"][i]
                sj = None if md is None else md["sseg"][i]
                p = (-self.kc[i] * self._curve(self.spring[i], s[i], sj)
                     - self.cc[i] * self._curve(self.damper[i], v[i], dj))
                st = self.stops[i]
                d = -s[i] - st[0]
                if (d > 0) if md is None else md["bump"][i]:
                    p += st[1] * d + st[2] * d ** 3
                d = s[i] - st[3]
                if (d > 0) if md is None else md["reb"][i]:
                    p -= st[4] * d + st[5] * d ** 3
                p += Fa[i]
            self._on_body(f, p, x, y)
            f[4 + i] -= p
            d = pos[4 + i] - Q[i]
            t = self.W[i] - self.kt * d
            if not linear and self.liftoff:
                on = (t > 0) if md is None else md["contact"][i]
                t = t if on else 0.0
            f[4 + i] += t - self.W[i]
        return f

    @staticmethod
    def _on_body(f, p, x, y):
        f[1] += p
        f[2] += y * p
        f[3] += -x * p


def _breaks(pts):
    return [] if pts is None else list(pts[0][1:-1])


def simulate(car: Car, q: np.ndarray, dt: float, *, K=None, command=None, every=1, limit=None,  # noqa: C901
             x0=None, rtol=1e-10, atol=1e-12):
    """The episode sampled at t_k = k dt: positions, velocities (N+1, 8), actuator force acting (N+1, 4)
    (the left limit), accelerations (N+1, 8), and the events (kind, corner, t).

    ``K`` (4, 16) in the state order of core.model (Zp, Zp', Z, Z', phi, phi', theta, theta', Z1, Z1', ...),
    ``command`` (N+1, 4) commanded forces; either held ``every`` steps, clipped to +-limit.
    """
    n1 = q.shape[0]
    lag = car.tau > 0
    ny = 16 + (4 if lag else 0)
    y = np.zeros(ny)
    if x0 is not None:
        y[:8], y[8:16] = x0[0::2], x0[1::2]
    lim = np.inf if limit is None else limit
    u = np.zeros(4)
    P = np.zeros((n1, 8))
    V = np.zeros((n1, 8))
    Fk = np.zeros((n1, 4))
    Acc = np.zeros((n1, 8))
    events = []

    def state_vec(yy):
        x = np.empty(16)
        x[0::2], x[1::2] = yy[:8], yy[8:16]
        return x

    def modes_of(yy, Qk):
        pos = yy[:8]
        s = car.travel(pos)
        v = car.travel(yy[8:16])
        contact = [(car.W[i] - car.kt * (pos[4 + i] - Qk[i])) > 0 for i in range(4)]
        bump = [(-s[i] - car.stops[i, 0]) > 0 for i in range(4)]
        reb = [(s[i] - car.stops[i, 3]) > 0 for i in range(4)]
        rl = [0] * 4
        if lag:
            for i in range(4):
                r = (u[i] - yy[16 + i]) / car.tau
                rl[i] = 1 if r > car.rate else (-1 if r < -car.rate else 0)
        dseg = [int(np.searchsorted(_breaks(car.damper[i]), v[i], side="right")) for i in range(4)]
        sseg = [int(np.searchsorted(_breaks(car.spring[i]), s[i], side="right")) for i in range(4)]
        return {"contact": contact, "bump": bump, "reb": reb, "rl": rl, "dseg": dseg, "sseg": sseg}

    def rhs_factory(Qa, Qd, ta, md):
        def rhs(t, yy):
            pos, vel = yy[:8], yy[8:16]
            Q = Qa + Qd * (t - ta)
            Fa = yy[16:20] if lag else u
            f = car.forces(pos, vel, Q, Fa, md)
            out = np.empty(ny)
            out[:8] = vel
            out[8:16] = f / car.mass
            if lag:
                for i in range(4):
                    out[16 + i] = md["rl"][i] * car.rate if md["rl"][i] else (u[i] - yy[16 + i]) / car.tau
            return out
        return rhs

    def event_list(Qa, Qd, ta, md):
        """The switches out of mode ``md``, each crossing in the one direction that leaves it."""
        evs = []

        def mk(fun, tag, direction):
            fun.terminal = True
            fun.direction = direction
            fun.tag = tag
            evs.append(fun)

        for i in range(4):
            if car.liftoff:
                mk(lambda t, yy, i=i: car.W[i] - car.kt * (yy[4 + i] - (Qa[i] + Qd[i] * (t - ta))), ("contact", i),
                   -1 if md["contact"][i] else 1)
            if car.stops[i, 1] > 0 or car.stops[i, 2] > 0:
                mk(lambda t, yy, i=i: -car.travel(yy[:8])[i] - car.stops[i, 0], ("bump", i), -1 if md["bump"][i] else 1)
            if car.stops[i, 4] > 0 or car.stops[i, 5] > 0:
                mk(lambda t, yy, i=i: car.travel(yy[:8])[i] - car.stops[i, 3], ("reb", i), -1 if md["reb"][i] else 1)
            for kind, pts, which in (("dseg", car.damper[i], 8), ("sseg", car.spring[i], 0)):
                brk = _breaks(pts)
                j = md[kind][i]
                # the ends of segment j, moved out by EPS: at rest on a breakpoint (v = 0 at 0) the function
                # would be 0 over whole steps, which the solver takes for a crossing at every step; the
                # segment's extension over EPS changes no force by more than EPS times its slope change
                if j > 0:  # the lower end of segment j
                    mk(lambda t, yy, i=i, b=brk[j - 1] - EPS, w=which: car.travel(yy[w:w + 8])[i] - b,
                       (kind, i, j - 1), -1)
                if j < len(brk):  # its upper end
                    mk(lambda t, yy, i=i, b=brk[j] + EPS, w=which: car.travel(yy[w:w + 8])[i] - b, (kind, i, j + 1), 1)
            if lag and np.isfinite(car.rate):
                r = md["rl"][i]
                if r >= 0:
                    mk(lambda t, yy, i=i: (u[i] - yy[16 + i]) / car.tau - car.rate, ("rl", i, 0 if r else 1),
                       -1 if r else 1)
                if r <= 0:
                    mk(lambda t, yy, i=i: (u[i] - yy[16 + i]) / car.tau + car.rate, ("rl", i, 0 if r else -1),
                       1 if r else -1)
        return evs

    def accel(yy, Qk, Fa):
        return car.forces(yy[:8], yy[8:16], Qk, Fa) / car.mass

    md = None
    for k in range(n1):
        Fact = y[16:20].copy() if lag else u.copy()
        P[k], V[k], Fk[k] = y[:8], y[8:16], Fact
        Acc[k] = accel(y, q[k], Fact)
        if k + 1 == n1:
            break
        if k % every == 0 and (K is not None or command is not None):
            x = state_vec(y)
            if K is not None:
                f = -K @ x
            else:
                f = command[k].astype(float)
            u = np.clip(f, -lim, lim)
        ta, tb = k * dt, (k + 1) * dt
        Qa = q[k]
        Qd = (q[k + 1] - q[k]) / dt
        md = modes_of(y, Qa)
        t = ta
        while True:
            evs = event_list(Qa, Qd, ta, md)
            sol = solve_ivp(rhs_factory(Qa, Qd, ta, md), (t, tb), y, method="DOP853", rtol=rtol, atol=atol,
                            events=evs or None)
            if sol.status == 1:  # an event: switch its mode and go on from there
                j = next(j for j, te in enumerate(sol.t_events) if len(te))
                t = float(sol.t_events[j][0])
                y = sol.y_events[j][0].copy()
                tag = evs[j].tag
                events.append((tag[0], tag[1], t))
                md = {k: list(v) for k, v in md.items()}
                if tag[0] in ("contact", "bump", "reb"):
                    md[tag[0]][tag[1]] = not md[tag[0]][tag[1]]
                else:  # the new segment, or the new rate-limit state
                    md[tag[0]][tag[1]] = tag[2]
                if tb - t < 1e-15:
                    break
                continue
            y = sol.y[:, -1].copy()
            break
    return P, V, Fk, Acc, events
