"""Robot files: a URDF and what it cannot say -- rotors, spins, thrust limits, motor lag, frames.

A robot file (TOML, :data:`ROBOT_TEMPLATE`, printed by ``uar model --print-robot``)
sits beside a URDF and names the hub link, the end-effector and payload frames,
the rotors -- as frames of the URDF (a list or a name prefix) or, for URDFs that
keep their rotor layout elsewhere, as poses in the hub's frame -- and per rotor
the spin, thrust limits, drag-to-thrust ratio, motor time constant and thrust
coefficient (one value for all rotors, or a list). The arm's joints, limits and
efforts come from the URDF unless the file overrides them; ``[arm.tuning]`` (optional)
gives the arm loop's tuning steps (:mod:`uar_pin.robot.armtuning`), ``[arm.mission]`` (optional) the
arm's rest and grasp poses in the pick-and-place mission (:mod:`uar_pin.robot.armposes`). :func:`read_robot_file`
validates the file alone (keys, types, ranges, counts); the checks that need the
URDF (frames exist, the arm is a chain, the payload frame is on the arm, the
rotor layout can make the wrench) are made when the robot is loaded
(:func:`uar_pin.robot.model.load_robot`).

The paper's hexarotor is one such file, ``urdf/uar.toml``, written from the
parameter file (:func:`paper_robot_file_text`) the way ``urdf/uar.urdf`` is.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..core.config import Checker, parse_toml, read_text
from ..core.errors import UarError
from .armposes import ArmPoses, arm_poses_toml, parse_arm_poses
from .armtuning import ArmTuning, arm_tuning_toml, parse_arm_tuning

__all__ = ["RobotFileError", "RobotSpec", "RotorPose", "ROBOT_TEMPLATE", "read_robot_file", "parse_robot_file",
           "paper_robot_spec", "paper_robot_file_text", "PER_ROTOR", "ROTOR_RADIUS", "DRAG_AREA"]

# per-rotor quantities: (key, unit, lower bound, open) -- one number for every rotor, or a list of one per rotor
PER_ROTOR = (("thrust_min", "N", 0.0, False), ("thrust_max", "N", 0.0, True), ("drag_to_thrust", "m", 0.0, True),
             ("motor_time_constant", "s", 0.0, False), ("thrust_coefficient", "N/(rad/s)^2", 0.0, True))

# optional facts the flight conditions need (uar_pin.scenario.conditions: ground effect, hub drag); assumed for an
# F550-class hexarotor, used when a robot file does not give them
ROTOR_RADIUS = 0.127   # m: a 10-inch propeller, the size F550-class frames fly (assumed)
DRAG_AREA = 0.05       # m^2: C_D A of the hub, C_D ~ 1 on ~0.05 m^2 of frame, battery and arm seen edge-on (assumed)

ROBOT_TEMPLATE = '''\
# uar-pin robot file: a URDF and what it cannot say (uar model --robot FILE --check).
# SI units: m, kg, s, N, N m, rad. Paths are relative to this file.

[robot]
urdf = "my_robot.urdf"       # the URDF
hub = "base_link"            # the hub link: the URDF's root link (or a link fixed to it); body axes = its frame
end_effector = "ee"          # the arm's tool frame (a link or frame of the URDF)
payload_frame = "ee"         # where a grasped payload is held (a frame on the arm)
gravity = 9.81               # m/s^2
# drag_area = 0.05           # m^2, C_D A of the hub against the air-relative velocity (hub drag; default 0.05)

[rotors]                     # EITHER the URDF's rotor frames (each frame's z axis is its thrust axis) ...
frames = ["rotor1", "rotor2", "rotor3", "rotor4"]
# prefix = "rotor"           # ... or every frame whose name starts so, in name order
# ... OR, for URDFs without rotor frames, one [[rotors.pose]] table per rotor, in the hub's frame:
# [[rotors.pose]]
# position = [0.15, 0.15, 0.02]   # m, from the hub's origin
# axis = [0.0, 0.0, 1.0]          # thrust direction (normalised when read)
spin = [1, -1, 1, -1]        # per rotor: +1 when its drag moment about its thrust axis is positive, else -1
thrust_min = 0.0             # N, one value for every rotor or a list with one per rotor
thrust_max = 8.0             # N
drag_to_thrust = 0.016       # m, k_m / k_f
motor_time_constant = 0.03   # s, first-order lag from command to thrust
thrust_coefficient = 8.55e-6 # N/(rad/s)^2, f = k_f w^2 (reported; the limits are what the controller uses)
# radius = 0.127             # m, propeller radius (ground effect; default 0.127, a 10-inch propeller)

[arm]                        # optional
joints = ["shoulder", "elbow"]   # the arm's joints from the hub outwards (default: every movable joint)
names = ["shoulder", "elbow"]    # the channels' names (default: the joint names)
limit_stiffness = 20.0       # N m/rad: the joint stops' spring, acting beyond a limit
limit_damping = 0.5          # N m s/rad: and their damper

# [arm.tuning]               # optional: the arm loop's tuning scenario (uar tune --loop arm); without it each
# duration = 4.0             # s         joint in turn steps 0.2 rad towards its roomier side, 1.25 s apart
# steps = [                  # joint: a name of [arm] names; its reference, rad, from `time`, s, on (from zero)
#     { joint = "shoulder", time = 0.25, value = -0.5 },
#     { joint = "elbow", time = 1.5, value = 0.5 },
# ]

# [arm.mission]              # optional: the arm's poses in the pick-and-place mission (uar mission)
# rest = [0.0, 0.3]          # rad, one per joint in [arm] names order: the pose it flies in
# grasp = [0.8, 0.3]         # rad: the pose it grasps the payload in
# note = "my measurements"   # optional: where the poses come from
#                            # without the table: each joint rests at 0 (or 10 % of its range inside a limit)
#                            # and grasps half the larger room towards that side's limit, at most 45 deg away

# [arm.override.elbow]       # replaces what the URDF says of this joint
# lower = -1.5               # rad
# upper = 1.5                # rad
# effort = 3.0               # N m
# velocity = 6.0             # rad/s
'''

_ARM_DEFAULTS = {"limit_stiffness": 20.0, "limit_damping": 0.5}
_OVERRIDE_KEYS = ("lower", "upper", "effort", "velocity")


class RobotFileError(UarError):
    """An invalid robot file; the message names the file, the key, the value and what was expected."""


@dataclass(frozen=True)
class RotorPose:
    """A rotor given in the hub's frame: its centre (m) and unit thrust axis."""

    position: tuple
    axis: tuple


@dataclass(frozen=True)
class RobotSpec:
    """A validated robot file (or the paper's robot, :func:`paper_robot_spec`).

    Attributes
    ----------
    source : str
        The robot file, or a note for the paper's robot.
    urdf : Path or None
        The URDF (None: the paper's URDF written from the parameters).
    hub, end_effector, payload_frame : str
    gravity : float
        m/s^2.
    rotor_frames : tuple of str or None
        Rotor frames listed; or ``rotor_prefix``; or ``rotor_poses``: exactly one is given.
    rotor_prefix : str or None
    rotor_poses : tuple of RotorPose or None
    spin : tuple of int
    per_rotor : dict
        ``{key: tuple}`` for the keys of :data:`PER_ROTOR`: one value (a 1-tuple) or one per rotor.
    arm_joints, arm_names : tuple of str or None
        None: every movable joint, named after itself.
    limit_stiffness, limit_damping : float
    overrides : dict
        ``{joint: {"lower"|"upper"|"effort"|"velocity": value}}``.
    arm_tuning : ArmTuning or None
        The arm loop's tuning scenario (``[arm.tuning]``; :mod:`uar_pin.robot.armtuning`), checked against the
        arm when the robot is loaded; None: the default rule.
    arm_poses : ArmPoses or None
        The arm's rest and grasp poses in the mission (``[arm.mission]``; :mod:`uar_pin.robot.armposes`), checked
        against the arm when the robot is loaded; None: the default rule.
    origins : dict
        Where each number came from (``"robot file"``, ``"URDF"``, ``"parameters"``), for ``uar model --check``.
    rotor_radius : float
        m, the propellers' radius (``rotors.radius``; :data:`ROTOR_RADIUS` when not given): ground effect.
    drag_area : float
        m^2, the hub's drag coefficient times its reference area, ``C_D A`` (``robot.drag_area``;
        :data:`DRAG_AREA` when not given): the hub's drag, ``F = rho C_D A |v_air| v_air / 2``.
    """

    source: str
    urdf: Path | None
    hub: str
    end_effector: str
    payload_frame: str
    gravity: float
    rotor_frames: tuple | None
    rotor_prefix: str | None
    rotor_poses: tuple | None
    spin: tuple
    per_rotor: dict
    arm_joints: tuple | None
    arm_names: tuple | None
    limit_stiffness: float
    limit_damping: float
    overrides: dict = field(default_factory=dict)
    origin: str = "robot file"
    rotor_radius: float = ROTOR_RADIUS
    drag_area: float = DRAG_AREA
    arm_tuning: ArmTuning | None = None
    arm_poses: ArmPoses | None = None

    def rotor_values(self, key: str, n: int) -> tuple:
        """``key`` of :data:`PER_ROTOR` for ``n`` rotors (a single value repeated)."""
        v = self.per_rotor[key]
        return tuple(v) * n if len(v) == 1 else tuple(v)


def parse_robot_file(text: str, source: str, base: Path | None = None) -> RobotSpec:
    """Validate robot-file TOML ``text`` (errors name ``source``; paths relative to ``base``)."""
    chk = Checker(RobotFileError, source)
    table = chk.keys(parse_toml(text, source, RobotFileError), ("robot", "rotors", "arm"),
                     required=("robot", "rotors"), missing=lambda k: f"a [{k}] table")
    robot = chk.keys(chk.table("robot", table["robot"]), ("urdf", "hub", "end_effector", "payload_frame", "gravity",
                                                         "drag_area"),
                     "robot", required=("urdf", "hub", "end_effector"))
    urdf = Path(chk.string("robot.urdf", robot["urdf"]))
    if not urdf.is_absolute() and base is not None:
        urdf = base / urdf
    names = {k: chk.string(f"robot.{k}", robot[k]) for k in ("hub", "end_effector")}
    payload = chk.string("robot.payload_frame", robot.get("payload_frame", names["end_effector"]))
    gravity = chk.number("robot.gravity", robot.get("gravity", 9.81), lo=0.0, lo_open=True)
    drag_area = chk.number("robot.drag_area", robot.get("drag_area", DRAG_AREA), lo=0.0)

    rot = chk.keys(chk.table("rotors", table["rotors"]),
                   ("frames", "prefix", "pose", "spin", "radius", *(k for k, *_ in PER_ROTOR)), "rotors",
                   required=("spin", "thrust_max", "drag_to_thrust"))
    given = [k for k in ("frames", "prefix", "pose") if k in rot]
    if len(given) != 1:
        chk.error_at(f"[rotors] gives {given or 'none'} of frames, prefix, pose: expected exactly one "
                     "(the URDF's rotor frames as a list or a prefix, or [[rotors.pose]] tables)")
    frames = prefix = poses = None
    if "frames" in rot:
        frames = rot["frames"]
        if not (isinstance(frames, list) and frames and all(isinstance(f, str) for f in frames)):
            chk.fail("rotors.frames", frames, "a non-empty list of frame names")
        if len(set(frames)) != len(frames):
            chk.fail("rotors.frames", frames, "each frame once")
        frames = tuple(frames)
    elif "prefix" in rot:
        prefix = chk.string("rotors.prefix", rot["prefix"])
        if not prefix:
            chk.fail("rotors.prefix", prefix, "a non-empty prefix")
    else:
        entries = chk.tables("rotors.pose", rot["pose"], nonempty=True)
        out = []
        for i, e in enumerate(entries):
            where = f"rotors.pose[{i}]"
            chk.keys(e, ("position", "axis"), where, required=("position", "axis"))
            pos = chk.vector(f"{where}.position", e["position"], 3, unit="m")
            axis = chk.vector(f"{where}.axis", e["axis"], 3)
            norm = sum(a * a for a in axis) ** 0.5
            if norm < 1e-9:
                chk.fail(f"{where}.axis", e["axis"], "a non-zero direction")
            out.append(RotorPose(pos, tuple(a / norm for a in axis)))
        poses = tuple(out)
    count = len(frames) if frames else len(poses) if poses else None   # a prefix is counted against the URDF
    radius = chk.number("rotors.radius", rot.get("radius", ROTOR_RADIUS), lo=0.0, lo_open=True)

    spin = rot["spin"]
    if not (isinstance(spin, list) and spin and all(s in (1, -1) and not isinstance(s, bool) for s in spin)):
        chk.fail("rotors.spin", spin, "a list of +1 and -1, one per rotor")
    if count is not None and len(spin) != count:
        chk.fail("rotors.spin", spin, f"{count} entries, one per rotor")
    per_rotor = {}
    defaults = {"thrust_min": 0.0, "motor_time_constant": 0.0}
    for key, unit, lo, lo_open in PER_ROTOR:
        if key == "thrust_coefficient" and key not in rot:
            per_rotor[key] = (float("nan"),)          # not given: unknown (it is only reported)
            continue
        raw = rot.get(key, defaults.get(key))
        if isinstance(raw, list):
            if len(raw) != len(spin):
                chk.fail(f"rotors.{key}", raw, f"one number ({unit}) or a list of {len(spin)}, one per rotor")
            per_rotor[key] = tuple(chk.number(f"rotors.{key}[{i}]", x, lo=lo, lo_open=lo_open)
                                   for i, x in enumerate(raw))
        else:
            per_rotor[key] = (chk.number(f"rotors.{key}", raw, lo=lo, lo_open=lo_open),)
    lo_f = per_rotor["thrust_min"] * (len(spin) if len(per_rotor["thrust_min"]) == 1 else 1)
    hi_f = per_rotor["thrust_max"] * (len(spin) if len(per_rotor["thrust_max"]) == 1 else 1)
    for i, (a, b) in enumerate(zip(lo_f, hi_f)):
        if a >= b:
            chk.error_at(f"rotors.thrust_min = {a!r} for rotor {i + 1}: expected less than rotors.thrust_max = {b!r} N")

    arm = chk.keys(chk.table("arm", table.get("arm", {})), ("joints", "names", "limit_stiffness", "limit_damping",
                                                            "override", "tuning", "mission"), "arm")
    joints = names_ = None
    if "joints" in arm:
        joints = arm["joints"]
        if not (isinstance(joints, list) and all(isinstance(j, str) for j in joints)) or len(set(joints)) != len(joints):
            chk.fail("arm.joints", joints, "a list of distinct joint names")
        joints = tuple(joints)
    if "names" in arm:
        names_ = arm["names"]
        if not (isinstance(names_, list) and all(isinstance(j, str) and j for j in names_)) \
                or len(set(names_)) != len(names_):
            chk.fail("arm.names", names_, "a list of distinct channel names")
        if joints is not None and len(names_) != len(joints):
            chk.fail("arm.names", names_, f"{len(joints)} names, one per arm joint")
        reserved = {"x", "y", "z", "yaw", "pitch", "roll", "psi", "theta", "phi"}
        clash = sorted(reserved & set(names_))
        if clash:
            chk.fail("arm.names", names_, f"names other than the hub's channels ({clash[0]!r} is one)")
        names_ = tuple(names_)
    stiff = chk.number("arm.limit_stiffness", arm.get("limit_stiffness", _ARM_DEFAULTS["limit_stiffness"]), lo=0.0)
    damp = chk.number("arm.limit_damping", arm.get("limit_damping", _ARM_DEFAULTS["limit_damping"]), lo=0.0)
    overrides = {}
    for joint, values in chk.table("arm.override", arm.get("override", {})).items():
        where = f"arm.override.{joint}"
        chk.keys(chk.table(where, values), _OVERRIDE_KEYS, where)
        ov = {}
        for k, v in values.items():
            ov[k] = chk.number(f"{where}.{k}", v, lo=0.0, lo_open=True) if k in ("effort", "velocity") \
                else chk.number(f"{where}.{k}", v)
        if "lower" in ov and "upper" in ov and ov["lower"] >= ov["upper"]:
            chk.fail(f"{where}.lower", ov["lower"], f"less than {where}.upper = {ov['upper']!r} rad")
        overrides[joint] = ov
    tuning = parse_arm_tuning(chk, arm["tuning"], "arm.tuning") if "tuning" in arm else None
    arm_poses = parse_arm_poses(chk, arm["mission"], "arm.mission") if "mission" in arm else None
    return RobotSpec(source=source, urdf=urdf, hub=names["hub"], end_effector=names["end_effector"],
                     payload_frame=payload, gravity=gravity, rotor_frames=frames, rotor_prefix=prefix,
                     rotor_poses=poses, spin=tuple(int(s) for s in spin), per_rotor=per_rotor, arm_joints=joints,
                     arm_names=names_, limit_stiffness=stiff, limit_damping=damp, overrides=overrides,
                     rotor_radius=radius, drag_area=drag_area, arm_tuning=tuning,
                     arm_poses=arm_poses)


def read_robot_file(path: str | Path) -> RobotSpec:
    """Read and validate a robot file (module docstring); the URDF's path is taken relative to it."""
    path = Path(path)
    return parse_robot_file(read_text(path, "robot file", RobotFileError), str(path), path.parent)


def paper_robot_spec(params) -> RobotSpec:
    """The paper's hexarotor as a robot spec: frames and names of the generated URDF, numbers from ``params``."""
    from .urdf import ARM_JOINT_NAMES, BODY_LINK, EE_FRAME, ROTOR_NAMES

    r = params.rotors
    return RobotSpec(
        source=f"<the paper's robot, from {params.source}>", urdf=None, hub=BODY_LINK, end_effector=EE_FRAME,
        payload_frame=EE_FRAME, gravity=params.gravity, rotor_frames=ROTOR_NAMES, rotor_prefix=None,
        rotor_poses=None, spin=tuple(int(s) for s in r.spin),
        per_rotor={"thrust_min": (r.thrust_min,), "thrust_max": (r.thrust_max,),
                   "drag_to_thrust": (r.drag_to_thrust,), "motor_time_constant": (r.motor_time_constant,),
                   "thrust_coefficient": (r.thrust_coefficient,)},
        arm_joints=ARM_JOINT_NAMES, arm_names=("eps1", "eps2"), limit_stiffness=params.arm.limit_stiffness,
        limit_damping=params.arm.limit_damping, origin="parameters", arm_tuning=params.arm.tuning,
        arm_poses=params.arm.mission)


def paper_robot_file_text(params) -> str:
    """``urdf/uar.toml``: the paper's robot file, written from the parameter file (a test keeps it current)."""
    spec = paper_robot_spec(params)
    g = lambda x: repr(float(x))  # noqa: E731
    return f'''\
# The paper's hexarotor with its 2-DOF arm (uar-pin's default robot). Generated by uar_pin.robot.robotfile
# from {Path(params.source).name}; do not edit by hand: uar model --write-robot urdf/uar.toml
# SI units: m, kg, s, N, N m, rad.

[robot]
urdf = "uar.urdf"
hub = "{spec.hub}"
end_effector = "{spec.end_effector}"
payload_frame = "{spec.payload_frame}"
gravity = {g(spec.gravity)}           # m/s^2

[rotors]
frames = [{", ".join(f'"{f}"' for f in spec.rotor_frames)}]
spin = [{", ".join(str(s) for s in spec.spin)}]
thrust_min = {g(spec.per_rotor["thrust_min"][0])}           # N
thrust_max = {g(spec.per_rotor["thrust_max"][0])}          # N
drag_to_thrust = {g(spec.per_rotor["drag_to_thrust"][0])}      # m
motor_time_constant = {g(spec.per_rotor["motor_time_constant"][0])}  # s
thrust_coefficient = {g(spec.per_rotor["thrust_coefficient"][0])}  # N/(rad/s)^2

[arm]
joints = [{", ".join(f'"{j}"' for j in spec.arm_joints)}]
names = [{", ".join(f'"{n}"' for n in spec.arm_names)}]
limit_stiffness = {g(spec.limit_stiffness)}     # N m/rad
limit_damping = {g(spec.limit_damping)}        # N m s/rad

{arm_tuning_toml(spec.arm_tuning)}
{arm_poses_toml(spec.arm_poses)}'''
