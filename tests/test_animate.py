"""``susp bag animate``: the frame data (frame k shows the sample at t = k / fps) and the GIF it writes.

Oracles: the sample grid itself (at 1 kHz, frame k at 10 fps is sample 100 k) and the state put in
the bag; the GIF is read back by Pillow (its frame count), not inspected pixel by pixel.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from susp_ros.animate import Track, animation_frames
from susp_ros.core.scene import SceneGeometry, frame_samples

G = SceneGeometry()


def _track(duration: float, seed: int, fs: float = 1000.0) -> Track:
    rng = np.random.default_rng(seed)
    n = int(round(duration * fs)) + 1
    x = rng.normal(0.0, 0.01, (n, 16))
    return Track(label=f"t{seed}", t=np.arange(n) / fs, x=x, q=rng.normal(0, 0.01, (n, 4)),
                 f=rng.normal(0, 100.0, (n, 4)), seat_acc=rng.normal(0, 1, n))


def test_frame_k_shows_the_state_at_time_k_over_fps() -> None:
    long, short = _track(2.0, 1), _track(1.0, 2)
    fr = animation_frames([long, short], fps=10.0)
    assert len(fr.times) == 21  # 0, 0.1, ..., 2.0 s
    assert np.allclose(fr.times, np.arange(21) / 10.0, rtol=0, atol=1e-15)
    assert fr.index[0].tolist() == [100 * k for k in range(21)]
    # the shorter episode stands still at its end
    assert fr.index[1].tolist() == [100 * k for k in range(11)] + [1000] * 10
    for k in range(21):
        i = fr.index[0][k]
        s = fr.scenes[0][k]
        assert long.t[i] == pytest.approx(k / 10.0, abs=1e-12)
        assert s.body_position[2] - G.body_height == pytest.approx(long.x[i, 2], abs=1e-15)
        assert (s.wheels[:, 2] - G.wheel_radius).tolist() == pytest.approx(long.x[i, 8::2].tolist(), abs=1e-15)
        assert s.t == long.t[i]
    assert fr.scenes[1][-1].body_position[2] - G.body_height == pytest.approx(short.x[-1, 2], abs=1e-15)
    assert len(animation_frames([long, short], fps=10.0, end=0.55).times) == 6  # 0 .. 0.5 s
    big = animation_frames([long], fps=10.0, exaggerate=5.0)  # the drawing's vertical scale
    assert big.scenes[0][3].body_position[2] - G.body_height == pytest.approx(5.0 * long.x[300, 2], abs=1e-15)


def test_frame_samples_pick_the_nearest_sample() -> None:
    t = np.arange(1001) / 1000.0
    times, idx = frame_samples(t, 7.0)
    assert len(times) == 8  # floor(1.0 * 7) + 1
    assert np.all(np.abs(t[idx] - times) <= 0.5e-3 + 1e-12)


def _write_bag(path: Path, track: Track, episode: int) -> None:
    from rclpy.serialization import serialize_message
    from susp_interfaces.msg import VehicleState

    from susp_ros.bag.writer import BagWriter

    w = BagWriter(path)
    w.add_topic("/vehicle_state", "susp_interfaces/msg/VehicleState")
    for k, tk in enumerate(track.t):
        m = VehicleState()
        m.header.stamp.sec, m.header.stamp.nanosec = int(tk), int(round((tk - int(tk)) * 1e9))
        m.episode_id, m.step = episode, k
        m.x = track.x[k].tolist()
        m.road_elevation = track.q[k].tolist()
        m.actuator_force = track.f[k].tolist()
        m.seat_acceleration = float(track.seat_acc[k])
        w.write("/vehicle_state", serialize_message(m), int(round(tk * 1e9)))
    w.close()


def test_susp_bag_animate_writes_one_frame_per_time_step(tmp_path: Path) -> None:
    from PIL import Image

    from susp_ros.animate import track_from_bag
    from susp_ros.cli import main

    a, b = _track(1.0, 3), _track(0.6, 4)
    _write_bag(tmp_path / "a.mcap", a, 1)
    _write_bag(tmp_path / "b.mcap", b, 2)
    back = track_from_bag(tmp_path / "a.mcap")
    assert np.array_equal(back.x, a.x) and np.allclose(back.t, a.t, rtol=0, atol=1e-12)
    out = tmp_path / "anim.gif"
    assert main(["bag", "animate", str(tmp_path / "a.mcap"), str(tmp_path / "b.mcap"), "-o", str(out),
                 "--fps", "10", "--dpi", "30"]) == 0
    with Image.open(out) as im:
        assert im.n_frames == 11
        assert im.size[0] > im.size[1] > 0
    assert main(["bag", "animate", str(tmp_path / "a.mcap"), "-o", str(tmp_path / "anim.png")]) == 2
