"""Episode configuration from command-line arguments and ROS parameter files (no ROS imports)."""
from __future__ import annotations

import argparse
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .core.lqr import WEIGHT_GROUPS, log_weights
from .core.params import load_params_file, vehicle_from_mapping, yaml_loader
from .core.road import road_from_flat  # re-exported: the road registry's
from .errors import ConfigError
from .parameters import ROAD_FLAGS, add_flags, lqr_groups, node_keys

if TYPE_CHECKING:  # core.evaluate (the batch evaluator) is imported where an EpisodeConfig is built:
    from .core.evaluate import EpisodeConfig  # the road node, which needs only road_from_flat, never loads it

__all__ = ["add_episode_arguments", "episode_config_from_args", "episode_config_from_flat", "config_dir",
           "road_from_flat", "add_controller_arguments", "controller_from_args", "add_road_arguments", "road_flat",
           "road_flags_given", "evaluator_episode_config"]


def config_dir() -> Path:
    """Directory of the installed YAML parameter files (share/susp_ros/config), or the source tree's."""
    try:
        from ament_index_python.packages import get_package_share_directory
        p = Path(get_package_share_directory("susp_ros")) / "config"
        if p.is_dir():
            return p
    except Exception:  # not installed / no AMENT_PREFIX_PATH
        pass
    return Path(__file__).resolve().parent.parent / "config"


def add_episode_arguments(p: argparse.ArgumentParser, command: str = "eval") -> None:
    """The episode's arguments of ``eval`` and ``freq``: the table's flags of ``command``
    (:mod:`susp_ros.parameters`) and ``--params-file``."""
    add_flags(p, command)
    p.add_argument("--params-file", action="append", default=[], metavar="YAML",
                   help="ROS parameter file(s) with vehicle.*, road.*, lqr.* keys (may repeat)")


def add_controller_arguments(p: argparse.ArgumentParser, command: str = "eval") -> None:
    """``--controller NAME`` and repeatable ``--controller-param KEY=VALUE`` (``eval`` and ``sim``)."""
    add_flags(p, command, only=("--controller", "--controller-param"))


def add_road_arguments(p: argparse.ArgumentParser, command: str) -> None:
    """The road's flags (``--road``, ``--road-class``, ``--speed``, ``--road-param``; both methods)."""
    add_flags(p, command, only=ROAD_FLAGS)


def road_flags_given(args: argparse.Namespace) -> bool:
    """Whether any road flag was given."""
    return any(getattr(args, f.lstrip("-").replace("-", "_"), None) for f in ROAD_FLAGS)


def road_flat(args: argparse.Namespace, flat: Mapping[str, Any] | None = None,
              default_type: str = "paper") -> dict[str, Any]:
    """``flat`` (a parameter file's keys) with the road flags applied: ``road.type``, ``road.<type>.*``.

    ``--road TYPE`` sets ``road.type``; without it the type is the file's, else ``iso8608`` if
    ``--road-class`` is given, else ``default_type``.  ``--speed`` and ``--road-param KEY=VALUE`` set
    keys of that type, ``--road-class`` the ISO 8608 class.  Values are checked by the road registry
    (:func:`~susp_ros.core.road.road_key_reason`) when the road is built.

    Raises
    ------
    ConfigError
        A malformed ``KEY=VALUE``, or ``--road-class`` with a road type that is not ``iso8608``.
    """
    import yaml

    out = dict(flat or {})
    if not road_flags_given(args):
        return out
    kind = getattr(args, "road", None) or out.get("road.type") or (
        "iso8608" if getattr(args, "road_class", None) else default_type)
    if getattr(args, "road_class", None) and kind != "iso8608":
        raise ConfigError(f"--road-class is a key of the iso8608 road; the road type is {kind!r}")
    out["road.type"] = kind
    if getattr(args, "road_class", None):
        out["road.iso8608.road_class"] = args.road_class
    if getattr(args, "speed", None) is not None:
        out[f"road.{kind}.speed"] = args.speed
    for item in getattr(args, "road_param", None) or []:
        key, sep, val = str(item).partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"--road-param expects KEY=VALUE, got {item!r}")
        value = yaml.load(val, Loader=yaml_loader())  # noqa: S506 - a SafeLoader subclass; as a file reads it
        out[key if key.startswith("road.") else f"road.{kind}.{key}"] = val if value is None else value
    return out


def controller_from_args(args: argparse.Namespace) -> tuple[str | None, dict[str, float]]:
    """(law or None, validated parameters given) from ``--controller`` / ``--controller-param``.

    Raises
    ------
    ConfigError
        A malformed KEY=VALUE, a parameter without ``--controller``, or ``--controller`` with ``--mode passive``.
    ParameterError
        An unknown parameter of the law or a value out of its range.
    """
    from .core.control import law_params

    law = getattr(args, "controller", None)
    given: dict[str, float] = {}
    for item in getattr(args, "controller_param", []) or []:
        key, sep, val = str(item).partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--controller-param expects KEY=VALUE, got {item!r}")
        try:
            given[key.strip()] = float(val)
        except ValueError:
            raise ConfigError(f"--controller-param {key.strip()}: {val!r} is not a number") from None
    if given and law is None:
        raise ConfigError("--controller-param needs --controller NAME")
    if law is not None:
        if getattr(args, "mode", None) == "passive":
            raise ConfigError(f"--controller {law} runs an active episode; drop --mode passive")
        law_params(law, given)  # raises ParameterError naming the bad key or value
    return law, given


def episode_config_from_flat(flat: dict[str, Any], **kw: Any) -> EpisodeConfig:
    """Build an :class:`EpisodeConfig` from flattened ``vehicle.* road.* lqr.*`` parameters."""
    from .core.evaluate import EpisodeConfig

    known = ("vehicle.", "road.", "lqr.", "design.")
    node_level = node_keys()  # settings of the nodes (plant rate, controller law ...): the CLI flags give them
    for k in flat:
        if k in node_level:
            continue
        if not k.startswith(known) and k not in kw:
            raise ConfigError(f"unknown parameter {k!r}; expected vehicle.*, road.*, lqr.* or design.* keys")
    from .core.nonlinear import OPTION_KEYS, car_options_from_mapping

    # the nonlinear car's elements are vehicle.* keys too, but not fields of Vehicle (which refuses them)
    vehicle = vehicle_from_mapping({k: v for k, v in flat.items() if k.startswith("vehicle.") and k not in OPTION_KEYS})
    if "options" not in kw:
        kw["options"] = car_options_from_mapping(flat)
    road = road_from_flat(flat, vehicle.a, vehicle.b) if any(k.startswith("road.") for k in flat) else None
    r = flat.get("lqr.r", 1.0)  # validated by EpisodeConfig (core.rules, the nodes' words)
    groups = lqr_groups(flat)
    other = sorted(k[4:] for k in flat if k.startswith("lqr.") and k not in ("lqr.r", "lqr.actuator_model")
                   and not k.startswith("lqr.log_weight."))
    if other:
        raise ConfigError(f"unknown parameter 'lqr.{other[0]}'; valid: lqr.r, lqr.actuator_model, "
                          + ", ".join("lqr.log_weight." + g for g in WEIGHT_GROUPS))
    if "lqr.actuator_model" in flat:
        kw.setdefault("lqr_actuator_model", flat["lqr.actuator_model"])
    return EpisodeConfig(vehicle=vehicle, road=road, lqr_log_weights=tuple(log_weights(groups)), lqr_r=r, **kw)


def evaluator_episode_config(p: Mapping[str, Any] | None = None, mode: str = "passive",
                             controller: str = "lqr") -> EpisodeConfig:
    """The episode of an ``evaluator`` node whose parameters are ``p`` (the table's defaults updated with
    ``p``): its ``vehicle.*``, ``road.*``, ``lqr.*`` read as a parameter file's, its node-level settings
    (duration, rate, controller_rate, force_limit, alpha) as the flags.  The node and ``susp optimize
    --dask`` (which evaluates without evaluator nodes) build their episode here."""
    from .core.control import force_limit
    from .core.metrics import Limits
    from .parameters import node_specs

    flat = {s.name: s.default for s in node_specs("evaluator")}
    flat.update(p or {})
    return episode_config_from_flat(flat, duration=float(flat["duration"]), fs=float(flat["rate"]), mode=mode,
                                    controller=controller or "lqr", controller_rate=float(flat["controller_rate"]),
                                    force_limit=force_limit(flat["force_limit"]),
                                    limits=Limits(alpha=float(flat["alpha"])))


def _curves_from(flat: dict[str, Any], base: Path) -> dict[str, Any]:
    """A parameter file's keys with its curve files' paths relative to the file's folder."""
    from .core.nonlinear import OPTION_KEYS

    out = dict(flat)
    for k in OPTION_KEYS:
        v = out.get(k)
        if k.endswith(("_curve_front", "_curve_rear")) and isinstance(v, str) and v:
            out[k] = str(base / v)
    return out


def car_option_flags(args: argparse.Namespace) -> dict[str, Any]:
    """``vehicle.<option>`` values of the repeatable ``--car-option KEY=VALUE`` flags (the nonlinear car).

    Raises
    ------
    ConfigError
        A malformed ``KEY=VALUE`` or a key that is not an option of the car
        (:data:`~susp_ros.core.nonlinear.OPTION_KEYS`).
    """
    import yaml

    from .core.nonlinear import OPTION_KEYS

    out: dict[str, Any] = {}
    for item in getattr(args, "car_option", None) or []:
        key, sep, val = str(item).partition("=")
        key = key.strip()
        name = key if key.startswith("vehicle.") else f"vehicle.{key}"
        if not sep or not key:
            raise ConfigError(f"--car-option expects KEY=VALUE, got {item!r}")
        if name not in OPTION_KEYS:
            raise ConfigError(f"--car-option {key!r} is not an option of the car; valid: "
                              + ", ".join(k[len("vehicle."):] for k in OPTION_KEYS))
        value = yaml.load(val, Loader=yaml_loader())  # noqa: S506 - a SafeLoader subclass; as a file reads it
        out[name] = val if value is None else value
    return out


def episode_config_from_args(args: argparse.Namespace) -> EpisodeConfig:
    """The episode of ``susp eval`` / ``freq``: the parameter files, then the flags (road flags too)."""
    flat: dict[str, Any] = {}
    for f in args.params_file:
        flat.update(_curves_from(load_params_file(f), Path(f).parent))
    flat.update(car_option_flags(args))
    spectral = getattr(args, "method", "time") == "spectral"
    flat = road_flat(args, flat, default_type="iso8608" if spectral else "paper")
    law, given = controller_from_args(args)
    mode = args.mode or ("active" if law or "active" in str(getattr(args, "design", "")) else "passive")
    flat.pop("mode", None)
    return episode_config_from_flat(flat, mode=mode, duration=args.duration, fs=args.rate,
                                    controller_rate=args.rate if args.controller_rate is None else args.controller_rate,
                                    force_limit=args.force_limit, controller=law or "lqr",
                                    controller_params=tuple(given.items()))
