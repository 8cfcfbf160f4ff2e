"""URDF + parameters -> validated Pinocchio model of the aerial robot.

Two roots for one URDF (DESIGN.md):

* ``root="euler"`` -- six single-DOF joints PX, PY, PZ, RZ, RY, RX under the
  hub, so ``q = v_integrated = [x, y, z, psi, theta, phi, eps1, eps2]``
  (Eq. 1; ZYX Euler angles, R_B = Rz(psi) Ry(theta) Rx(phi)); nq = nv = 8 and
  v = dq/dt.
* ``root="freeflyer"`` -- Pinocchio's ``JointModelFreeFlyer``:
  ``q = [x, y, z, qx, qy, qz, qw, eps1, eps2]`` (Pinocchio's quaternion order,
  w last), ``v = [v_B, omega_B, deps1, deps2]`` with the linear and angular
  velocity of the hub in *body* axes; nq = 9, nv = 8.

The payload is a point mass rigidly attached at the ``ee`` frame; it is added
to the inertia of the joint that carries ``ee`` (link 2).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..core.errors import UarError
from ..core.config import Checker, read_text
from .armposes import ArmPoses, check_arm_poses, default_arm_poses
from .armtuning import ArmTuning, check_arm_tuning, default_arm_tuning
from .nominal import ArmJoints, NominalModel, nominal_model
from .params import VehicleParams, check_inertia, default_params
from .robotfile import RobotSpec, paper_robot_spec, read_robot_file
from .rotors import RotorGeometry, RotorSet
from .urdf import ARM_JOINT_NAMES, BODY_LINK, EE_FRAME, ROTOR_NAMES, urdf_text

__all__ = [
    "ModelError",
    "Robot",
    "UrdfSummary",
    "EULER_COORDINATES",
    "CHANNELS",
    "HUB_CHANNELS",
    "LOOPS",
    "ROOTS",
    "validate_urdf",
    "load_robot",
    "payload_inertia",
    "reroot_euler",
    "on_root",
    "RotorGeometry",
    "rotor_geometry",
]

EULER_COORDINATES = ("x", "y", "z", "psi", "theta", "phi", "eps1", "eps2")
# the controller's channels, one per coordinate of the Euler root in q's order (Eq. 1): the hub's six (the angles
# named as a flight stack names them), then one per arm joint (robot.channels); CHANNELS and LOOPS are the paper's
HUB_CHANNELS = ("x", "y", "z", "yaw", "pitch", "roll")
CHANNELS = HUB_CHANNELS + EULER_COORDINATES[6:]
LOOPS = {"position": HUB_CHANNELS[:3], "attitude": HUB_CHANNELS[3:], "arm": EULER_COORDINATES[6:]}
ROOTS = ("euler", "freeflyer")
_EULER_JOINTS = (
    ("x", pin.JointModelPX), ("y", pin.JointModelPY), ("z", pin.JointModelPZ),
    ("psi", pin.JointModelRZ), ("theta", pin.JointModelRY), ("phi", pin.JointModelRX),
)
_KNOWN_JOINT_TYPES = {"revolute", "continuous", "prismatic", "fixed", "floating", "planar"}


class ModelError(UarError):
    """A URDF is unreadable or not the robot expected; the message names file, element, expectation."""


@dataclass(frozen=True)
class UrdfSummary:
    """What :func:`validate_urdf` learnt about a URDF (masses in kg, positions in m)."""

    source: str
    robot_name: str
    root_link: str
    link_masses: dict
    joints: dict  # name -> (type, parent, child, lower, upper)


def _element(tag: str, name: str | None) -> str:
    return f'<{tag} name="{name}">' if name is not None else f"<{tag}>"


def _floats(text: str | None, n: int, source: str, where: str, attr: str) -> np.ndarray:
    try:
        vals = np.array([float(t) for t in (text or "").split()], dtype=float)
    except ValueError:
        vals = np.array([])
    if vals.size != n or not np.all(np.isfinite(vals)):
        raise ModelError(f"{source}: {where}: {attr}={text!r}: expected {n} finite numbers")
    return vals


def _attr_float(el: ET.Element, attr: str, source: str, where: str) -> float:
    raw = el.get(attr)
    try:
        val = float(raw)
    except (TypeError, ValueError):
        raise ModelError(f"{source}: {where}: {attr}={raw!r}: expected a number") from None
    if not math.isfinite(val):
        raise ModelError(f"{source}: {where}: {attr}={raw!r}: expected a finite number")
    return val


def validate_urdf(text: str, source: str, *, require_uar: bool = True) -> UrdfSummary:
    """Check a URDF's structure and physics before Pinocchio sees it.

    Parameters
    ----------
    text : str
        URDF XML.
    source : str
        File name used in error messages.
    require_uar : bool
        Also require this project's robot: the hub ``base_link`` as root,
        frames ``rotor1`` ... ``rotor6`` and ``ee``, joints ``arm_joint1`` and
        ``arm_joint2`` (revolute).

    Returns
    -------
    UrdfSummary

    Raises
    ------
    ModelError
        One line naming the file, the element and what was expected: XML that
        is not well formed, a joint naming a missing link, a negative mass, an
        inertia that is not positive definite, a lower limit above an upper
        limit, a missing rotor frame, ...
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{source}: not well-formed XML ({exc}): expected a URDF document") from None
    if root.tag != "robot":
        raise ModelError(f"{source}: root element <{root.tag}>: expected <robot>")
    links: dict[str, float] = {}
    for link in root.findall("link"):
        name = link.get("name")
        where = _element("link", name)
        if not name:
            raise ModelError(f"{source}: <link> without a name: expected name=\"...\"")
        if name in links:
            raise ModelError(f"{source}: {where}: defined twice: expected unique link names")
        mass = 0.0
        inertial = link.find("inertial")
        if inertial is not None:
            m = inertial.find("mass")
            if m is None:
                raise ModelError(f"{source}: {where}<inertial>: no <mass>: expected <mass value=\"kg\"/>")
            mass = _attr_float(m, "value", source, f"{where}<mass>")
            origin = inertial.find("origin")     # urdfdom drops an inertial it cannot parse, and says "ok"
            if origin is not None:
                for attr in ("xyz", "rpy"):
                    if origin.get(attr) is not None:
                        _floats(origin.get(attr), 3, source, f"{where}<inertial><origin>", attr)
            if mass < 0.0:
                raise ModelError(f"{source}: {where}<mass value=\"{m.get('value')}\">: expected a mass >= 0 kg")
            i = inertial.find("inertia")
            if mass > 0.0:
                if i is None:
                    raise ModelError(f"{source}: {where}<inertial>: no <inertia>: expected ixx ... izz in kg m^2")
                c = {k: _attr_float(i, k, source, f"{where}<inertia>") for k in
                     ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
                tensor = np.array([[c["ixx"], c["ixy"], c["ixz"]],
                                   [c["ixy"], c["iyy"], c["iyz"]],
                                   [c["ixz"], c["iyz"], c["izz"]]])
                moments = np.linalg.eigvalsh(tensor)
                problem = check_inertia(moments)
                if problem:
                    raise ModelError(
                        f"{source}: {where}<inertia> has principal moments {np.array2string(moments, precision=4)}"
                        f" kg m^2: expected a positive-definite inertia with {problem}")
        links[name] = mass
    if not links:
        raise ModelError(f"{source}: no <link> elements: expected a robot with links")

    joints: dict[str, tuple] = {}
    children: set[str] = set()
    for joint in root.findall("joint"):
        name = joint.get("name")
        where = _element("joint", name)
        jtype = joint.get("type")
        if jtype not in _KNOWN_JOINT_TYPES:
            raise ModelError(f"{source}: {where}: type={jtype!r}: expected one of {sorted(_KNOWN_JOINT_TYPES)}")
        ends = []
        for tag in ("parent", "child"):
            el = joint.find(tag)
            ref = el.get("link") if el is not None else None
            if ref not in links:
                raise ModelError(f"{source}: {where}<{tag} link=\"{ref}\">: expected the name of a defined link")
            ends.append(ref)
        if ends[1] in children:
            raise ModelError(f"{source}: {where}: link {ends[1]!r} already has a parent: expected a tree")
        children.add(ends[1])
        lower = upper = None
        if jtype in ("revolute", "prismatic"):
            lim = joint.find("limit")
            if lim is None:
                raise ModelError(f"{source}: {where}: no <limit>: expected lower, upper, effort, velocity")
            lower = _attr_float(lim, "lower", source, f"{where}<limit>") if lim.get("lower") else 0.0
            upper = _attr_float(lim, "upper", source, f"{where}<limit>") if lim.get("upper") else 0.0
            if lower > upper:
                raise ModelError(f"{source}: {where}<limit lower=\"{lim.get('lower')}\" upper=\"{lim.get('upper')}\">:"
                                 " expected lower <= upper")
        if jtype in ("revolute", "prismatic", "continuous"):
            axis = joint.find("axis")
            if axis is not None:
                a = _floats(axis.get("xyz"), 3, source, f"{where}<axis>", "xyz")
                if np.linalg.norm(a) < 1e-12:
                    raise ModelError(f"{source}: {where}<axis xyz=\"{axis.get('xyz')}\">: expected a non-zero axis")
        origin = joint.find("origin")
        if origin is not None:
            for attr in ("xyz", "rpy"):
                if origin.get(attr) is not None:
                    _floats(origin.get(attr), 3, source, f"{where}<origin>", attr)
        joints[name] = (jtype, ends[0], ends[1], lower, upper)
    if require_uar:
        if BODY_LINK not in links:
            raise ModelError(f"{source}: no <link name=\"{BODY_LINK}\">: expected the hub as the root link")
        if links[BODY_LINK] <= 0.0:
            raise ModelError(f"{source}: <link name=\"{BODY_LINK}\">: mass 0: expected the hub's mass > 0 kg")
        for name in ROTOR_NAMES + (EE_FRAME,):
            if name not in links:
                raise ModelError(f"{source}: no <link name=\"{name}\">: expected the frames "
                                 f"{', '.join(ROTOR_NAMES)} and {EE_FRAME}")
        for name in ARM_JOINT_NAMES:
            if name not in joints:
                raise ModelError(f"{source}: no <joint name=\"{name}\">: expected the arm joints "
                                 f"{' and '.join(ARM_JOINT_NAMES)}")
            if joints[name][0] != "revolute":
                raise ModelError(f"{source}: <joint name=\"{name}\">: type={joints[name][0]!r}: expected 'revolute'")
        for name in ROTOR_NAMES:
            parent = next((j[1] for j in joints.values() if j[2] == name), None)
            if parent is None:
                raise ModelError(f"{source}: <link name=\"{name}\"> has no joint: expected a fixed joint to {BODY_LINK!r}")
            if parent != BODY_LINK:
                raise ModelError(f"{source}: <link name=\"{name}\"> hangs from {parent!r}: expected {BODY_LINK!r}")
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise ModelError(f"{source}: links {roots} have no parent: expected exactly one root link")
    if require_uar and roots[0] != BODY_LINK:
        raise ModelError(f"{source}: root link is {roots[0]!r}: expected the hub {BODY_LINK!r}")
    return UrdfSummary(source=source, robot_name=root.get("name", ""), root_link=roots[0],
                       link_masses=links, joints=joints)


def payload_inertia(model: pin.Model, frame: str, mass: float) -> tuple[int, pin.Inertia]:
    """The joint carrying ``frame`` and a point mass ``mass`` (kg) at that frame's origin, in that joint's frame."""
    fid = model.getFrameId(frame)
    f = model.frames[fid]
    return f.parentJoint, pin.Inertia(float(mass), f.placement.translation.copy(), np.zeros((3, 3)))


def reroot_euler(fixed: pin.Model) -> pin.Model:
    """Put a fixed-base model under six single-DOF joints PX, PY, PZ, RZ, RY, RX (Eq. 1).

    Parameters
    ----------
    fixed : pinocchio.Model
        Model built without a root joint; its root link's inertia sits on the
        universe (joint 0).

    Returns
    -------
    pinocchio.Model
        Same bodies and frames; q starts with ``[x, y, z, psi, theta, phi]``.
    """
    chain = pin.Model()
    parent = 0
    for name, joint in _EULER_JOINTS:
        parent = chain.addJoint(parent, joint(), pin.SE3.Identity(), name)
    chain.addFrame(pin.Frame("euler_root", parent, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    model = pin.appendModel(chain, fixed, chain.getFrameId("euler_root"), pin.SE3.Identity())
    model.name = fixed.name
    return model


@dataclass(frozen=True)
class Robot:
    """The aerial robot: a Pinocchio model and every fact about it the rest of the toolkit needs.

    Built once by :func:`load_robot` from a URDF and a robot file (or the paper's parameters).

    Attributes
    ----------
    model : pinocchio.Model
        Built once; algorithms never change it.
    spec : RobotSpec
        The robot file (or the paper's robot) it was built from.
    params : VehicleParams or None
        The paper's parameters, when the robot is the paper's (None for a robot file).
    root : str
        ``"euler"`` or ``"freeflyer"``.
    payload_mass : float
        Point mass at the payload frame included in ``model``, kg.
    urdf_text : str
        The URDF the model was built from.
    urdf_source : str
        Its file name, or a note that it was generated from the parameters.
    rotors : RotorSet
        Rotor names, geometry, spin, coefficients, limits, the wrench and mixer matrices.
    joints : ArmJoints
        The arm's joints: names, channel names, limits, efforts, the limit spring-damper.
    nominal : NominalModel
        The controller's model at hover: M, G, weight, b0 per channel, hover thrusts.
    arm_tuning : ArmTuning
        The arm loop's tuning scenario (``uar tune --loop arm``): the description's ``[arm.tuning]``, checked
        against the arm's channels and limits, or :func:`uar_pin.robot.armtuning.default_arm_tuning`.
    arm_poses : ArmPoses
        The arm's rest and grasp poses in the pick-and-place mission (``uar mission``): the description's
        ``[arm.mission]``, checked against the arm's joints and limits, or
        :func:`uar_pin.robot.armposes.default_arm_poses`.
    origins : dict
        Where each fact came from (``"URDF"``, ``"robot file"``, ``"parameters"``, ``"robot file override"``).

    Everything downstream (plant, allocation, cascade, gains, scenarios, metrics,
    figures, code generation) reads these; none of it recomputes a robot fact.
    """

    model: pin.Model
    spec: RobotSpec = field(repr=False)
    params: VehicleParams | None
    root: str
    payload_mass: float
    urdf_text: str = field(repr=False)
    urdf_source: str
    rotors: RotorSet = field(repr=False)
    joints: ArmJoints = field(repr=False)
    nominal: NominalModel = field(repr=False)
    arm_tuning: ArmTuning = field(repr=False)
    arm_poses: ArmPoses = field(repr=False)
    origins: dict = field(repr=False, default_factory=dict)

    @property
    def channels(self) -> tuple[str, ...]:
        """The controller's channels, in q's order on the Euler root: x y z yaw pitch roll, then the joints."""
        return HUB_CHANNELS + self.joints.coordinates

    @property
    def loops(self) -> dict:
        """The cascade's loops and their channels: ``{"position": (...), "attitude": (...), "arm": (...)}``."""
        return {"position": HUB_CHANNELS[:3], "attitude": HUB_CHANNELS[3:], "arm": self.joints.coordinates}

    @property
    def gravity(self) -> float:
        """Gravitational acceleration, m/s^2."""
        return self.spec.gravity

    @property
    def weight(self) -> float:
        """Weight of the vehicle without its payload, N."""
        return self.nominal.weight

    def hover_thrust(self, payload_mass: float = 0.0, mass_scale: float = 1.0, gravity: bool = True) -> np.ndarray:
        """Per-rotor thrust (n,) N that holds the level robot, arm at zero, with ``payload_mass`` (kg) held and
        every body's mass times ``mass_scale``: the nominal hover thrusts scaled to that weight."""
        if not gravity:
            return np.zeros(self.rotors.count)
        total = mass_scale * (self.total_mass - self.payload_mass) + payload_mass
        return self.nominal.hover_thrust * (total * self.gravity / self.nominal.weight)

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """Names of the entries of q."""
        base = EULER_COORDINATES[:6] if self.root == "euler" else ("x", "y", "z", "qx", "qy", "qz", "qw")
        return base + self.joints.coordinates

    @property
    def rotor_frame_ids(self) -> tuple[int, ...]:
        """Frame ids of the rotors (only for rotors given as URDF frames)."""
        return tuple(self.model.getFrameId(n) for n in self.rotors.names)

    @property
    def body_frame(self) -> str:
        """The hub's frame (body axes; its origin should be the hub's CoM)."""
        return self.spec.hub

    @property
    def payload_frame(self) -> str:
        """The frame at which the payload is held (on the arm)."""
        return self.spec.payload_frame

    @property
    def ee_frame(self) -> str:
        """The arm's tool frame."""
        return self.spec.end_effector

    @property
    def ee_frame_id(self) -> int:
        return self.model.getFrameId(self.ee_frame)

    @property
    def body_frame_id(self) -> int:
        return self.model.getFrameId(self.body_frame)

    @property
    def payload_joint(self) -> int:
        """Index of the joint that carries the payload frame."""
        return self.model.frames[self.model.getFrameId(self.payload_frame)].parentJoint

    @property
    def total_mass(self) -> float:
        """Mass of everything in ``model``, payload included, kg."""
        return float(sum(i.mass for i in self.model.inertias))

    def neutral(self) -> np.ndarray:
        """Level hover pose at the origin with the arm at zero: q, shape (nq,)."""
        return pin.neutral(self.model)


def _build_model(text: str, source: str, *root_joint) -> pin.Model:
    """``pin.buildModelFromXML``, with a failure of Pinocchio's URDF parser reported as a ModelError naming the file.

    :func:`validate_urdf` catches what it knows first; this is for what only the parser finds.
    """
    try:
        return pin.buildModelFromXML(text, *root_joint)
    except (RuntimeError, ValueError) as exc:      # the parser's std::exception (e.g. a malformed number)
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ModelError(f"{source}: Pinocchio's URDF parser refused it ({reason}): expected a URDF the parser "
                         "accepts (its own messages, above, say where)") from exc


def _frame(model: pin.Model, name: str, where: str, source: str) -> int:
    """The id of frame ``name`` (a link or frame of the URDF), or a ModelError naming the robot file's key."""
    if not model.existFrame(name):
        links = sorted({f.name for f in model.frames if f.type == pin.FrameType.BODY})
        raise ModelError(f"{source}: {where} = {name!r}: expected a link or frame of the URDF (links: "
                         f"{', '.join(links[:12])}{', ...' if len(links) > 12 else ''})")
    return model.getFrameId(name)


def _rotor_frames(model: pin.Model, spec: RobotSpec, source: str) -> tuple[str, ...]:
    if spec.rotor_frames is not None:
        for name in spec.rotor_frames:
            _frame(model, name, "rotors.frames", source)
        return spec.rotor_frames
    names = sorted({f.name for f in model.frames if f.name.startswith(spec.rotor_prefix)})
    if not names:
        raise ModelError(f"{source}: rotors.prefix = {spec.rotor_prefix!r}: expected the prefix of the URDF's "
                         "rotor frames (no frame starts so)")
    return tuple(names)


def _read_rotor_geometry(model: pin.Model, spec: RobotSpec, source: str) -> tuple[tuple, RotorGeometry]:
    """Rotor names and geometry (body axes, neutral pose): from the rotor frames, or the robot file's poses."""
    if spec.rotor_poses is not None:
        names = tuple(f"pose{i + 1}" for i in range(len(spec.rotor_poses)))
        positions = np.array([p.position for p in spec.rotor_poses])
        axes = np.array([p.axis for p in spec.rotor_poses])
    else:
        names = _rotor_frames(model, spec, source)
        data = model.createData()
        pin.framesForwardKinematics(model, data, pin.neutral(model))
        oMb = data.oMf[model.getFrameId(spec.hub)]
        placements = [oMb.actInv(data.oMf[model.getFrameId(name)]) for name in names]
        positions = np.array([M.translation for M in placements])
        axes = np.array([M.rotation[:, 2] for M in placements])
    if len(spec.spin) != len(names):
        raise ModelError(f"{source}: rotors.spin = {list(spec.spin)}: expected {len(names)} entries, one per rotor "
                         f"({', '.join(names)})")
    for key in ("thrust_min", "thrust_max", "drag_to_thrust", "motor_time_constant", "thrust_coefficient"):
        if len(spec.per_rotor[key]) not in (1, len(names)):
            raise ModelError(f"{source}: rotors.{key} = {list(spec.per_rotor[key])}: expected one value or "
                             f"{len(names)}, one per rotor")
    for i in range(len(names)):
        for j in range(i):
            if np.linalg.norm(positions[i] - positions[j]) < 1e-6 and np.dot(axes[i], axes[j]) > 0.0 \
                    and spec.spin[i] == spec.spin[j]:
                raise ModelError(f"{source}: rotors {names[j]} and {names[i]} are at the same position "
                                 f"{np.round(positions[i], 4).tolist()} m with the same axis and spin: expected "
                                 "distinct rotors (a coaxial pair spins opposite ways)")
    return names, RotorGeometry(positions=positions, axes=axes, spin=np.array(spec.spin, dtype=float))


def _arm_joints(model: pin.Model, spec: RobotSpec, first: int, source: str) -> tuple[tuple, tuple, list]:
    """(joint names, channel names, joint ids) of the arm: a chain of 1-DOF joints from the hub outwards."""
    movable = [j for j in range(first, model.njoints)]
    given = spec.arm_joints if spec.arm_joints is not None else tuple(model.names[j] for j in movable)
    ids = []
    for name in given:
        if not model.existJointName(name):
            raise ModelError(f"{source}: arm.joints: {name!r}: expected a movable joint of the URDF (movable: "
                             f"{', '.join(model.names[j] for j in movable) or 'none'})")
        ids.append(model.getJointId(name))
    extra = [model.names[j] for j in movable if j not in ids]
    if extra:
        raise ModelError(f"{source}: arm.joints leaves out the movable joint {extra[0]!r}: expected every movable "
                         "joint of the URDF on the arm (fix the others in the URDF)")
    parent = first - 1      # the hub's joint (the root joint, or the last of the Euler chain)
    for name, j in zip(given, ids):
        if model.nvs[j] != 1:
            raise ModelError(f"{source}: arm joint {name!r} has {model.nvs[j]} degrees of freedom: expected 1 "
                             "(revolute, continuous or prismatic)")
        if model.parents[j] != parent:
            raise ModelError(f"{source}: arm joint {name!r} hangs from {model.names[model.parents[j]]!r}: expected a "
                             f"chain from the hub outwards ({model.names[parent]!r} comes before it)")
        parent = j
    names = spec.arm_names if spec.arm_names is not None else tuple(given)
    if len(names) != len(given):
        raise ModelError(f"{source}: arm.names = {list(names)}: expected {len(given)} names, one per arm joint")
    for joint in spec.overrides:
        if joint not in given:
            raise ModelError(f"{source}: [arm.override.{joint}]: expected one of the arm's joints {list(given)}")
    return tuple(given), tuple(names), ids


def load_robot(urdf_path: str | Path | None = None, root: str = "euler", payload_mass: float = 0.0,
               params: VehicleParams | None = None, robot_file: str | Path | RobotSpec | None = None) -> Robot:
    """Load an aerial robot as a Pinocchio model and its description.

    Parameters
    ----------
    urdf_path : str or Path, optional
        The paper's robot from another URDF file; by default the one generated from ``params`` (the same
        text as the committed ``urdf/uar.urdf``).
    root : {"euler", "freeflyer"}
        ``"euler"``: q = [x, y, z, psi, theta, phi, joints] (Eq. 1), nq = nv = 6 + joints.
        ``"freeflyer"``: q = [x, y, z, qx, qy, qz, qw, joints], nq = 7 + joints, nv = 6 + joints.
    payload_mass : float
        Point mass (kg) rigidly attached at the payload frame.
    params : VehicleParams, optional
        The paper's vehicle parameters; the packaged ones by default.
    robot_file : str, Path or RobotSpec, optional
        A robot file (:mod:`uar_pin.robot.robotfile`): any multirotor with an arm, from its URDF. Not with
        ``urdf_path`` or ``params``.

    Returns
    -------
    Robot

    Raises
    ------
    ModelError
        Unreadable or invalid URDF, a frame or joint the robot file names that the URDF lacks, an arm that
        is not a chain from the hub, a payload frame off the arm, a singular mass matrix, a rotor layout
        that cannot make the wrench, an unknown root, a negative payload.
    RobotFileError
        An invalid robot file.
    """
    if root not in ROOTS:
        raise ModelError(f"root={root!r}: expected one of {ROOTS}")
    if not (math.isfinite(payload_mass) and payload_mass >= 0.0):
        raise ModelError(f"payload_mass={payload_mass!r}: expected a finite mass >= 0 kg")
    if robot_file is not None:
        if urdf_path is not None or params is not None:
            raise ModelError(f"{robot_file}: a robot file names its own URDF: expected no urdf_path or params with it")
        spec = robot_file if isinstance(robot_file, RobotSpec) else read_robot_file(robot_file)
        source = str(spec.urdf)
        text = read_text(spec.urdf, "URDF", ModelError)
        validate_urdf(text, source, require_uar=False)
        where = spec.source
    else:
        params = params or default_params()
        spec = paper_robot_spec(params)
        if urdf_path is None:
            text, source = urdf_text(params), "<generated from the vehicle parameters>"
        else:
            source = str(urdf_path)
            text = read_text(urdf_path, "URDF", ModelError)
        validate_urdf(text, source)
        where = source

    def build(on_root: str) -> pin.Model:
        if on_root == "euler":
            m = reroot_euler(_build_model(text, source))
        else:
            m = _build_model(text, source, pin.JointModelFreeFlyer())
        m.gravity = pin.Motion(np.array([0.0, 0.0, -spec.gravity]), np.zeros(3))
        if payload_mass > 0.0:
            joint, inertia = payload_inertia(m, spec.payload_frame, payload_mass)
            m.inertias[joint] = m.inertias[joint] + inertia
        return m

    model = build(root)
    first = len(_EULER_JOINTS) + 1 if root == "euler" else 2          # the first joint after the hub's root
    hub = _frame(model, spec.hub, "robot.hub", where)
    if model.frames[hub].parentJoint != first - 1:
        raise ModelError(f"{where}: robot.hub = {spec.hub!r}: expected the URDF's root link or a link fixed to it "
                         f"(it moves with joint {model.names[model.frames[hub].parentJoint]!r})")
    end_effector = _frame(model, spec.end_effector, "robot.end_effector", where)
    payload = _frame(model, spec.payload_frame, "robot.payload_frame", where)
    names, geometry = _read_rotor_geometry(model, spec, where)
    rotors = RotorSet.build(names, geometry, spec.rotor_values("drag_to_thrust", len(names)),
                            spec.rotor_values("thrust_min", len(names)), spec.rotor_values("thrust_max", len(names)),
                            spec.rotor_values("motor_time_constant", len(names)),
                            spec.rotor_values("thrust_coefficient", len(names)))
    lag = rotors.motor_time_constant
    if np.any(lag > 0.0) and not np.all(lag > 0.0):
        raise ModelError(f"{where}: rotors.motor_time_constant = {lag.tolist()}: expected every rotor with a lag "
                         "(> 0 s) or none (0)")
    joint_names, channel_names, ids = _arm_joints(model, spec, first, where)
    for key, frame, name in (("end_effector", end_effector, spec.end_effector),
                             ("payload_frame", payload, spec.payload_frame)):
        if ids and model.frames[frame].parentJoint not in ids:
            raise ModelError(f"{where}: robot.{key} = {name!r}: expected a frame on the arm "
                             f"(it is on {model.names[model.frames[frame].parentJoint]!r})")
    # the arm's limits as the URDF states them (Pinocchio read them into the model), unless overridden
    iq = [model.joints[i].idx_q for i in ids]
    iv = [model.joints[i].idx_v for i in ids]
    values = {"lower": np.array(model.lowerPositionLimit[iq]), "upper": np.array(model.upperPositionLimit[iq]),
              "effort": np.array(model.effortLimit[iv]), "velocity": np.array(model.velocityLimit[iv])}
    origins = {"rotors": "robot file" if robot_file is not None else "parameters",
               "rotor geometry": "robot file" if spec.rotor_poses is not None else "URDF",
               **{f"{j}.{k}": "URDF" for j in joint_names for k in values}}
    for k, joint in enumerate(joint_names):
        for key, v in spec.overrides.get(joint, {}).items():
            values[key][k] = v
            origins[f"{joint}.{key}"] = "robot file override"
        if values["lower"][k] >= values["upper"][k]:
            raise ModelError(f"{where}: arm joint {joint!r}: lower = {values['lower'][k]!r} >= upper = "
                             f"{values['upper'][k]!r} rad: expected lower < upper")
    joints = ArmJoints(names=joint_names, coordinates=channel_names, limit_stiffness=spec.limit_stiffness,
                       limit_damping=spec.limit_damping, **values)
    # the arm's tuning steps and mission poses: the paper's in its parameter file, another robot's in its robot file
    described = Checker(ModelError, spec.source if robot_file is not None else params.source)
    described_in = "robot file" if robot_file is not None else "parameters"
    if spec.arm_tuning is not None:
        check_arm_tuning(described, spec.arm_tuning, joints)
        arm_tuning, origins["arm.tuning"] = spec.arm_tuning, described_in
    else:
        arm_tuning, origins["arm.tuning"] = default_arm_tuning(joints), "default rule"
    if spec.arm_poses is not None:
        check_arm_poses(described, spec.arm_poses, joints)
        arm_poses, origins["arm.mission"] = spec.arm_poses, described_in
    else:
        arm_poses, origins["arm.mission"] = default_arm_poses(joints), "default rule"
    # the controller's channels are the Euler root's coordinates: its nominal model is taken there
    euler = model if root == "euler" else build("euler")
    weight = (float(sum(i.mass for i in model.inertias)) - payload_mass) * spec.gravity
    nominal = nominal_model(euler, HUB_CHANNELS + channel_names, weight, rotors, where)
    return Robot(model=model, spec=spec, params=params, root=root, payload_mass=float(payload_mass),
                 urdf_text=text, urdf_source=source, rotors=rotors, joints=joints, nominal=nominal,
                 arm_tuning=arm_tuning, arm_poses=arm_poses, origins=origins)


def on_root(robot: Robot, root: str) -> Robot:
    """The same robot on ``root`` (``"euler"`` or ``"freeflyer"``): ``robot`` itself when it is on it, else loaded
    again from the same sources (its robot file, or the paper's parameters and URDF) with the same payload.

    Raises
    ------
    ModelError
        An unknown root.
    """
    if root not in ROOTS:
        raise ModelError(f"root={root!r}: expected one of {ROOTS}")
    if robot.root == root:
        return robot
    if robot.params is None:                               # from a robot file (its spec holds every fact)
        return load_robot(robot_file=robot.spec, root=root, payload_mass=robot.payload_mass)
    urdf = None if robot.urdf_source.startswith("<") else robot.urdf_source      # "<generated ...>": from params
    return load_robot(urdf, root=root, payload_mass=robot.payload_mass, params=robot.params)


def rotor_geometry(robot: Robot) -> RotorGeometry:
    """Rotor positions and thrust axes of ``robot`` in body axes (as read once into ``robot.rotors.geometry``)."""
    return robot.rotors.geometry
