"""Vehicle parameters: frozen, validated dataclasses with units.

The paper gives Table 1 (masses, inertias) and Table 2 (DH parameters, joint
ranges); everything else a simulation needs (rotor arm length, thrust limits,
where the arm is mounted, ...) is chosen once in ``data/uar_params.toml`` with
its unit and reason. ``urdf/uar.urdf`` is generated from these parameters
(:mod:`uar_pin.robot.urdf`), so no number is typed twice.

Every field carries its unit in ``field.metadata["unit"]``. Loading rejects a
missing key, an unknown key (a typo never becomes a silent default), a value
of the wrong type or shape and a physically impossible value, with one
message naming the file, the field, the value and what was expected.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Callable

from ..core.config import Checker, range_phrase, read_toml
from ..core.errors import UarError
from .armposes import ArmPoses, parse_arm_poses
from .armtuning import ArmTuning, parse_arm_tuning

__all__ = [
    "ParameterError",
    "BodyParams",
    "RotorParams",
    "LinkParams",
    "ArmParams",
    "VehicleParams",
    "DEFAULT_PARAMS_PATH",
    "load_params",
    "default_params",
    "check_inertia",
]

DEFAULT_PARAMS_PATH = resources.files("uar_pin.robot") / "data" / "uar_params.toml"


class ParameterError(UarError):
    """A parameter file or value is invalid; the message names file, field, value and expectation."""


def check_inertia(diag) -> str | None:
    """Return why principal moments ``diag`` (kg m^2) are not a rigid body's, or None.

    A rigid body's principal moments are positive and obey the triangle
    inequality ``I_a + I_b >= I_c`` (the inertia tensor is positive definite
    and physically realisable).
    """
    a, b, c = (float(x) for x in diag)
    if min(a, b, c) <= 0.0:
        return "positive principal moments"
    for p, q, r in ((a, b, c), (b, c, a), (c, a, b)):
        if p + q < r * (1.0 - 1e-12):
            return "principal moments obeying the triangle inequality I_a + I_b >= I_c"
    return None


def _param(unit: str, doc: str, check: Callable[[Any], str | None] | None = None, shape: int | None = None,
           lo: float | None = None, lo_open: bool = False, hi: float | None = None):
    """A parameter field: unit, meaning, the range ``lo``/``hi`` it lies in and any physical ``check``."""
    return field(metadata={"unit": unit, "doc": doc, "check": check, "shape": shape, "lo": lo, "lo_open": lo_open,
                           "hi": hi})


_positive = {"lo": 0.0, "lo_open": True}     # the range of a value > 0
_non_negative = {"lo": 0.0}
_unit_fraction = {"lo": 0.0, "hi": 1.0}


def _spins(xs):
    return None if all(x in (-1, 1) for x in xs) and sum(xs) == 0 else (
        "six signs +1/-1, three of each (a yaw-balanced hexarotor)")


@dataclass(frozen=True)
class BodyParams:
    """The hexarotor hub (Table 1)."""

    mass: float = _param("kg", "hub mass, Table 1", **_positive)
    inertia: tuple[float, float, float] = _param(
        "kg m^2", "(Ixx, Iyy, Izz) about the CoM in body axes, Table 1", check_inertia, 3)
    size: tuple[float, float, float] = _param("m", "box drawn for the hub (visual only)", shape=3, **_positive)


@dataclass(frozen=True)
class RotorParams:
    """Rotor geometry and actuator limits (not in the paper; see DESIGN.md)."""

    arm_length: float = _param("m", "l of Eq. 20: rotor centre to body centre", **_positive)
    height: float = _param("m", "rotor plane above the body CoM")
    spin: tuple[int, int, int, int, int, int] = _param(
        "1", "sign of each rotor's drag moment about body z (Eq. 20: + for 1,3,5)", _spins, 6)
    thrust_coefficient: float = _param("N/(rad/s)^2", "k_f in f = k_f w^2", **_positive)
    drag_to_thrust: float = _param("m", "k_m/k_f: drag moment per newton of thrust", **_positive)
    thrust_min: float = _param("N", "least thrust of one rotor", **_non_negative)
    thrust_max: float = _param("N", "greatest thrust of one rotor", **_positive)
    motor_time_constant: float = _param("s", "first-order motor lag", **_non_negative)
    prop_radius: float = _param("m", "propeller radius (visual only)", **_positive)


@dataclass(frozen=True)
class LinkParams:
    """One arm link: Table 1 inertia, Table 2 standard DH row, joint limits."""

    mass: float = _param("kg", "link mass, Table 1", **_positive)
    inertia: tuple[float, float, float] = _param(
        "kg m^2", "(Ixx, Iyy, Izz) about the link CoM in DH frame i axes, Table 1", check_inertia, 3)
    dh_a: float = _param("m", "DH link length a_i, Table 2", **_non_negative)
    dh_alpha_deg: float = _param("deg", "DH link twist alpha_i, Table 2")
    dh_d: float = _param("m", "DH link offset d_i, Table 2")
    com_fraction: float = _param("1", "CoM position from joint i (0) to joint i+1 (1)", **_unit_fraction)
    lower_deg: float = _param("deg", "joint lower limit, Table 2")
    upper_deg: float = _param("deg", "joint upper limit, Table 2")
    effort: float = _param("N m", "joint torque limit", **_positive)
    velocity: float = _param("rad/s", "joint speed limit", **_positive)

    @property
    def lower(self) -> float:
        """Joint lower limit, rad."""
        return math.radians(self.lower_deg)

    @property
    def upper(self) -> float:
        """Joint upper limit, rad."""
        return math.radians(self.upper_deg)

    @property
    def dh_alpha(self) -> float:
        """DH twist, rad."""
        return math.radians(self.dh_alpha_deg)


@dataclass(frozen=True)
class ArmParams:
    """The 2-DOF manipulator: mounting, its two links, the arm loop's tuning scenario (not in the paper) and its
    poses in the mission (Table 4)."""

    base_position: tuple[float, float, float] = _param("m", "DH frame 0 origin in body axes", shape=3)
    base_rpy_deg: tuple[float, float, float] = _param("deg", "DH frame 0 orientation (URDF roll, pitch, yaw)", shape=3)
    link_radius: float = _param("m", "cylinder drawn for the links (visual only)", **_positive)
    limit_stiffness: float = _param("N m/rad", "joint-limit spring acting beyond a limit", **_non_negative)
    limit_damping: float = _param("N m s/rad", "joint-limit damper acting beyond a limit", **_non_negative)
    link1: LinkParams = field(default=None, metadata={"unit": "", "doc": "link 1"})
    link2: LinkParams = field(default=None, metadata={"unit": "", "doc": "link 2"})
    tuning: ArmTuning = field(default=None, metadata={"unit": "s, rad", "doc": "the arm loop's default tuning "
                                                      "scenario: duration and steps (uar_pin.robot.armtuning)"})
    mission: ArmPoses = field(default=None, metadata={"unit": "rad", "doc": "the arm's rest and grasp poses in "
                                                      "the pick-and-place mission (uar_pin.robot.armposes)"})

    @property
    def links(self) -> tuple[LinkParams, LinkParams]:
        return (self.link1, self.link2)


@dataclass(frozen=True)
class VehicleParams:
    """Everything the model needs that a URDF cannot say, plus what the URDF is generated from."""

    gravity: float = _param("m/s^2", "gravitational acceleration (Eq. 15)", **_positive)
    body: BodyParams = field(default=None, metadata={"unit": "", "doc": "hub"})
    rotors: RotorParams = field(default=None, metadata={"unit": "", "doc": "rotors"})
    arm: ArmParams = field(default=None, metadata={"unit": "", "doc": "arm"})
    source: str = field(default="<memory>", compare=False,
                        metadata={"unit": "", "doc": "file read", "internal": True})

    @property
    def total_mass(self) -> float:
        """Hub plus both links, kg (no payload)."""
        return self.body.mass + sum(link.mass for link in self.arm.links)


def _build(cls, table: dict, where: str, chk: Checker):
    """``cls`` from its table ``where`` (``""``: the file), every key known, present and valid."""
    fields = {f.name: f for f in dataclasses.fields(cls) if not f.metadata.get("internal")}
    chk.keys(chk.table(where, table), fields, where)
    values = {}
    for name, f in fields.items():
        raw = chk.present(table, name, where, f"{f.metadata['doc']} ({f.metadata['unit']})")
        key = chk.name(where, name)
        sub, parse = _SUBTABLES.get((cls, name)), _PARSERS.get((cls, name))
        values[name] = (_build(sub, raw, key, chk) if sub else parse(chk, raw, key) if parse
                        else _coerce(raw, f, key, chk))
    return cls(**values)


def _coerce(raw, f, key: str, chk: Checker):
    """One field's value: a finite number or a list of ``shape`` of them, in its range, passing its check."""
    m = f.metadata
    unit = m["unit"]
    if m["shape"] is None:
        value = chk.number(key, raw, expected=f"a finite number ({unit})")
        if m["lo"] is not None or m["hi"] is not None:
            chk.number(key, raw, lo=m["lo"], lo_open=m["lo_open"], hi=m["hi"],
                       expected=range_phrase(m["lo"], m["hi"], m["lo_open"], noun="a value") + f" ({unit})")
    else:
        is_int = isinstance(f.type, str) and f.type.startswith("tuple[int")
        value = chk.vector(key, raw, m["shape"], integer=is_int, lo=m["lo"], lo_open=m["lo_open"], unit=unit)
    problem = m["check"](value) if m["check"] is not None else None
    if problem:
        chk.fail(key, raw, f"{problem} ({unit})")
    return value


_SUBTABLES = {
    (VehicleParams, "body"): BodyParams,
    (VehicleParams, "rotors"): RotorParams,
    (VehicleParams, "arm"): ArmParams,
    (ArmParams, "link1"): LinkParams,
    (ArmParams, "link2"): LinkParams,
}
# tables read by their own parser: (class, field) -> parse(checker, raw table, key) -> value
_PARSERS = {(ArmParams, "tuning"): parse_arm_tuning, (ArmParams, "mission"): parse_arm_poses}


def _cross_checks(p: VehicleParams, path: str) -> None:
    r = p.rotors
    if r.thrust_min >= r.thrust_max:
        raise ParameterError(
            f"{path}: rotors.thrust_min = {r.thrust_min}: expected less than rotors.thrust_max = {r.thrust_max} (N)")
    hover = p.total_mass * p.gravity / 6.0
    if r.thrust_max <= hover:
        raise ParameterError(
            f"{path}: rotors.thrust_max = {r.thrust_max}: expected more than the hover thrust per rotor "
            f"{hover:.3f} N (total mass {p.total_mass:.3f} kg)")
    for i, link in enumerate(p.arm.links, start=1):
        if link.lower_deg >= link.upper_deg:
            raise ParameterError(
                f"{path}: arm.link{i}.lower_deg = {link.lower_deg}: expected less than "
                f"arm.link{i}.upper_deg = {link.upper_deg} (deg)")


def load_params(path: str | Path | None = None) -> VehicleParams:
    """Read and validate a vehicle parameter file.

    Parameters
    ----------
    path : str or Path, optional
        TOML file in the layout of ``uar_pin/robot/data/uar_params.toml``; the
        packaged defaults when omitted.

    Returns
    -------
    VehicleParams
        Frozen parameters, SI units.

    Raises
    ------
    ParameterError
        Unreadable file, bad TOML, or a missing, unknown or invalid field.
    """
    name = "uar_params.toml (packaged)" if path is None else str(path)
    table = read_toml(DEFAULT_PARAMS_PATH if path is None else path, "parameter file", ParameterError, name)
    params = _build(VehicleParams, table, "", Checker(ParameterError, name))
    params = dataclasses.replace(params, source=name)
    _cross_checks(params, name)
    return params


@functools.lru_cache(maxsize=1)
def default_params() -> VehicleParams:
    """The packaged parameters (read once; frozen, so sharing is safe)."""
    return load_params(None)
