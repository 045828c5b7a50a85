"""Process environment for ROS 2 here: localhost discovery, per-run domain ids, child processes.

The project's own scripts and commands keep DDS discovery on this host
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) unless the user chose
otherwise, and give each run its own ``ROS_DOMAIN_ID`` so that parallel runs
do not hear each other.  No ROS import here: usable before rclpy starts.
"""
from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, MutableMapping, Sequence
from pathlib import Path

from .topics import TOPIC_CLOCK

__all__ = ["ros_env", "discovery_defaults", "discovery_profile", "pick_domain_id", "exe_path", "NodeProcess",
           "PACKAGE", "normalize_namespace", "namespace_args"]

PACKAGE = "susp_ros"
#: Fast DDS profile with faster participant announcements (config/fastdds_discovery.xml)
DISCOVERY_PROFILE = "fastdds_discovery.xml"
_PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def discovery_profile(env: Mapping[str, str] | None = None) -> Path | None:
    """Path of the project's Fast DDS discovery profile: installed (share/susp_ros/config) or in the source tree."""
    env = os.environ if env is None else env
    prefixes = [sys.prefix, *[p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]]
    for prefix in prefixes:
        p = Path(prefix, "share", PACKAGE, "config", DISCOVERY_PROFILE)
        if p.is_file():
            return p
    p = Path(__file__).resolve().parent.parent / "config" / DISCOVERY_PROFILE
    return p if p.is_file() else None


def discovery_defaults(env: MutableMapping[str, str]) -> MutableMapping[str, str]:
    """Set the project's discovery defaults in ``env`` (``os.environ`` before rclpy starts, or a child's).

    ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and, for Fast DDS (the Jazzy
    default rmw), ``FASTRTPS_DEFAULT_PROFILES_FILE`` = the discovery profile
    (participants announce every 0.25 s instead of 3 s, so a node graph finds a
    recorder or ``ros2 topic echo`` started before it at once).  Whatever the
    user already set wins.
    """
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rmw = env.get("RMW_IMPLEMENTATION", "")
    if (not rmw or rmw.startswith("rmw_fastrtps")) and not any(env.get(v) for v in _PROFILE_VARS):
        profile = discovery_profile(env)
        if profile is not None:
            env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile)
    return env


def normalize_namespace(ns: str | None) -> str:
    """``"g0"``, ``"/g0/"`` -> ``"/g0"``; ``""``, ``"/"``, None -> ``""`` (the root namespace).

    Raises
    ------
    ConfigError
        If ``ns`` is not a valid ROS namespace.
    """
    s = (ns or "").strip().strip("/")
    if not s:
        return ""
    if not all(re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", part) for part in s.split("/")):
        from .errors import ConfigError
        raise ConfigError(f"namespace {ns!r} is not a valid ROS namespace (letters, digits, _; no leading digit)")
    return "/" + s


def namespace_args(ns: str | None) -> list[str]:
    """ROS arguments (after ``--ros-args``) that put a graph node into namespace ``ns``, own clock included."""
    ns = normalize_namespace(ns)
    if not ns:
        return []
    return ["-r", f"__ns:={ns}", "-r", f"{TOPIC_CLOCK}:={ns}{TOPIC_CLOCK}"]


_PICKED: list[int] = []


def domain_id_range(environ: Mapping[str, str] | None = None) -> range:
    """The domain ids :func:`pick_domain_id` may use: 5..94, or ``SUSP_ROS_DOMAIN_IDS=LO-HI`` (inclusive,
    inside 0..232) so that parallel runs sharing a host (a test suite's workers) take disjoint ids."""
    text = (os.environ if environ is None else environ).get("SUSP_ROS_DOMAIN_IDS", "")
    if not text:
        return range(5, 95)
    lo, sep, hi = text.partition("-")
    if not (sep and lo.strip().isdigit() and hi.strip().isdigit() and int(lo) <= int(hi) <= 232):
        raise ValueError(f"SUSP_ROS_DOMAIN_IDS = {text!r} must be LO-HI with 0 <= LO <= HI <= 232")
    return range(int(lo), int(hi) + 1)


def pick_domain_id() -> int:
    """A domain id (5..94, or :func:`domain_id_range`) from the process id and the clock, never one this
    process used before (while any is left) nor the one in its environment: parallel and successive runs
    don't hear each other."""
    ids = domain_id_range()
    avoid = set(_PICKED)
    if os.environ.get("ROS_DOMAIN_ID", "").isdigit():
        avoid.add(int(os.environ["ROS_DOMAIN_ID"]))
    n = len(ids)
    d = ids[(os.getpid() * 7919 + int(time.time() * 1000)) % n]
    step = 37 if n % 37 else 1  # coprime to n: every id is tried
    for i in range(n):
        c = ids[(d - ids[0] + i * step) % n]
        if c not in avoid:
            d = c
            break
    _PICKED.append(d)
    return d


def ros_env(domain_id: int | None = None, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment for a child ROS process: localhost discovery (:func:`discovery_defaults`), a domain id,
    ament prefix.

    Parameters
    ----------
    domain_id : int, optional
        ROS_DOMAIN_ID to set; default keeps the caller's or picks one.
    base : mapping, optional
        Environment to start from (default ``os.environ``).
    """
    env = dict(os.environ if base is None else base)
    discovery_defaults(env)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    elif "ROS_DOMAIN_ID" not in env:
        env["ROS_DOMAIN_ID"] = str(pick_domain_id())
    prefix = sys.prefix
    paths = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if prefix not in paths and Path(prefix, "share", "ament_index").is_dir():
        env["AMENT_PREFIX_PATH"] = os.pathsep.join([prefix, *paths])
    env.setdefault("PYTHONUNBUFFERED", "1")
    # one BLAS thread per node process: several processes share two cores, and
    # threaded BLAS under contention costs ~3x the CPU (and changes rounding)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.setdefault("NUMBA_NUM_THREADS", "1")
    return env


def exe_path(name: str) -> str:
    """Absolute path of node executable ``name`` as ``ros2 run susp_ros name`` would find it.

    Looks the package prefix up in the ament index (AMENT_PREFIX_PATH) and
    falls back to this interpreter's prefix.
    """
    for prefix in [*os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep), sys.prefix]:
        if not prefix:
            continue
        marker = Path(prefix, "share", "ament_index", "resource_index", "packages", PACKAGE)
        exe = Path(prefix, "lib", PACKAGE, name)
        if marker.exists() and exe.exists():
            return str(exe)
    found = shutil.which(name)
    if found:
        return found
    raise FileNotFoundError(f"no executable {name!r} of package {PACKAGE} under any ament prefix; run 'make setup'")


def _die_with_parent() -> None:
    """In the child: get SIGTERM when the parent dies (Linux prctl PR_SET_PDEATHSIG), so no orphans."""
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG = 1
    except OSError:
        pass


class NodeProcess:
    """A node executable run as a child process in its own process group.

    Parameters
    ----------
    name : str
        Executable name under ``lib/susp_ros``.
    args : sequence of str
        Extra arguments (e.g. ``--ros-args -p x:=1``).
    env : mapping
        Environment (see :func:`ros_env`).
    log : path, optional
        File receiving stdout and stderr (default: inherit).
    nice : int, optional
        Niceness increment of the child (0: as this process).
    argv : sequence of str, optional
        A whole command line to run instead of the executable ``name`` (a third-party
        node, e.g. ``python examples/pd_controller/pd_controller.py``); ``args`` are appended.
    """

    def __init__(self, name: str, args: Sequence[str] = (), env: Mapping[str, str] | None = None,
                 log: str | Path | None = None, nice: int = 0, argv: Sequence[str] | None = None) -> None:
        self.name = name
        self._log = open(log, "ab") if log else None  # noqa: SIM115 - closed in stop()
        out = self._log if self._log else None

        def preexec() -> None:
            _die_with_parent()
            if nice:
                os.nice(nice)

        cmd = [*argv] if argv else [sys.executable, exe_path(name)]
        self.proc = subprocess.Popen([*cmd, *args], env=dict(env or ros_env()),
                                     stdout=out, stderr=subprocess.STDOUT if out else None,
                                     start_new_session=True, preexec_fn=preexec)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, timeout: float = 5.0, sig: int = signal.SIGINT) -> int | None:
        """Signal the process (SIGINT by default), wait, escalate to SIGKILL; return its exit code."""
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        if self._log:
            self._log.close()
            self._log = None
        return self.proc.returncode
