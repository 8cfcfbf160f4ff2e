"""Pinocchio model -> MuJoCo MJCF with identical rigid-body dynamics (the benchmark peer's model).

:func:`mjcf_from_model` writes one MuJoCo ``<body>`` per Pinocchio joint (a
chain of massless joint bodies with identity placements becomes *one*
MuJoCo body carrying several joints), with the same placements, inertias,
joint axes and gravity, and with contacts, constraints, limits, springs and
dampers off. What is left in MuJoCo is the same rigid-body dynamics
``M(q) dv + b(q, v) = tau`` that Pinocchio's ``crba``/``nonLinearEffects``/
``aba`` compute, and ``tests/test_mjcf.py`` checks that they agree.

Coordinate map
--------------
Only single-DOF joints whose coordinate *is* the joint's displacement are
supported, so ``nq == nv`` and MuJoCo's state is Pinocchio's state with the
same order and the same meaning:

==============================================  ===========================  ========================
Pinocchio joint                                  MuJoCo joint                 ``qpos[k] == q[k]``
==============================================  ===========================  ========================
``JointModelPX`` / ``PY`` / ``PZ``               ``slide``, axis x / y / z    displacement, m
``JointModelRX`` / ``RY`` / ``RZ``               ``hinge``, axis x / y / z    angle, rad
``JointModelPrismaticUnaligned``                 ``slide``, its axis          displacement, m
``JointModelRevoluteUnaligned``                  ``hinge``, its axis          angle, rad
==============================================  ===========================  ========================

``data.qpos = q``, ``data.qvel = v`` and ``data.qfrc_applied = tau`` (or an
actuator-free ``qfrc``) then mean the same thing in both engines: MuJoCo's
``qM`` is Pinocchio's ``crba`` (plus ``model.armature`` on the diagonal in
both), ``qfrc_bias`` is ``nonLinearEffects`` and ``qacc`` is ``aba``. MuJoCo
joint ``k`` is named after Pinocchio joint ``k`` (``model.names``).

Not supported (:class:`MjcfError`): free-flyer (MuJoCo's free joint has
``qpos = [p, quat_wxyz]`` and ``qvel = [v_world, omega_body]``, Pinocchio's
``q = [p, quat_xyzw]`` and ``v = [v_body, omega_body]``), spherical, planar,
translation, universal, helical, composite and mimic joints, and the
unbounded revolute joints (``JointModelRUB*``, what Pinocchio makes of a
URDF ``continuous`` joint: ``q = [cos, sin]``, ``nq = 2``). That is why our
robot is supported with ``root="euler"`` (six single-DOF joints) and not
with ``root="freeflyer"``.

MuJoCo rules the generator works around
---------------------------------------
* Every *moving* body needs mass and all three principal moments of inertia
  above ``mjMINVAL`` (1e-15), even when the generalized mass matrix would be
  positive definite ("mass and inertia of moving bodies must be larger than
  mjMINVAL"). A tiny fake mass would change the dynamics, so instead a
  Pinocchio body whose spatial inertia is exactly zero is merged into its
  single child when the child's joint placement is the identity: the
  child's joint becomes the next joint of the same MuJoCo body. MuJoCo
  applies the joints of a body in the order they are written, each in the
  frame left by the previous one -- the same composition as Pinocchio's
  chain. The Euler root (PX, PY, PZ, RZ, RY, RX, all identity placements,
  the first five massless) becomes one body with six joints.
* A massless body that cannot be merged that way (no child, several
  children, a non-identity child placement) and a massive body with a
  principal moment <= 1e-15 (a point mass or a thin rod on its own joint)
  raise :class:`MjcfError`.
* The inertia of the universe (joint 0: links welded to the world) is
  dropped: it does not move, so it is not part of the dynamics.
* MuJoCo also refuses principal moments that violate ``A + B >= C``
  (checked here too; a body exactly on that boundary, like a thin plate,
  may still be refused by MuJoCo after its own eigendecomposition).
* ``fullinertia`` is about the centre of mass, in the body axes; MuJoCo
  diagonalises it at compile time (``body_inertia`` + ``body_iquat``).
  ``<compiler inertiafromgeom="false"/>`` keeps these explicit inertias;
  the file has no geoms at all.
* Quaternions are written ``w x y z`` (MuJoCo's order; Pinocchio stores
  ``x y z w``). Numbers are written with ``repr`` so they round-trip exactly.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from ..core.errors import UarError
__all__ = ["mjcf_from_model", "MjcfError", "full_mass_matrix"]

MJMINVAL = 1e-15  # MuJoCo's threshold for the mass and principal inertia of a moving body
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast", "discrete")

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
_SUPPORTED = ("JointModelPX/PY/PZ, JointModelRX/RY/RZ, JointModelPrismaticUnaligned and "
              "JointModelRevoluteUnaligned (single-DOF joints with q = displacement)")


class MjcfError(UarError):
    """A Pinocchio model that has no MuJoCo twin with identical dynamics; the message says which part and why."""


def _num(x: float) -> str:
    """Shortest text that parses back to exactly ``x`` ("1" rather than "1.0")."""
    x = float(x)
    if x == 0.0:
        return "0"
    text = repr(x)
    return text[:-2] if text.endswith(".0") else text


def _nums(xs) -> str:
    return " ".join(_num(x) for x in np.asarray(xs, dtype=float).ravel())


def _joint_kind(model: pin.Model, i: int) -> tuple[str, np.ndarray]:
    """MuJoCo joint type and axis (in the joint's own frame) of Pinocchio joint ``i``."""
    joint = model.joints[i]
    short = joint.shortname()
    if short in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return "slide", np.array(_AXES[short[-1]])
    if short in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return "hinge", np.array(_AXES[short[-1]])
    if short in ("JointModelPrismaticUnaligned", "JointModelRevoluteUnaligned"):
        axis = np.asarray(joint.extract().axis, dtype=float).ravel()
        return ("slide" if short.startswith("JointModelPrismatic") else "hinge"), axis
    hint = ""
    if short == "JointModelFreeFlyer":
        hint = (" (MuJoCo's free joint uses qpos = [p, quat wxyz], qvel = [world linear velocity, body angular"
                " velocity], not Pinocchio's q and v; for this project's robot use load_robot(root=\"euler\"))")
    elif short.startswith("JointModelRUB") or short == "JointModelRevoluteUnboundedUnaligned":
        hint = " (an unbounded revolute joint has q = [cos, sin], nq = 2; MuJoCo's hinge has one angle)"
    raise MjcfError(f"joint {i} {model.names[i]!r} is a {short} (nq={joint.nq}, nv={joint.nv}): cannot be written as"
                    f" a MuJoCo joint with the same q and v{hint}; supported: {_SUPPORTED}")


def _is_zero_inertia(inertia: pin.Inertia) -> bool:
    return bool(np.all(np.asarray(inertia.matrix()) == 0.0))


def _is_identity(placement: pin.SE3) -> bool:
    return bool(np.array_equal(placement.rotation, np.eye(3)) and not np.any(placement.translation))


def _body_name(model: pin.Model, j: int, used: set[str]) -> str:
    """Name of the BODY frame (link) on joint ``j``, else the joint's name; made unique, never 'world'."""
    name = model.names[j]
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint == j and _is_identity(f.placement):
            name = f.name
            break
    base, k = name, 1
    while name in used or name == "world":
        name, k = f"{base}_{k}", k + 1
    used.add(name)
    return name


def mjcf_from_model(model: pin.Model, timestep: float = 0.001, integrator: str = "RK4") -> str:
    """An MJCF document whose MuJoCo model has exactly the rigid-body dynamics of ``model``.

    Parameters
    ----------
    model : pinocchio.Model
        A tree of supported single-DOF joints (see the module docstring), for
        example ``uar_pin.load_robot(root="euler").model`` or a fixed-base arm
        from a URDF without continuous joints. Not modified.
    timestep : float
        ``<option timestep>``, s.
    integrator : str
        ``<option integrator>``: one of ``Euler``, ``RK4``, ``implicit``,
        ``implicitfast``, ``discrete`` (MuJoCo 4 keywords).

    Returns
    -------
    str
        MJCF XML. Load it with ``mujoco.MjModel.from_xml_string``. MuJoCo's
        ``qpos``/``qvel``/``qacc`` equal Pinocchio's ``q``/``v``/``dv`` entry
        by entry (``model.nq == model.nv``); MuJoCo joint ``k`` has the name
        of Pinocchio joint ``k + 1``; each MuJoCo body is named after the
        Pinocchio BODY frame (link) it carries. Gravity is
        ``model.gravity.linear``; contacts and constraints are disabled;
        joints are unlimited, without damping, friction or springs;
        ``model.armature`` becomes the joints' ``armature`` (Pinocchio's
        ``crba`` and MuJoCo's ``qM`` both add it to the diagonal).
        ``model.damping``, ``friction`` and the limits are not written
        (Pinocchio's dynamics algorithms do not use them either).

    Raises
    ------
    MjcfError
        An unsupported joint type (naming the joint index, name and type), a
        body MuJoCo would reject (massless and not mergeable into its child,
        or a principal moment of inertia <= 1e-15, or moments violating
        A + B >= C), a joint order MuJoCo would not reproduce, an angular
        gravity, a bad timestep or integrator.
    """
    if not (isinstance(timestep, (int, float)) and math.isfinite(timestep) and timestep > 0.0):
        raise MjcfError(f"timestep={timestep!r}: expected a finite time step > 0 s")
    if integrator not in INTEGRATORS:
        raise MjcfError(f"integrator={integrator!r}: expected one of {INTEGRATORS}")
    gravity = model.gravity
    if np.any(np.asarray(gravity.angular) != 0.0):
        raise MjcfError(f"model.gravity has an angular part {np.asarray(gravity.angular)}: MuJoCo's gravity is"
                        " a linear acceleration only")
    kinds = {i: _joint_kind(model, i) for i in range(1, model.njoints)}
    children = {i: [] for i in range(model.njoints)}
    for i in range(1, model.njoints):
        children[model.parents[i]].append(i)

    # Group joints into MuJoCo bodies: a massless joint body absorbs its only child when that child's
    # placement is the identity; the group's inertia and children are those of its last joint.
    groups: list[list[int]] = []
    group_of: dict[int, int] = {}
    for i in range(1, model.njoints):
        if i in group_of:
            continue
        chain = [i]
        while _is_zero_inertia(model.inertias[chain[-1]]):
            j = chain[-1]
            kids = children[j]
            why = None
            if not kids:
                why = "it has no child joint to merge with (its DOF would have no inertia at all)"
            elif len(kids) > 1:
                why = f"it has {len(kids)} child joints {kids}, so no single MuJoCo body can take its joint"
            elif not _is_identity(model.jointPlacements[kids[0]]):
                why = (f"the placement of its child joint {kids[0]} {model.names[kids[0]]!r} is not the identity,"
                       " so the two joints cannot share one MuJoCo body")
            if why:
                raise MjcfError(f"joint {j} {model.names[j]!r} ({model.joints[j].shortname()}) carries no mass and "
                                f"{why}; MuJoCo needs mass and inertia > {MJMINVAL:g} on every moving body and a"
                                " fake mass would change the dynamics")
            chain.append(kids[0])
        for j in chain:
            group_of[j] = len(groups)
        groups.append(chain)

    # MuJoCo numbers dofs in depth-first order of the XML tree; it must be Pinocchio's joint order.
    order: list[int] = []

    def visit(g: int) -> None:
        order.extend(groups[g])
        for kid in children[groups[g][-1]]:
            visit(group_of[kid])

    for root in children[0]:
        visit(group_of[root])
    if order != list(range(1, model.njoints)):
        raise MjcfError(f"the joints are not numbered depth-first (MuJoCo's dof order would be {order}): qpos would"
                        " not match q; rebuild the model with children added right after their parents")

    root_el = ET.Element("mujoco", model=model.name or "pinocchio_model")
    ET.SubElement(root_el, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    option = ET.SubElement(root_el, "option", timestep=_num(timestep), integrator=integrator,
                           gravity=_nums(gravity.linear))
    ET.SubElement(option, "flag", contact="disable", constraint="disable")
    world = ET.SubElement(root_el, "worldbody")
    used: set[str] = set()

    def emit(g: int, parent_el: ET.Element) -> None:
        chain = groups[g]
        last = chain[-1]
        placement = model.jointPlacements[chain[0]]
        quat = pin.Quaternion(placement.rotation)
        quat.normalize()
        attrs = {"name": _body_name(model, last, used)}
        if np.any(placement.translation):
            attrs["pos"] = _nums(placement.translation)
        if not _is_identity(pin.SE3(placement.rotation, np.zeros(3))):
            attrs["quat"] = _nums([quat.w, quat.x, quat.y, quat.z])
        body = ET.SubElement(parent_el, "body", attrs)
        inertia = model.inertias[last]
        I = np.asarray(inertia.inertia, dtype=float)
        I = 0.5 * (I + I.T)
        moments = np.linalg.eigvalsh(I)
        if inertia.mass <= MJMINVAL or moments.min() <= MJMINVAL:
            raise MjcfError(f"joint {last} {model.names[last]!r} carries mass {inertia.mass:g} kg with principal"
                            f" moments {np.array2string(moments, precision=3)} kg m^2: MuJoCo needs mass and every"
                            f" principal moment of a moving body > {MJMINVAL:g}")
        a, b, c = moments
        if a + b < c:
            raise MjcfError(f"joint {last} {model.names[last]!r}: principal moments"
                            f" {np.array2string(moments, precision=6)} kg m^2 violate A + B >= C: not a rigid"
                            " body's inertia, and MuJoCo refuses it (its 'balanceinertia' would change it)")
        ET.SubElement(body, "inertial", pos=_nums(inertia.lever), mass=_num(inertia.mass),
                      fullinertia=_nums([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))
        for j in chain:
            kind, axis = kinds[j]
            jattrs = {"name": model.names[j], "type": kind, "axis": _nums(axis)}
            armature = float(model.armature[model.joints[j].idx_v])
            if armature:
                jattrs["armature"] = _num(armature)
            ET.SubElement(body, "joint", jattrs)
        for kid in children[last]:
            emit(group_of[kid], body)

    for root in children[0]:
        emit(group_of[root], world)
    ET.indent(root_el, space="  ")
    return ET.tostring(root_el, encoding="unicode") + "\n"


def full_mass_matrix(mj, d) -> np.ndarray:
    """MuJoCo's dense mass matrix (nv x nv) of model ``mj`` in data ``d`` (after ``mj_forward``)."""
    import mujoco

    M = np.zeros((mj.nv, mj.nv))
    try:
        mujoco.mj_fullM(mj, d, M)        # MuJoCo >= 3.5 / 4.x: (m, d, dst)
    except TypeError:
        mujoco.mj_fullM(mj, M, d.qM)     # older: (m, dst, qM)
    return M
