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
from .nominal import ArmJoints, NominalModel, nominal_model
from .params import VehicleParams, check_inertia, default_params
from .rotors import RotorGeometry, RotorSet
from .urdf import ARM_JOINT_NAMES, BODY_LINK, EE_FRAME, ROTOR_NAMES, urdf_text

__all__ = [
    "ModelError",
    "Robot",
    "UrdfSummary",
    "EULER_COORDINATES",
    "CHANNELS",
    "LOOPS",
    "ROOTS",
    "validate_urdf",
    "load_robot",
    "payload_inertia",
    "reroot_euler",
    "RotorGeometry",
    "rotor_geometry",
]

EULER_COORDINATES = ("x", "y", "z", "psi", "theta", "phi", "eps1", "eps2")
# the controller's channels, one per coordinate of the Euler root in q's order (Eq. 1), grouped into the
# cascade's loops (Fig. 3); the angles are named as a flight stack names them
CHANNELS = ("x", "y", "z", "yaw", "pitch", "roll", "eps1", "eps2")
LOOPS = {"position": ("x", "y", "z"), "attitude": ("yaw", "pitch", "roll"), "arm": ("eps1", "eps2")}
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
    """The aerial robot: a Pinocchio model and the parameters it came from.

    Attributes
    ----------
    model : pinocchio.Model
        Built once; algorithms never change it.
    params : VehicleParams
        Rotor, limit and gravity parameters (and the ones the URDF was made from).
    root : str
        ``"euler"`` or ``"freeflyer"``.
    payload_mass : float
        Point mass at ``ee`` included in ``model``, kg.
    urdf_text : str
        The URDF the model was built from.
    urdf_source : str
        Its file name, or a note that it was generated from the parameters.
    rotors : RotorSet
        Rotor frames, geometry, spin, coefficients, limits, the wrench and mixer matrices.
    joints : ArmJoints
        The arm's joints: names, coordinates, limits, efforts, the limit spring-damper.
    nominal : NominalModel
        The controller's model at hover: M, G, weight, b0 per channel, hover thrusts.

    Everything downstream (plant, allocation, cascade, gains, scenarios, metrics,
    figures, code generation) reads these; none of it recomputes a robot fact.
    """

    model: pin.Model
    params: VehicleParams
    root: str
    payload_mass: float
    urdf_text: str = field(repr=False)
    urdf_source: str
    rotors: RotorSet = field(repr=False)
    joints: ArmJoints = field(repr=False)
    nominal: NominalModel = field(repr=False)

    @property
    def channels(self) -> tuple[str, ...]:
        """The controller's channels, in q's order on the Euler root: x y z yaw pitch roll, then the joints."""
        return CHANNELS

    @property
    def loops(self) -> dict:
        """The cascade's loops and their channels: ``{"position": (...), "attitude": (...), "arm": (...)}``."""
        return LOOPS

    @property
    def gravity(self) -> float:
        """Gravitational acceleration, m/s^2."""
        return self.params.gravity

    @property
    def weight(self) -> float:
        """Weight of the vehicle without its payload, N."""
        return self.nominal.weight

    def hover_thrust(self, payload_mass: float = 0.0, mass_scale: float = 1.0, gravity: bool = True) -> np.ndarray:
        """Per-rotor thrust (n,) N that holds the level robot, arm at zero, with ``payload_mass`` (kg) held and
        every body's mass times ``mass_scale``: the weight shared equally by the rotors (vertical thrust axes)."""
        g = self.gravity if gravity else 0.0
        total = mass_scale * (self.total_mass - self.payload_mass) + payload_mass
        return np.full(self.rotors.count, total * g / self.rotors.count)

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """Names of the entries of q."""
        if self.root == "euler":
            return EULER_COORDINATES
        return ("x", "y", "z", "qx", "qy", "qz", "qw", "eps1", "eps2")

    @property
    def rotor_frame_ids(self) -> tuple[int, ...]:
        return tuple(self.model.getFrameId(n) for n in self.rotors.names)

    @property
    def body_frame(self) -> str:
        """The hub's link (its origin is the hub's CoM; body axes)."""
        return BODY_LINK

    @property
    def payload_frame(self) -> str:
        """The frame at which the payload is held (the end effector)."""
        return EE_FRAME

    @property
    def ee_frame_id(self) -> int:
        return self.model.getFrameId(self.payload_frame)

    @property
    def body_frame_id(self) -> int:
        return self.model.getFrameId(self.body_frame)

    @property
    def payload_joint(self) -> int:
        """Index of the joint that carries ``ee`` (and so the payload)."""
        return self.model.frames[self.ee_frame_id].parentJoint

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


def load_robot(urdf_path: str | Path | None = None, root: str = "euler", payload_mass: float = 0.0,
               params: VehicleParams | None = None) -> Robot:
    """Load the aerial robot as a Pinocchio model.

    Parameters
    ----------
    urdf_path : str or Path, optional
        URDF file; by default the robot generated from ``params`` (the same
        text as the committed ``urdf/uar.urdf``).
    root : {"euler", "freeflyer"}
        ``"euler"``: q = [x, y, z, psi, theta, phi, eps1, eps2] (Eq. 1),
        nq = nv = 8. ``"freeflyer"``: q = [x, y, z, qx, qy, qz, qw, eps1, eps2],
        nq = 9, nv = 8.
    payload_mass : float
        Point mass (kg) rigidly attached at the ``ee`` frame.
    params : VehicleParams, optional
        Vehicle parameters; the packaged ones by default.

    Returns
    -------
    Robot

    Raises
    ------
    ModelError
        Unreadable or invalid URDF, unknown root, negative payload.
    """
    params = params or default_params()
    if root not in ROOTS:
        raise ModelError(f"root={root!r}: expected one of {ROOTS}")
    if not (math.isfinite(payload_mass) and payload_mass >= 0.0):
        raise ModelError(f"payload_mass={payload_mass!r}: expected a finite mass >= 0 kg")
    if urdf_path is None:
        text, source = urdf_text(params), "<generated from the vehicle parameters>"
    else:
        source = str(urdf_path)
        try:
            text = Path(urdf_path).read_text()
        except (OSError, UnicodeDecodeError) as exc:
            reason = exc.strerror if isinstance(exc, OSError) else "not UTF-8 text"
            raise ModelError(f"{source}: cannot read the URDF: {reason}") from None
    validate_urdf(text, source)

    def build(on_root: str) -> pin.Model:
        if on_root == "euler":
            m = reroot_euler(_build_model(text, source))
        else:
            m = _build_model(text, source, pin.JointModelFreeFlyer())
        m.gravity = pin.Motion(np.array([0.0, 0.0, -params.gravity]), np.zeros(3))
        if payload_mass > 0.0:
            joint, inertia = payload_inertia(m, EE_FRAME, payload_mass)
            m.inertias[joint] = m.inertias[joint] + inertia
        return m

    model = build(root)
    r = params.rotors
    rotors = RotorSet.build(ROTOR_NAMES, _read_rotor_geometry(model, BODY_LINK, ROTOR_NAMES, r.spin), r.drag_to_thrust,
                            r.thrust_min, r.thrust_max, r.motor_time_constant)
    # the arm's limits as the URDF states them (Pinocchio read them into the model)
    ids = [model.getJointId(name) for name in ARM_JOINT_NAMES]
    iq = [model.joints[i].idx_q for i in ids]
    iv = [model.joints[i].idx_v for i in ids]
    joints = ArmJoints(names=ARM_JOINT_NAMES, coordinates=EULER_COORDINATES[6:],
                       lower=np.array(model.lowerPositionLimit[iq]), upper=np.array(model.upperPositionLimit[iq]),
                       effort=np.array(model.effortLimit[iv]), velocity=np.array(model.velocityLimit[iv]),
                       limit_stiffness=params.arm.limit_stiffness, limit_damping=params.arm.limit_damping)
    # the controller's channels are the Euler root's coordinates: its nominal model is taken there
    euler = model if root == "euler" else build("euler")
    weight = (float(sum(i.mass for i in model.inertias)) - payload_mass) * params.gravity
    nominal = nominal_model(euler, CHANNELS, weight, rotors.count)
    return Robot(model=model, params=params, root=root, payload_mass=float(payload_mass),
                 urdf_text=text, urdf_source=source, rotors=rotors, joints=joints, nominal=nominal)


def rotor_geometry(robot: Robot) -> RotorGeometry:
    """Rotor positions and thrust axes of ``robot`` in body axes (as read once into ``robot.rotors.geometry``)."""
    return robot.rotors.geometry


def _read_rotor_geometry(model: pin.Model, body: str, rotors, spin) -> RotorGeometry:
    """Rotor positions and thrust axes from the rotor frames, in body axes at the neutral pose."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    oMb = data.oMf[model.getFrameId(body)]
    placements = [oMb.actInv(data.oMf[model.getFrameId(name)]) for name in rotors]
    return RotorGeometry(positions=np.array([M.translation for M in placements]),
                         axes=np.array([M.rotation[:, 2] for M in placements]),
                         spin=np.array(spin, dtype=float))
