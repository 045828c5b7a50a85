"""Recorded episodes back to arrays: states for the core's metrics, signals for the plots.

:func:`load_states` decodes an episode's ``/vehicle_state`` messages into
the arrays ``metrics_from_states`` takes (``x`` from the ``x`` field, ``q``
from ``road_elevation``, ``f`` from ``actuator_force``, ``fc`` from
``element_force``) and into the output signals of
:data:`susp_ros.core.model.OUTPUT_NAMES` (for
``susp_ros.plots.plot_time_histories``).  :func:`bag_metrics` recomputes an
episode's metrics with the core from its bag, with the car's elements the bag's
trial record says the episode simulated.
"""
from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import BagError
from ..topics import TOPIC_STATE, absolute
from .reader import BagReader

__all__ = ["STATE_TOPIC", "SCALAR_SIGNALS", "CORNER_SIGNALS", "EpisodeStates", "load_states", "bag_metrics",
           "select_trial"]

#: the topic the states are read from (absolute, as bags store it)
STATE_TOPIC = absolute(TOPIC_STATE)
STATE_TYPE = "susp_interfaces/msg/VehicleState"

#: OUTPUT_NAMES signal -> VehicleState scalar field
SCALAR_SIGNALS: dict[str, str] = {
    "seat_disp": "seat_displacement", "seat_vel": "seat_velocity", "seat_acc": "seat_acceleration",
    "seat_jerk": "seat_jerk", "body_disp": "body_displacement", "body_vel": "body_velocity",
    "body_acc": "body_acceleration", "body_jerk": "body_jerk", "roll": "roll", "roll_rate": "roll_rate",
    "roll_acc": "roll_acceleration", "pitch": "pitch", "pitch_rate": "pitch_rate",
    "pitch_acc": "pitch_acceleration",
}
#: OUTPUT_NAMES prefix (``<prefix>_1`` .. ``_4``) -> VehicleState float64[4] field
CORNER_SIGNALS: dict[str, str] = {
    "wheel_disp": "wheel_displacement", "wheel_vel": "wheel_velocity", "travel": "suspension_travel",
    "tyre_defl": "tyre_deflection", "road": "road_elevation", "force": "actuator_force",
}


@dataclass
class EpisodeStates:
    """One episode's recorded states, sorted by plant step.

    Attributes:
        episode_id: Episode id.
        t: (N,) sim times (s).
        steps: (N,) plant step indices.
        x: (N, 16) states;  q: (N, 4) road elevations (m);  f: (N, 4) actuator forces (N);
        fc: (N, 4) the nonlinear suspension elements' forces (N; zero for the linear car).
        signals: OUTPUT_NAMES signal -> (N,) array, as recorded.
    """

    episode_id: int
    t: np.ndarray
    steps: np.ndarray
    x: np.ndarray
    q: np.ndarray
    f: np.ndarray
    signals: dict[str, np.ndarray]
    fc: np.ndarray | None = None

    @property
    def fs(self) -> float:
        """Sample rate (Hz) from the stamps and step indices."""
        span = float(self.t[-1] - self.t[0])
        if len(self.t) < 2 or span <= 0:
            raise ValueError("fewer than two distinct stamps")
        return float(self.steps[-1] - self.steps[0]) / span


def _decode(reader: BagReader, topic: str) -> dict[int, list[Any]]:
    """VehicleState messages of the bag grouped by episode id."""
    from rclpy.serialization import deserialize_message

    from .typesupport import import_message_type

    info = reader.topics.get(topic)
    if info is None:
        raise BagError(f"bag {reader.path} has no {topic} topic: nothing to compute from")
    cls = import_message_type(info.type_name or STATE_TYPE)
    by_episode: dict[int, list[Any]] = {}
    for m in reader.messages([topic]):
        try:
            msg = deserialize_message(m.data, cls)
        except Exception as exc:  # noqa: BLE001 - a garbled message: name the bag
            raise BagError(f"bag {reader.path}: a {topic} message does not decode ({exc})") from None
        by_episode.setdefault(int(getattr(msg, "episode_id", 0)), []).append(msg)
    return by_episode


def _pick(reader: BagReader, by_episode: Mapping[int, list[Any]], episode: int | None) -> int:
    if episode is not None:
        if episode not in by_episode:
            raise BagError(f"bag {reader.path} has no episode {episode} (episodes: {sorted(by_episode)})")
        return episode
    if len(by_episode) != 1:
        raise BagError(f"bag {reader.path} holds episodes {sorted(by_episode)}; choose one with --episode")
    return next(iter(by_episode))


def load_states(reader: BagReader, *, episode: int | None = None, topic: str = STATE_TOPIC,
                last_step: int | None = None) -> EpisodeStates:
    """Arrays of one episode's ``/vehicle_state`` messages.

    Args:
        reader: Open bag.
        episode: Episode id (default: the only one in the bag).
        topic: State topic.
        last_step: If given, the episode must cover steps 0 .. ``last_step``.

    Raises:
        BagError: No state topic or episode, several episodes and none chosen,
            or samples missing (steps not consecutive, or not from 0 to ``last_step``).
    """
    by_episode = _decode(reader, topic)
    if not by_episode:
        raise BagError(f"bag {reader.path}: {topic} has no messages")
    eid = _pick(reader, by_episode, episode)
    msgs = {int(m.step): m for m in by_episode[eid]}  # a repeated step keeps the last copy
    steps = np.array(sorted(msgs), dtype=np.int64)
    if steps.size < 2:
        raise BagError(f"bag {reader.path}: episode {eid} has {steps.size} {topic} sample(s); need at least 2")
    gaps = int(steps[-1] - steps[0] + 1 - steps.size)
    if gaps:
        raise BagError(f"bag {reader.path}: episode {eid} misses {gaps} {topic} sample(s) between steps "
                       f"{int(steps[0])} and {int(steps[-1])}")
    if last_step is not None and (int(steps[0]) != 0 or int(steps[-1]) != last_step):
        raise BagError(f"bag {reader.path}: episode {eid} has {topic} steps {int(steps[0])}..{int(steps[-1])} "
                       f"of 0..{last_step}: the recording is incomplete (recorder matched late or was "
                       "stopped early), metrics from it would be wrong")
    ordered = [msgs[int(k)] for k in steps]
    t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in ordered])
    x = np.array([np.asarray(m.x, dtype=float) for m in ordered])
    signals: dict[str, np.ndarray] = {}
    for name, fld in SCALAR_SIGNALS.items():
        signals[name] = np.array([float(getattr(m, fld)) for m in ordered])
    for prefix, fld in CORNER_SIGNALS.items():
        arr = np.array([np.asarray(getattr(m, fld), dtype=float) for m in ordered])
        for i in range(4):
            signals[f"{prefix}_{i + 1}"] = arr[:, i]
    q = np.stack([signals[f"road_{i}"] for i in range(1, 5)], axis=1)
    f = np.stack([signals[f"force_{i}"] for i in range(1, 5)], axis=1)
    fc = np.array([np.asarray(getattr(m, "element_force", np.zeros(4)), dtype=float) for m in ordered])
    return EpisodeStates(episode_id=eid, t=t, steps=steps, x=x, q=q, f=f, signals=signals, fc=fc)


def select_trial(reader: BagReader, episode_id: int) -> dict[str, Any] | None:
    """The trial record of ``episode_id`` (the last one if repeated), or None."""
    found = [tr for tr in reader.trials() if int(tr.get("episode_id", -1)) == episode_id]
    return found[-1] if found else None


def bag_metrics(path: str | os.PathLike[str], *, episode: int | None = None, design: str | None = None,
                mode: str | None = None, params_files: Sequence[str | os.PathLike[str]] = ()) -> dict[str, Any]:
    """Recompute an episode's metrics from its bag with ``metrics_from_states``.

    Design and mode come from the bag's trial record unless given; the sample
    rate from the stamps; vehicle, road and limits from the record's
    ``params`` and ``params_files`` (defaults otherwise); the nonlinear car's
    elements from the record's ``car`` (the episode result's: the bag's own
    record, whatever the files say), or in a bag without it from the
    ``vehicle.<option>`` keys of its ``params`` (every element off otherwise).

    Returns:
        The ``susp eval --json`` dict (plus ``design_name``).

    Raises:
        BagError: The bag cannot be read, lacks states, or has no design / mode
            and none was given.
    """
    from ..config import episode_config_from_flat
    from ..core.evaluate import metrics_from_states
    from ..core.nonlinear import car_options_from_mapping, car_options_from_record
    from ..core.params import Design, load_design, load_params_file
    from ..errors import SuspError

    with BagReader(path) as reader:
        st = load_states(reader, episode=episode)
        trial = select_trial(reader, st.episode_id) or {}
        if isinstance(trial.get("steps"), int) and trial["steps"] > 0:
            st = load_states(reader, episode=st.episode_id, last_step=int(trial["steps"]))
        elif int(st.steps[0]) != 0:
            raise BagError(f"bag {reader.path}: episode {st.episode_id} starts at step {int(st.steps[0])}, not 0: "
                           "the recording is incomplete")
        where = reader.path
    if design is not None:
        des, label = load_design(design)
    elif isinstance(trial.get("design"), dict):
        des, label = Design(**{k: float(v) for k, v in trial["design"].items()}), f"{Path(where).name}"
    else:
        raise BagError(f"bag {where}: episode {st.episode_id} has no trial record with a design; "
                       "give one with --design")
    mode = mode or trial.get("mode") or None
    if mode not in ("passive", "active"):
        raise BagError(f"bag {where}: episode {st.episode_id}: no mode recorded; give --mode passive|active")
    flat: dict[str, Any] = dict(trial.get("params") or {})
    for pf in params_files:
        flat.update(load_params_file(Path(pf)))
    flat.pop("mode", None)
    try:
        fs = st.fs
    except ValueError as exc:
        raise BagError(f"bag {where}: episode {st.episode_id}: cannot tell the sample rate ({exc})") from None
    duration = (st.t.size - 1) / fs
    try:
        car = trial.get("car")
        options = car_options_from_record(car) if isinstance(car, dict) else \
            car_options_from_mapping(dict(trial.get("params") or {}))
    except SuspError as exc:
        raise BagError(f"bag {where}: episode {st.episode_id}: the car's elements recorded cannot be used "
                       f"({exc})") from None
    cfg = episode_config_from_flat({k: v for k, v in flat.items() if not k.startswith("design.")},
                                   mode=mode, fs=fs, controller_rate=fs, duration=duration, options=options)
    return {**metrics_from_states(des, cfg, st.x, st.q, st.f, st.fc), "design_name": label}
