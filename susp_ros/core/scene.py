"""What a 3D view of the car shows, as numbers: the one place (``car_view`` node, ``susp bag animate``).

Pure numpy, no ROS.  :func:`car_scene` turns one state of the 8-DOF model
(:mod:`susp_ros.core.model`, ``x = X1..X16``), the road elevation under the
four wheels and the actuator forces into the positions of what is drawn, in
the **car frame**: x forward, y left, z up (ROS REP 103), origin on the road
under the centre of gravity at rest; the frame moves along the road with the
car, ``x_road = speed * t`` (:func:`car_travel`), so a fixed road frame shows
the car driving.

Heights are the model's displacements from static equilibrium added to
display heights at rest (:class:`SceneGeometry`); nothing is scaled, so every
length drawn is the model's:

* body box: centre ``(0, 0, body_height + Z)``, orientation the rotation of
  roll ``phi`` about x, then pitch ``theta`` about y (yaw 0), quaternion
  ``(x, y, z, w)`` of :func:`roll_pitch_quaternion`.  The model's signs
  (``phi`` > 0 left side up, ``theta`` > 0 nose down) are REP 103's roll and
  pitch, so the quaternion is the standard one.
* body attachment of corner i at ``(x_i, y_i, corner_height + zb_i)`` with
  ``zb_i = Z - x_i theta + y_i phi``: the model's (linearised) corner
  displacement, so a suspension line from it to the wheel centre is
  ``corner_height - wheel_radius + s_i`` long (``s_i`` the suspension travel).
  The box is drawn rotated; its corners differ from these points by
  ``O(theta^2)``, below 0.1 mm for the paper's angles.
* wheel centre ``(x_i, y_i, wheel_radius + Z_i)``; road contact
  ``(x_i, y_i, Q_i)``; a tyre line between them is ``wheel_radius + d_i`` long
  (``d_i = Z_i - Q_i`` the tyre deflection).
* seat at ``(xp, -yp, seat_height + Zp)``.
* actuator force arrow from the body attachment up by ``force_scale * F_i``
  (the force on the body, positive up).
* road profile under wheel i from samples ``Q_i(tau)``: the wheel reaches the
  road point of ``tau`` at ``tau``, so in the car frame at time t that point is
  at ``x_i + speed * (tau - t)``: samples from the past lie behind the wheel,
  samples ahead of the clock (the road node publishes ahead) in front.

Corner order everywhere: FL, RL, FR, RR (:func:`~susp_ros.core.model.corner_positions`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from .model import N_STATE, body_point_vector, corner_positions
from .params import Vehicle

__all__ = ["SceneGeometry", "CarScene", "car_scene", "car_travel", "roll_pitch_quaternion", "road_profiles",
           "CORNER_NAMES", "quaternion_matrix", "box_corners", "frame_samples"]

#: corner names in the model's order
CORNER_NAMES = ("fl", "rl", "fr", "rr")

# state indices of the positions (X1..X16: position of DOF j at 2j)
_ZP, _Z, _PHI, _TH, _W0 = 0, 2, 4, 6, 8


@dataclass(frozen=True)
class SceneGeometry:
    """Display sizes and heights at rest (m); they place the model's displacements, never scale them.

    Attributes
    ----------
    wheel_radius : wheel centre above the road at rest
    wheel_width : tyre width
    corner_height : body attachment points above the road at rest
    body_height : centre of the body box above the road at rest
    body_box_height : height of the body box
    overhang : body box length beyond each axle
    body_width_margin : body box width beyond the track (2 W)
    seat_height : seat above the road at rest
    seat_size : edge of the seat cube
    force_scale : arrow length per newton of actuator force [m/N]
    """

    wheel_radius: float = 0.32
    wheel_width: float = 0.22
    corner_height: float = 0.62
    body_height: float = 0.85
    body_box_height: float = 0.45
    overhang: float = 0.8
    body_width_margin: float = 0.25
    seat_height: float = 1.1
    seat_size: float = 0.4
    force_scale: float = 1e-4

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not (np.isfinite(value) and value >= 0.0):
                raise ParameterError(f"scene geometry {name} = {value!r} must be a finite number >= 0")

    def body_size(self, vehicle: Vehicle) -> np.ndarray:
        """Edges (length, width, height) of the body box (m)."""
        return np.array([vehicle.a + vehicle.b + 2.0 * self.overhang, 2.0 * vehicle.w + self.body_width_margin,
                         self.body_box_height])

    def body_centre_x(self, vehicle: Vehicle) -> float:
        """x of the box centre (m): the box spans both axles plus the overhang, so it sits at (a - b) / 2."""
        return 0.5 * (vehicle.a - vehicle.b)


@dataclass(frozen=True)
class CarScene:
    """Everything drawn of the car at one instant, in the car frame (m); corners FL, RL, FR, RR.

    Attributes
    ----------
    t : time (s)
    travel : x of the car frame in the road frame, ``speed * t`` (m)
    body_position : (3,) centre of the body box
    body_quaternion : (4,) body orientation (x, y, z, w)
    body_size : (3,) edges of the body box
    corners : (4, 3) body attachment points
    wheels : (4, 3) wheel centres
    contacts : (4, 3) road points under the wheels
    seat : (3,) seat centre
    forces : (4, 2, 3) actuator force arrows, start and end
    """

    t: float
    travel: float
    body_position: np.ndarray
    body_quaternion: np.ndarray
    body_size: np.ndarray
    corners: np.ndarray
    wheels: np.ndarray
    contacts: np.ndarray
    seat: np.ndarray
    forces: np.ndarray


def roll_pitch_quaternion(roll: float, pitch: float) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of roll about x followed by pitch about y (yaw 0): ``q = q_y(pitch) q_x(roll)``."""
    cr, sr = np.cos(0.5 * roll), np.sin(0.5 * roll)
    cp, sp = np.cos(0.5 * pitch), np.sin(0.5 * pitch)
    return np.array([sr * cp, cr * sp, -sr * sp, cr * cp])


def car_travel(t: float, speed: float) -> float:
    """x of the car frame along the road at time ``t``: ``speed * t`` (m)."""
    return float(speed) * float(t)


def car_scene(vehicle: Vehicle, x: np.ndarray, road: np.ndarray, force: np.ndarray, t: float, speed: float,
              geometry: SceneGeometry | None = None) -> CarScene:
    """The scene of one state (see the module docstring).

    Parameters
    ----------
    vehicle : the vehicle (geometry a, b, w, xp, yp)
    x : (16,) state X1..X16 (m, m/s, rad, rad/s)
    road : (4,) road elevation Q_i under the wheels (m)
    force : (4,) actuator forces F_i (N), positive pushing the body up
    t : time (s)
    speed : forward speed (m/s)
    geometry : display heights and sizes (default :class:`SceneGeometry`)

    Raises
    ------
    ParameterError
        If an array has the wrong shape.
    """
    g = geometry or SceneGeometry()
    x = np.asarray(x, dtype=float)
    road = np.asarray(road, dtype=float)
    force = np.asarray(force, dtype=float)
    if x.shape != (N_STATE,) or road.shape != (4,) or force.shape != (4,):
        raise ParameterError(f"car_scene: state (16,), road (4,) and force (4,) expected, got "
                             f"{x.shape}, {road.shape}, {force.shape}")
    q = x[0::2]  # DOF positions Zp, Z, phi, theta, Z1..Z4
    xy = corner_positions(vehicle)
    zb = np.array([body_point_vector(cx, cy) @ q for cx, cy in xy])
    wheel_z = x[_W0::2][:4]
    corners = np.column_stack([xy, g.corner_height + zb])
    wheels = np.column_stack([xy, g.wheel_radius + wheel_z])
    contacts = np.column_stack([xy, road])
    tips = corners.copy()
    tips[:, 2] += g.force_scale * force
    return CarScene(
        t=float(t), travel=car_travel(t, speed),
        body_position=np.array([g.body_centre_x(vehicle), 0.0, g.body_height + x[_Z]]),
        body_quaternion=roll_pitch_quaternion(x[_PHI], x[_TH]),
        body_size=g.body_size(vehicle), corners=corners, wheels=wheels, contacts=contacts,
        seat=np.array([vehicle.xp, -vehicle.yp, g.seat_height + x[_ZP]]),
        forces=np.stack([corners, tips], axis=1))


def road_profiles(vehicle: Vehicle, times: np.ndarray, elevation: np.ndarray, t: float, speed: float,
                  behind: float, ahead: float) -> list[np.ndarray]:
    """Road points under each wheel from road samples, in the car frame at time ``t`` (m).

    Parameters
    ----------
    times : (n,) sample times tau (s), increasing
    elevation : (n, 4) Q_i(tau) (m)
    t : time of the scene (s)
    speed : forward speed (m/s)
    behind, ahead : how far behind and ahead of each wheel to draw (m); samples not received yet are missing

    Returns
    -------
    Four (m, 3) arrays of points ``(x_i + speed (tau - t), y_i, Q_i(tau))`` in the order of the samples
    (increasing tau: from behind the wheel to ahead of it).
    """
    times = np.asarray(times, dtype=float).reshape(-1)
    elevation = np.asarray(elevation, dtype=float).reshape(times.size, 4)
    dx = float(speed) * (times - float(t))
    keep = (dx >= -float(behind)) & (dx <= float(ahead))
    out = []
    for (cx, cy), qi in zip(corner_positions(vehicle), elevation.T, strict=True):
        d = dx[keep]
        out.append(np.column_stack([cx + d, np.full(d.size, cy), qi[keep]]))
    return out


def quaternion_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(v) for v in q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


#: the eight corners of a unit box, signs of (x, y, z): index bit 2 = x, bit 1 = y, bit 0 = z
_BOX = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)


def box_corners(scene: CarScene) -> np.ndarray:
    """(8, 3) corners of the posed body box in the car frame; row ``4 bx + 2 by + bz`` has sign bits (x, y, z)."""
    local = 0.5 * _BOX * scene.body_size
    return local @ quaternion_matrix(scene.body_quaternion).T + scene.body_position


def frame_samples(t: np.ndarray, fps: float, end: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Frame times ``k / fps`` (k = 0 .. floor(end fps)) and, for each, the sample of ``t`` it shows.

    Parameters
    ----------
    t : (n,) sample times (s), increasing, from 0
    fps : frames per second of sim time
    end : last time to show (s); default ``t[-1]``.  Beyond ``t[-1]`` a frame shows the last sample
        (a shorter episode beside a longer one stands still at its end)

    Returns
    -------
    times : (K,) frame times (s)
    index : (K,) index into ``t`` of the sample nearest to each frame time
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    if t.size == 0 or not (np.isfinite(fps) and fps > 0):
        raise ParameterError(f"fps = {fps!r} must be a number > 0" if t.size else "no samples to show")
    end = float(t[-1] if end is None else end)
    n = int(np.floor(end * fps + 1e-9)) + 1
    times = np.arange(n) / float(fps)
    right = np.clip(np.searchsorted(t, times), 0, t.size - 1)
    left = np.clip(right - 1, 0, t.size - 1)
    index = np.where(np.abs(t[left] - times) <= np.abs(t[right] - times), left, right)
    return times, index
