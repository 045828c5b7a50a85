"""Episode configuration from command-line arguments and ROS parameter files (no ROS imports)."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .core.lqr import WEIGHT_GROUPS, log_weights
from .core.params import load_params_file, vehicle_from_mapping
from .core.road import road_from_flat  # re-exported: the road registry's
from .errors import ConfigError

if TYPE_CHECKING:  # core.evaluate (the batch evaluator) is imported where an EpisodeConfig is built:
    from .core.evaluate import EpisodeConfig  # the road node, which needs only road_from_flat, never loads it

__all__ = ["add_episode_arguments", "episode_config_from_args", "episode_config_from_flat", "config_dir",
           "road_from_flat", "add_controller_arguments", "controller_from_args"]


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


def add_episode_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments shared by ``eval``, ``sim`` and ``optimize``."""
    p.add_argument("--mode", choices=("passive", "active"), default=None,
                   help="passive (no actuator) or active (LQR); default: from the design name, else passive")
    p.add_argument("--duration", type=float, default=10.0, help="episode duration (s), default 10")
    p.add_argument("--rate", type=float, default=1000.0, help="plant rate (Hz), default 1000")
    p.add_argument("--controller-rate", type=float, default=None,
                   help="LQR update rate (Hz), dividing the plant rate; default: the plant rate")
    p.add_argument("--force-limit", type=float, default=None, help="actuator force limit (N), default none")
    p.add_argument("--params-file", action="append", default=[], metavar="YAML",
                   help="ROS parameter file(s) with vehicle.*, road.*, lqr.* keys (may repeat)")
    add_controller_arguments(p)


def add_controller_arguments(p: argparse.ArgumentParser) -> None:
    """``--controller NAME`` and repeatable ``--controller-param KEY=VALUE`` (``eval`` and ``sim``)."""
    from .core.control import LAWS
    p.add_argument("--controller", choices=LAWS, default=None,
                   help="control law of the active episode (implies --mode active; default lqr)")
    p.add_argument("--controller-param", action="append", default=[], metavar="KEY=VALUE",
                   help="a parameter of the law, e.g. c_sky=3000 (N s/m; may repeat; see docs/core.md)")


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


#: node-level parameters that may appear in a shared parameter file; the CLI takes them from its flags
NODE_KEYS = frozenset({
    "rate", "duration", "mode", "lockstep", "realtime", "rate_factor", "force_limit", "alpha", "input_timeout",
    "reset_timeout", "result_timeout", "feedback_period", "clock_period", "qos_depth", "reset_nodes", "lookahead",
    "check_design", "progress_period", "block", "controller_rate", "chunk",
})


def episode_config_from_flat(flat: dict[str, Any], **kw: Any) -> EpisodeConfig:
    """Build an :class:`EpisodeConfig` from flattened ``vehicle.* road.* lqr.*`` parameters."""
    from .core.evaluate import EpisodeConfig

    known = ("vehicle.", "road.", "lqr.", "design.", "use_sim_time")
    for k in flat:
        if k in NODE_KEYS:
            continue  # settings of the nodes (plant rate, controller limit ...) given by the CLI flags here
        if not k.startswith(known) and k not in kw:
            raise ConfigError(f"unknown parameter {k!r}; expected vehicle.*, road.*, lqr.* or design.* keys")
    vehicle = vehicle_from_mapping({k: v for k, v in flat.items() if k.startswith("vehicle.")})
    road = road_from_flat(flat, vehicle.a, vehicle.b) if any(k.startswith("road.") for k in flat) else None
    lqr = {k[4:]: v for k, v in flat.items() if k.startswith("lqr.")}
    r = lqr.pop("r", 1.0)  # validated by EpisodeConfig (core.rules, the nodes' words)
    groups = {k[len("log_weight."):]: v for k, v in lqr.items() if k.startswith("log_weight.")}
    other = sorted(set(lqr) - {"log_weight." + g for g in groups})
    if other:
        raise ConfigError(f"unknown parameter 'lqr.{other[0]}'; valid: lqr.r, "
                          + ", ".join("lqr.log_weight." + g for g in WEIGHT_GROUPS))
    return EpisodeConfig(vehicle=vehicle, road=road, lqr_log_weights=tuple(log_weights(groups)), lqr_r=r, **kw)


def episode_config_from_args(args: argparse.Namespace) -> EpisodeConfig:
    flat: dict[str, Any] = {}
    for f in args.params_file:
        flat.update(load_params_file(f))
    law, given = controller_from_args(args)
    mode = args.mode or ("active" if law or "active" in str(getattr(args, "design", "")) else "passive")
    flat.pop("mode", None)
    return episode_config_from_flat(flat, mode=mode, duration=args.duration, fs=args.rate,
                                    controller_rate=args.rate if args.controller_rate is None else args.controller_rate,
                                    force_limit=args.force_limit, controller=law or "lqr",
                                    controller_params=tuple(given.items()))
