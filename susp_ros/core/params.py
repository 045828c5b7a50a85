"""Vehicle parameters, design variables, bounds, presets and YAML loading.

All quantities are SI: kg, kg m^2, m, N/m, N s/m.  Corner order everywhere is
the paper's: 1 front-left, 2 rear-left, 3 front-right, 4 rear-right.

The paper's six design variables (its Table 2) are left/right symmetric:
``kp, cp`` (seat), ``kf = K1 = K3``, ``cf = C1 = C3`` (front suspension) and
``kr = K2 = K4``, ``cr = C2 = C4`` (rear suspension).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, DesignError, ParameterError
from .rules import require

__all__ = [
    "Vehicle",
    "Design",
    "DESIGN_NAMES",
    "DESIGN_BOUNDS",
    "PAPER_DESIGNS",
    "PAPER_TABLE3",
    "design_matrix",
    "check_bounds",
    "out_of_bounds",
    "design_reasons",
    "load_params_file",
    "read_params_sections",
    "load_design",
    "bounds_warning",
    "yaml_loader",
    "vehicle_from_mapping",
]


@dataclass(frozen=True)
class Vehicle:
    """Fixed vehicle parameters (the paper's Table 1) and geometry.

    Parameters
    ----------
    mp : float
        Passenger seat mass Mp (kg).
    m : float
        Sprung mass M (kg).
    m_front, m_rear : float
        Unsprung mass per front wheel M1 = M3 and per rear wheel M2 = M4 (kg).
    ix, iy : float
        Sprung-mass moment of inertia in roll Ix and pitch Iy (kg m^2).
    kt : float
        Tyre vertical stiffness Kt (N/m), the same at every wheel.
    ct : float
        Tyre damping (N s/m); the paper neglects it (0).
    a, b : float
        Distance of the CG behind the front axle and ahead of the rear axle (m).
    w : float
        Half track W (m); the paper's track is 2W = 1.450 m.
    xp : float
        Seat position ahead of the CG (m).
    yp : float
        Seat position to the right of the CG (m); the paper places the seat
        near the front-right wheel.
    """

    mp: float = 100.0
    m: float = 2160.0
    m_front: float = 85.0
    m_rear: float = 60.0
    ix: float = 946.0
    iy: float = 4140.0
    kt: float = 200000.0
    ct: float = 0.0
    a: float = 1.524
    b: float = 1.156
    w: float = 0.725
    xp: float = 0.234
    yp: float = 0.375

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, require("vehicle." + f.name, getattr(self, f.name)))
        # the seat sits on the body: between the axles and within the track
        for name, v, lo, hi, why in (
                ("xp", self.xp, -self.b, self.a, "between the rear axle (-b) and the front axle (a)"),
                ("yp", self.yp, -self.w, self.w, "within the half track W of the CG")):
            if not lo <= v <= hi:
                raise ParameterError(f"vehicle.{name} = {v!r} must be in [{lo:g}, {hi:g}] m "
                                     f"(the seat is on the body: {why})")

    @property
    def wheelbase(self) -> float:
        """Wheelbase a + b (m)."""
        return self.a + self.b

    def as_dict(self) -> dict[str, float]:
        """Plain mapping of every field (SI units)."""
        return asdict(self)


DESIGN_NAMES: tuple[str, ...] = ("kp", "cp", "kf", "cf", "kr", "cr")

#: The paper's Table 2 bounds, (lower, upper) in N/m or N s/m.
DESIGN_BOUNDS: dict[str, tuple[float, float]] = {
    "kp": (90000.0, 120000.0),
    "cp": (400.0, 900.0),
    "kf": (75000.0, 100000.0),
    "cf": (875.0, 3000.0),
    "kr": (32000.0, 70000.0),
    "cr": (875.0, 3000.0),
}

_DESIGN_UNITS = {"kp": "N/m", "cp": "N s/m", "kf": "N/m", "cf": "N s/m", "kr": "N/m", "cr": "N s/m"}
_DESIGN_TEXT = {
    "kp": "passenger seat stiffness Kp",
    "cp": "passenger seat damping Cp",
    "kf": "front suspension stiffness K1 = K3",
    "cf": "front suspension damping C1 = C3",
    "kr": "rear suspension stiffness K2 = K4",
    "cr": "rear suspension damping C2 = C4",
}


@dataclass(frozen=True)
class Design:
    """The six design variables of the paper (Table 2), SI units.

    Parameters
    ----------
    kp, cp : float
        Seat stiffness (N/m) and damping (N s/m).
    kf, cf : float
        Front suspension stiffness K1 = K3 (N/m) and damping C1 = C3 (N s/m).
    kr, cr : float
        Rear suspension stiffness K2 = K4 (N/m) and damping C2 = C4 (N s/m).
    """

    kp: float
    cp: float
    kf: float
    cf: float
    kr: float
    cr: float

    def __post_init__(self) -> None:
        for name in DESIGN_NAMES:
            object.__setattr__(self, name, require("design." + name, getattr(self, name)))

    def as_array(self) -> np.ndarray:
        """Design vector ``[kp, cp, kf, cf, kr, cr]``."""
        return np.array([getattr(self, n) for n in DESIGN_NAMES], dtype=float)

    def as_dict(self) -> dict[str, float]:
        """Mapping name -> value."""
        return {n: float(getattr(self, n)) for n in DESIGN_NAMES}

    @classmethod
    def from_array(cls, x: np.ndarray) -> Design:
        """Build from a vector ordered as :data:`DESIGN_NAMES`."""
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.size != len(DESIGN_NAMES):
            raise DesignError(f"a design vector has {len(DESIGN_NAMES)} entries {DESIGN_NAMES}, got {x.size}")
        return cls(*map(float, x))

    def with_(self, **kw: float) -> Design:
        """Copy with some variables replaced."""
        return replace(self, **kw)

    @staticmethod
    def describe(name: str) -> str:
        """Human description with unit of a design variable."""
        return f"{_DESIGN_TEXT[name]} ({_DESIGN_UNITS[name]})"


#: The paper's Table 3 designs (GA and SA, passive and active).
PAPER_DESIGNS: dict[str, Design] = {
    "paper-ga-passive": Design(kp=98935, cp=615, kf=96861, cf=2460, kr=52310, cr=2281),
    "paper-ga-active": Design(kp=95161, cp=415, kf=78158, cf=2012, kr=41731, cr=1848),
    "paper-sa-passive": Design(kp=98946, cp=596, kf=96830, cf=2458, kr=52331, cr=2281),
    "paper-sa-active": Design(kp=95168, cp=415, kf=78098, cf=2021, kr=41698, cr=1863),
}

#: The paper's Table 3 performance rows, keyed like the evaluator's metrics.
#: Values per design name; the paper's corner rows are printed in the order
#: FL, FR, RL, RR and are stored here in our corner order FL, RL, FR, RR.
#: Angles the paper labels "degrees" are stored as printed (see the report).
PAPER_TABLE3: dict[str, dict[str, Any]] = {
    "paper-ga-passive": dict(
        seat_wrms=0.3032, body_wrms=0.2834, seat_acc_max=2.0849, body_acc_max=1.9172,
        seat_disp_max=0.0725, body_disp_max=0.0690, pitch_max_printed=0.0222, pitch_acc_max=1.1700,
        roll_max_printed=0.0096, roll_acc_max=0.5041, travel_max=[0.0383, 0.0290, 0.0122, 0.0125],
        wheel_disp_max=[0.0569, 0.0551, 0.0573, 0.0594], seat_jerk_max=13.9876, body_jerk_max=12.4447,
        natural_freq_hz=1.2015, time_s=1790),
    "paper-ga-active": dict(
        seat_wrms=0.0534, body_wrms=0.0492, seat_acc_max=0.2350, body_acc_max=0.2268,
        seat_disp_max=0.0187, body_disp_max=0.0181, pitch_max_printed=0.0025, pitch_acc_max=0.0582,
        roll_max_printed=0.0029, roll_acc_max=0.0888, travel_max=[0.0320, 0.0293, 0.0305, 0.0288],
        wheel_disp_max=[0.0407, 0.0402, 0.0448, 0.0448], seat_jerk_max=1.5729, body_jerk_max=1.3415,
        natural_freq_hz=1.0902, time_s=1650),
    "paper-sa-passive": dict(
        seat_wrms=0.3032, body_wrms=0.2833, seat_acc_max=2.0852, body_acc_max=1.9175,
        seat_disp_max=0.0725, body_disp_max=0.0690, pitch_max_printed=0.0222, pitch_acc_max=1.1702,
        roll_max_printed=0.0096, roll_acc_max=0.5041, travel_max=[0.0383, 0.0290, 0.0122, 0.0125],
        wheel_disp_max=[0.0569, 0.0551, 0.0573, 0.0594], seat_jerk_max=13.9846, body_jerk_max=12.4450,
        natural_freq_hz=1.2017, time_s=2050),
    "paper-sa-active": dict(
        seat_wrms=0.0537, body_wrms=0.0495, seat_acc_max=0.2357, body_acc_max=0.2274,
        seat_disp_max=0.0187, body_disp_max=0.0182, pitch_max_printed=0.0025, pitch_acc_max=0.0583,
        roll_max_printed=0.0029, roll_acc_max=0.0890, travel_max=[0.0320, 0.0292, 0.0305, 0.0287],
        wheel_disp_max=[0.0407, 0.0402, 0.0448, 0.0448], seat_jerk_max=1.5781, body_jerk_max=1.3448,
        natural_freq_hz=1.0898, time_s=1890),
}


def design_matrix(designs: Design | np.ndarray | Sequence[Design]) -> np.ndarray:
    """Stack designs into an array of shape (P, 6) ordered as :data:`DESIGN_NAMES`.

    Raises
    ------
    DesignError
        If the array has the wrong shape or holds non-finite or non-positive values.
    """
    if isinstance(designs, Design):
        x = designs.as_array()[None, :]
    elif isinstance(designs, list | tuple) and designs and isinstance(designs[0], Design):
        x = np.stack([d.as_array() for d in designs])
    else:
        x = np.asarray(designs, dtype=float)
        if x.ndim == 1:
            x = x[None, :]
    if x.ndim != 2 or x.shape[1] != len(DESIGN_NAMES):
        raise DesignError(f"designs must have shape (P, {len(DESIGN_NAMES)}) ordered {DESIGN_NAMES}, got {x.shape}")
    bad = ~np.isfinite(x) | (x <= 0)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise DesignError(f"design {i}: {DESIGN_NAMES[j]} = {x[i, j]!r} is not a finite positive value")
    return x


def check_bounds(x: np.ndarray, bounds: Mapping[str, tuple[float, float]] = DESIGN_BOUNDS) -> None:
    """Raise :class:`DesignError` if any design lies outside ``bounds`` (inclusive)."""
    x = design_matrix(x)
    for j, n in enumerate(DESIGN_NAMES):
        lo, hi = bounds[n]
        out = (x[:, j] < lo) | (x[:, j] > hi)
        if out.any():
            i = int(np.argmax(out))
            raise DesignError(f"design {i}: {n} = {x[i, j]:g} {_DESIGN_UNITS[n]} is outside the bounds "
                              f"[{lo:g}, {hi:g}]")


def out_of_bounds(x: np.ndarray, bounds: Mapping[str, tuple[float, float]] = DESIGN_BOUNDS) -> list[list[str]]:
    """Per design, the names of the variables outside ``bounds`` (the paper's Table 2; inclusive)."""
    x = np.asarray(x, dtype=float).reshape(-1, len(DESIGN_NAMES))
    return [[n for j, n in enumerate(DESIGN_NAMES) if not bounds[n][0] <= row[j] <= bounds[n][1]] for row in x]


def bounds_warning(x: np.ndarray, bounds: Mapping[str, tuple[float, float]] = DESIGN_BOUNDS) -> list[str]:
    """One line per design variable outside the paper's Table 2 bounds (empty when all are inside)."""
    x = np.asarray(x, dtype=float).reshape(-1, len(DESIGN_NAMES))
    out = []
    for i, names in enumerate(out_of_bounds(x, bounds)):
        for n in names:
            j = DESIGN_NAMES.index(n)
            lo, hi = bounds[n]
            out.append(f"{'' if len(x) == 1 else f'design {i}: '}design.{n} = {x[i, j]:g} {_DESIGN_UNITS[n]} is "
                       f"outside the paper's Table 2 bounds [{lo:g}, {hi:g}]: evaluated, but not a candidate "
                       "the optimiser would propose")
    return out


def design_reasons(x: np.ndarray) -> list[str | None]:
    """Per design row, why it cannot be evaluated (a value outside the hard limits of
    :data:`~susp_ros.core.rules.RULES`), or None."""
    from .rules import RULES, reason
    x = np.asarray(x, dtype=float).reshape(-1, len(DESIGN_NAMES))
    rules = [RULES["design." + n] for n in DESIGN_NAMES]
    lo = np.array([r.lo for r in rules])
    hi = np.array([r.hi for r in rules])
    with np.errstate(invalid="ignore"):
        ok = np.all((x > lo) & (x <= hi), axis=1)  # the rules are (0, hi]; NaN fails
    out: list[str | None] = [None] * len(x)
    for i in np.where(~ok)[0]:  # the words only for the few that fail
        out[i] = next(r for j, n in enumerate(DESIGN_NAMES) if (r := reason("design." + n, float(x[i, j]))))
    return out


def yaml_loader() -> Any:
    """PyYAML's SafeLoader reading numbers as ROS does (YAML 1.2: ``1e5`` and ``1e+40`` are floats).

    PyYAML follows YAML 1.1, where a float needs a dot (``1e5`` is the string "1e5"); rcl's
    parameter parser, which reads the same files for the nodes, takes them as doubles.
    """
    import re

    import yaml

    class Loader(yaml.SafeLoader):
        pass

    Loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""", re.X),
        list("-+0123456789."))
    return Loader


def read_params_sections(path: str | Path) -> dict[str, dict[str, Any]]:
    """Read a ROS 2 ``--params-file`` YAML: per node section, its flattened ``ros__parameters``.

    The one reader of parameter files (the CLI, the nodes' start-up check, the bag tools).  Nested
    mappings become dotted keys (``vehicle.mp``), exactly as rclpy declares them; numbers are read as
    rcl reads them (:func:`yaml_loader`).

    Raises
    ------
    ConfigError
        If the file is missing, is not YAML, or has no ``ros__parameters``.
    """
    import yaml

    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read parameter file {str(p)!r}: {exc.strerror}") from None
    try:
        data = yaml.load(text, Loader=yaml_loader())  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ConfigError(f"parameter file {str(p)!r} is not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"parameter file {str(p)!r}: expected a mapping of node names to 'ros__parameters'")

    def flatten(out: dict[str, Any], prefix: str, m: Mapping[str, Any]) -> dict[str, Any]:
        for k, v in m.items():
            key = f"{prefix}{k}"
            if isinstance(v, Mapping):
                flatten(out, key + ".", v)
            else:
                out[key] = v
        return out

    sections: dict[str, dict[str, Any]] = {}
    for node, section in data.items():
        if not isinstance(section, Mapping) or "ros__parameters" not in section:
            raise ConfigError(f"parameter file {str(p)!r}: section {node!r} has no 'ros__parameters' key")
        params = section["ros__parameters"]
        if not isinstance(params, Mapping):
            raise ConfigError(f"parameter file {str(p)!r}: {node!r}.ros__parameters must be a mapping")
        sections.setdefault(str(node), {}).update(flatten({}, "", params))
    if not sections:
        raise ConfigError(f"parameter file {str(p)!r} defines no parameters")
    return sections


def load_params_file(path: str | Path) -> dict[str, Any]:
    """Read a ROS 2 ``--params-file`` YAML and flatten its ``ros__parameters``.

    Every node section (including ``/**``) is merged in file order (:func:`read_params_sections`).

    Raises
    ------
    ConfigError
        If the file is missing, is not YAML, or has no ``ros__parameters``.
    """
    out: dict[str, Any] = {}
    for flat in read_params_sections(path).values():
        out.update(flat)
    return out


def _take(flat: Mapping[str, Any], prefix: str, names: tuple[str, ...], source: str) -> dict[str, Any]:
    sub = {k[len(prefix):]: v for k, v in flat.items() if k.startswith(prefix)}
    unknown = sorted(set(sub) - set(names))
    if unknown:
        raise ConfigError(f"{source}: unknown key {prefix + unknown[0]!r}; "
                          f"valid keys: {', '.join(prefix + n for n in names)}")
    return sub


def vehicle_from_mapping(flat: Mapping[str, Any], source: str = "vehicle parameters") -> Vehicle:
    """Build a :class:`Vehicle` from flattened ``vehicle.*`` keys; missing keys keep Table 1 values."""
    names = tuple(f.name for f in fields(Vehicle))
    return Vehicle(**_take(flat, "vehicle.", names, source))


def load_design(spec: str | Path) -> tuple[Design, str]:
    """Resolve a design preset name or a YAML file to a :class:`Design`.

    Parameters
    ----------
    spec : str or Path
        A preset name (``paper-ga-passive`` ...) or a ROS parameter file with
        ``design.kp`` ... ``design.cr`` (all six required).

    Returns
    -------
    (Design, str)
        The design and a label for it (the preset name or the file stem).

    Raises
    ------
    ConfigError
        Unknown preset, unreadable file, unknown or missing keys.
    """
    s = str(spec)
    if s in PAPER_DESIGNS:
        return PAPER_DESIGNS[s], s
    p = Path(s)
    if not p.suffix:
        raise ConfigError(f"unknown design {s!r}; presets: {', '.join(PAPER_DESIGNS)} (or give a YAML file)")
    flat = load_params_file(p)
    sub = {k[len("design."):]: v for k, v in flat.items() if k.startswith("design.")}
    unknown = sorted(set(sub) - set(DESIGN_NAMES))
    if unknown:
        raise ConfigError(f"{str(p)!r}: unknown key 'design.{unknown[0]}'; "
                          f"valid: {', '.join('design.' + n for n in DESIGN_NAMES)}")
    missing = [n for n in DESIGN_NAMES if n not in sub]
    if missing:
        raise ConfigError(f"{str(p)!r}: missing key 'design.{missing[0]}' "
                          f"(all of {', '.join(DESIGN_NAMES)} are required)")
    try:
        return Design(**{n: sub[n] for n in DESIGN_NAMES}), p.stem
    except ParameterError as exc:
        raise ConfigError(f"{str(p)!r}: {exc}") from None
