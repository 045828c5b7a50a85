"""``susp bag animate``: side and rear views of the car over the road, one or two episodes side by side.

The frame data is a pure function (:func:`animation_frames`): frame k is at sim time ``k / fps`` and
shows, for each episode, its recorded sample nearest to that time, drawn with the car view's
geometry (:func:`susp_ros.core.scene.car_scene`, the same numbers the ``car_view`` node publishes).
Drawing is matplotlib's animation, written by Pillow (GIF) or by ffmpeg (MP4, where ffmpeg exists).
"""
from __future__ import annotations

import os
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .core.params import Vehicle
from .core.scene import CarScene, SceneGeometry, box_corners, car_scene, frame_samples, road_profiles
from .errors import ConfigError

__all__ = ["Track", "Frames", "animation_frames", "write_animation", "track_from_bag"]


@dataclass(frozen=True)
class Track:
    """One recorded episode to animate: sample times (N,), states (N, 16), road (N, 4), forces (N, 4),
    seat acceleration (N,), forward speed (m/s) and a label."""

    label: str
    t: np.ndarray
    x: np.ndarray
    q: np.ndarray
    f: np.ndarray
    seat_acc: np.ndarray
    speed: float = 20.0


@dataclass(frozen=True)
class Frames:
    """What every frame shows: ``times`` (K,), per track the sample ``index`` (K,) and the ``scenes`` (K)."""

    times: np.ndarray
    index: list[np.ndarray]
    scenes: list[list[CarScene]]


def animation_frames(tracks: Sequence[Track], fps: float, vehicle: Vehicle | None = None,
                     geometry: SceneGeometry | None = None, exaggerate: float = 1.0,
                     end: float | None = None) -> Frames:
    """Frame k at time ``k / fps`` up to the longest track's end (or ``end``); each track's sample nearest to it.

    ``exaggerate`` multiplies every displacement and angle of the state and the road (the drawing's
    vertical scale: centimetres on a car of metres); 1 draws them as they are.
    """
    v = vehicle or Vehicle()
    if not tracks:
        raise ConfigError("nothing to animate: no track")
    if not (np.isfinite(exaggerate) and exaggerate > 0):
        raise ConfigError(f"exaggerate = {exaggerate!r} must be a number > 0")
    k = float(exaggerate)
    last = max(float(tr.t[-1]) for tr in tracks)
    end = last if end is None else min(float(end), last)
    times = frame_samples(tracks[0].t, fps, end)[0]
    index, scenes = [], []
    for tr in tracks:
        _, idx = frame_samples(tr.t, fps, end)
        index.append(idx)
        scenes.append([car_scene(v, k * tr.x[i], k * tr.q[i], tr.f[i], float(tr.t[i]), tr.speed, geometry)
                       for i in idx])
    return Frames(times=times, index=index, scenes=scenes)


def track_from_bag(path: str | os.PathLike[str], *, episode: int | None = None, speed: float | None = None) -> Track:
    """The states of one bag's episode as a :class:`Track` (speed: given, else the trial's road, else 20 m/s)."""
    from .bag.analysis import load_states
    from .bag.reader import BagReader

    with BagReader(path) as r:
        st = load_states(r, episode=episode)
        trials = r.trials()
        p = r.path
    if speed is None:
        params = next((tr.get("params") for tr in trials if isinstance(tr.get("params"), dict)), None) or {}
        rtype = params.get("road.type", "paper")
        speed = float(params.get(f"road.{rtype}.speed", 20.0))
    label = f"{p.stem} (episode {st.episode_id})"
    design = next((tr.get("design_name") or tr.get("mode") for tr in trials if tr.get("episode_id") == st.episode_id),
                  None)
    if design:
        label = f"{label}: {design}"
    return Track(label=label, t=st.t - st.t[0], x=st.x, q=st.q, f=st.f, seat_acc=st.signals["seat_acc"],
                 speed=float(speed))


def write_animation(tracks: Sequence[Track], out: str | os.PathLike[str], *, fps: float = 10.0, dpi: int = 60,
                    vehicle: Vehicle | None = None, width: float = 4.5, exaggerate: float = 5.0,
                    end: float | None = None) -> tuple[Path, int]:
    """Draw the tracks side by side (side view, rear view; seat acceleration below) into ``out``.

    ``.gif`` is written with Pillow, ``.mp4`` with ffmpeg (a ConfigError where there is none).
    Returns the file and the number of frames.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

    out = Path(out)
    if out.suffix.lower() == ".mp4":
        if shutil.which("ffmpeg") is None:
            raise ConfigError(f"{out}: MP4 needs ffmpeg, which is not installed here; write a .gif")
        writer: object = FFMpegWriter(fps=fps)  # type: ignore[arg-type] # a float fps works; stubs say int
    elif out.suffix.lower() == ".gif":
        writer = PillowWriter(fps=fps)  # type: ignore[arg-type] # a float fps works; stubs say int
    else:
        raise ConfigError(f"{out}: write a .gif (Pillow) or an .mp4 (ffmpeg)")
    v = vehicle or Vehicle()
    g = SceneGeometry()
    fr = animation_frames(tracks, fps, v, g, exaggerate, end)
    n = len(tracks)
    fig = plt.figure(figsize=(width * n, 3.6), dpi=dpi)
    grid = fig.add_gridspec(2, 2 * n, height_ratios=[1.2, 1.0], width_ratios=[2.2, 1.0] * n)
    side = [fig.add_subplot(grid[0, 2 * j]) for j in range(n)]
    rear = [fig.add_subplot(grid[0, 2 * j + 1]) for j in range(n)]
    acc = fig.add_subplot(grid[1, :])
    fig.suptitle(f"heights and angles x{exaggerate:g}; t = k / {fps:g} s", fontsize=7)
    length = v.a + v.b + 2 * g.overhang
    artists: list[dict[str, object]] = []
    for j, tr in enumerate(tracks):
        ax = side[j]
        ax.set_xlim(-0.5 * length - 0.3, 0.5 * length + 0.3)
        ax.set_ylim(-0.45, 1.65)
        ax.set_aspect("equal")
        ax.set_title(tr.label, fontsize=8)
        ax.set_xlabel("x (m), side view", fontsize=7)
        ax.tick_params(labelsize=6)
        ra = rear[j]
        ra.set_xlim(-v.w - 0.5, v.w + 0.5)
        ra.set_ylim(-0.45, 1.65)
        ra.set_aspect("equal")
        ra.set_xlabel("y (m), rear view", fontsize=7)
        ra.tick_params(labelsize=6)
        artists.append({
            "road": ax.plot([], [], color="saddlebrown", lw=1.5)[0],
            "body": ax.fill([], [], color="royalblue", alpha=0.5)[0],
            "wheels": [ax.add_patch(plt.Circle((0, 0), g.wheel_radius, color="0.15", alpha=0.8)) for _ in range(2)],
            "susp": ax.plot([], [], color="green", lw=2)[0],
            "seat": ax.plot([], [], "s", color="orange", ms=6)[0],
            "rbody": ra.fill([], [], color="royalblue", alpha=0.5)[0],
            "rwheels": ra.plot([], [], "s", color="0.15", ms=10)[0],
            "rroad": ra.plot([], [], color="saddlebrown", lw=1.5)[0],
            "rsusp": ra.plot([], [], color="green", lw=2)[0],
        })
        acc.plot(tr.t, tr.seat_acc, lw=0.8, label=tr.label)
    acc.set_xlim(0.0, max(float(fr.times[-1]), 1e-3))
    acc.set_xlabel("t (s)", fontsize=7)
    acc.set_ylabel("seat acc (m/s^2)", fontsize=7)
    acc.tick_params(labelsize=6)
    acc.legend(fontsize=6, loc="upper right")
    cursor = acc.axvline(0.0, color="k", lw=0.8)
    fig.tight_layout(pad=0.4)
    left, rear_ix = [0, 1], [1, 3]  # FL, RL for the side view; RL, RR seen from behind

    def draw(k: int) -> list[Any]:
        cursor.set_xdata([fr.times[k], fr.times[k]])
        for j, tr in enumerate(tracks):
            s = fr.scenes[j][k]
            a = artists[j]
            box = box_corners(s)
            side_face = box[[4 * bx + 2 + bz for bx, bz in ((0, 0), (1, 0), (1, 1), (0, 1))]]  # y > 0 face
            a["body"].set_xy(side_face[:, [0, 2]])  # type: ignore[attr-defined]
            for w, i in zip(a["wheels"], left, strict=True):  # type: ignore[call-overload]
                w.center = (s.wheels[i, 0], s.wheels[i, 2])
            a["susp"].set_data(*_segments(s.corners[left][:, [0, 2]], s.wheels[left][:, [0, 2]]))  # type: ignore
            prof = road_profiles(v, tr.t, exaggerate * tr.q, s.t, tr.speed, 40.0, 40.0)[0]
            a["road"].set_data(prof[:, 0], prof[:, 2])  # type: ignore[attr-defined]
            a["seat"].set_data([s.seat[0]], [s.seat[2]])  # type: ignore[attr-defined]
            back = box[[2 * by + bz for by, bz in ((0, 0), (1, 0), (1, 1), (0, 1))]]  # x < 0 face
            a["rbody"].set_xy(back[:, [1, 2]])  # type: ignore[attr-defined]
            a["rwheels"].set_data(s.wheels[rear_ix, 1], s.wheels[rear_ix, 2])  # type: ignore[attr-defined]
            a["rroad"].set_data(s.contacts[rear_ix, 1], s.contacts[rear_ix, 2])  # type: ignore[attr-defined]
            a["rsusp"].set_data(*_segments(s.corners[rear_ix][:, [1, 2]],  # type: ignore[attr-defined]
                                           s.wheels[rear_ix][:, [1, 2]]))
        return []

    out.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(writer, PillowWriter):
        # blitted by hand: the axes, ticks and traces are drawn once, each frame redraws only the car;
        # matplotlib's save() redraws the whole figure three times per frame (about 10 times slower)
        moving = [cursor] + [x for a in artists for v in a.values() for x in (v if isinstance(v, list) else [v])]
        for m in moving:
            m.set_animated(True)  # type: ignore[attr-defined]
        canvas = fig.canvas
        canvas.draw()
        background = canvas.copy_from_bbox(fig.bbox)  # type: ignore[attr-defined]
        images = []
        from PIL import Image

        for k in range(len(fr.times)):
            canvas.restore_region(background)  # type: ignore[attr-defined]
            draw(k)
            for m in moving:
                fig.draw_artist(m)  # type: ignore[arg-type]
            rgba = np.asarray(canvas.buffer_rgba())  # type: ignore[attr-defined]
            images.append(Image.fromarray(rgba[..., :3].copy()).quantize(colors=64))
        images[0].save(out, save_all=True, append_images=images[1:], duration=int(round(1000.0 / fps)), loop=0,
                       optimize=False, disposal=1)
    else:
        anim = FuncAnimation(fig, draw, frames=len(fr.times), blit=False)
        anim.save(str(out), writer=writer, dpi=dpi)  # type: ignore[arg-type]
    plt.close(fig)
    return out, len(fr.times)


def _segments(a: np.ndarray, b: np.ndarray) -> tuple[list[float], list[float]]:
    """Lines a[i] -> b[i] as one polyline broken by NaNs."""
    xs: list[float] = []
    ys: list[float] = []
    for p, q in zip(a, b, strict=True):
        xs += [float(p[0]), float(q[0]), float("nan")]
        ys += [float(p[1]), float(q[1]), float("nan")]
    return xs, ys
