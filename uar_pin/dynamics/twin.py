"""CasADi twin of a Pinocchio model: Pinocchio's recursive algorithms over ``casadi.SX``.

``pip install pin`` has no ``pinocchio.casadi`` (DESIGN.md), so this module
transcribes the algorithms themselves -- RNEA, CRBA, ABA,
``computeCoriolisMatrix``, ``computeGeneralizedGravity``, frame kinematics and
Jacobians -- walking ``model.parents``, ``model.jointPlacements`` and
``model.inertias``. The names follow ``pinocchio.casadi`` so that its users
recognise everything::

    cmodel = twin.Model(model)          # like model.cast[ca.SX]()
    cdata = cmodel.createData()
    tau = twin.rnea(cmodel, cdata, q, v, a)

Every constant of the model (placements, inertias, axes) is folded into the
expression graph, and bodies of zero mass are skipped, so the functions are
specialised to the one robot. Point masses (the payload) may carry a
*symbolic* mass, making the payload a run-time input of the same function.

Supported joints: revolute (X, Y, Z, unaligned), unbounded revolute (X, Y, Z,
unaligned; q = [cos, sin]), prismatic (X, Y, Z, unaligned), free-flyer
(q = [p, qx, qy, qz, qw], v in the local frame), spherical (q = quaternion)
and translation. Others raise :class:`UnsupportedJointError`.

Every function is checked against Pinocchio's numeric result in
``tests/test_twin.py`` on this robot and on example-robot-data robots.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import casadi as ca
import numpy as np
import pinocchio as pin

from ..core.errors import UarError
from . import spatial as sp

__all__ = [
    "UnsupportedJointError",
    "Model",
    "Data",
    "ReferenceFrame",
    "forwardKinematics",
    "updateFramePlacements",
    "framesForwardKinematics",
    "computeJointJacobians",
    "computeFrameJacobian",
    "rnea",
    "nonLinearEffects",
    "computeGeneralizedGravity",
    "gravity_torque",
    "crba",
    "aba",
    "computeCoriolisMatrix",
    "dynamics_functions",
    "frame_functions",
]


class UnsupportedJointError(UarError):
    """The model has a joint type the twin does not transcribe."""


ReferenceFrame = pin.ReferenceFrame

_AXES = {"X": np.array([1.0, 0, 0]), "Y": np.array([0, 1.0, 0]), "Z": np.array([0, 0, 1.0])}


@dataclass(frozen=True)
class _Joint:
    """One joint: how q maps to its placement and its motion subspace (local frame)."""

    kind: str          # "revolute", "revolute_unbounded", "prismatic", "freeflyer", "spherical", "translation"
    nq: int
    nv: int
    idx_q: int
    idx_v: int
    axis: np.ndarray | None = None

    def placement(self, q):
        """Joint transform (R, p) for the joint's slice of q."""
        Z = ca.SX.zeros(3, 1)
        if self.kind == "revolute":
            return sp.rotation_about(self.axis, ca.cos(q[0]), ca.sin(q[0])), Z
        if self.kind == "revolute_unbounded":
            return sp.rotation_about(self.axis, q[0], q[1]), Z
        if self.kind == "prismatic":
            return ca.SX.eye(3), q[0] * ca.SX(self.axis)
        if self.kind == "freeflyer":
            return sp.quaternion_to_matrix(q[3], q[4], q[5], q[6]), q[0:3]
        if self.kind == "spherical":
            return sp.quaternion_to_matrix(q[0], q[1], q[2], q[3]), Z
        if self.kind == "translation":
            return ca.SX.eye(3), q[0:3]
        raise AssertionError(self.kind)

    @property
    def S(self) -> ca.SX:
        """Motion subspace, 6 x nv (constant SX), in the joint's frame."""
        return ca.SX(self.S_np)

    @property
    def S_np(self) -> np.ndarray:
        """Motion subspace, 6 x nv, constant for every supported joint."""
        S = np.zeros((6, self.nv))
        if self.kind in ("revolute", "revolute_unbounded"):
            S[3:, 0] = self.axis
        elif self.kind == "prismatic":
            S[:3, 0] = self.axis
        elif self.kind == "freeflyer":
            S[:, :] = np.eye(6)
        elif self.kind == "spherical":
            S[3:, :] = np.eye(3)
        elif self.kind == "translation":
            S[:3, :] = np.eye(3)
        return S


# entries of a model's numbers below this (relative to their block's largest) are rounding residues, not facts
RESIDUE = 1e-12


def _clean(a, scale: float = 1.0) -> np.ndarray:
    """``a`` with its entries below :data:`RESIDUE` x ``scale`` made exact zeros.

    A URDF's ``rpy`` of a quarter or half turn gives rotation entries like ``cos(pi/2) = 6e-17``, and a CoM or an
    inertia moved through such rotations keeps residues like 1e-20; the graph folds exact zeros away, but a residue
    costs a multiplication and an addition wherever it appears. On the paper's robot they were 378 of its ode's
    1,561 operations (the arm joints' placements). Zeroing them changes the model by less than 1e-12 of each
    number (a rotation: 2e-16), far inside every equivalence the twin is tested to.
    """
    a = np.array(a, dtype=float)
    a[np.abs(a) < RESIDUE * scale] = 0.0
    return a


def _clean_inertia(Y: pin.Inertia) -> pin.Inertia:
    """``Y`` with its CoM residues (below 1e-12 m) and rotational-inertia residues (below 1e-12 of its largest entry)
    made zeros (:func:`_clean`)."""
    inertia = np.asarray(Y.inertia)
    return pin.Inertia(Y.mass, _clean(Y.lever), _clean(inertia, float(np.abs(inertia).max(initial=0.0))))


def _se3(M: pin.SE3) -> tuple[ca.SX, ca.SX]:
    """A numeric placement as constant SX (R 3x3, p 3x1, m), its rounding residues zeros (:func:`_clean`)."""
    return ca.SX(_clean(M.rotation)), ca.SX(_clean(M.translation).reshape(3, 1))


def _classify(jmodel, index: int, name: str) -> _Joint:
    short = jmodel.shortname()
    base = dict(nq=jmodel.nq, nv=jmodel.nv, idx_q=jmodel.idx_q, idx_v=jmodel.idx_v)
    for prefix, kind in (("JointModelRUB", "revolute_unbounded"), ("JointModelR", "revolute"),
                         ("JointModelP", "prismatic")):
        if short.startswith(prefix) and short[len(prefix):] in _AXES:
            return _Joint(kind, axis=_AXES[short[len(prefix):]], **base)
    unaligned = {"JointModelRevoluteUnaligned": "revolute", "JointModelRevoluteUnboundedUnaligned":
                 "revolute_unbounded", "JointModelPrismaticUnaligned": "prismatic"}
    if short in unaligned:
        axis = np.asarray(jmodel.extract().axis, dtype=float)
        return _Joint(unaligned[short], axis=axis / np.linalg.norm(axis), **base)
    simple = {"JointModelFreeFlyer": "freeflyer", "JointModelSpherical": "spherical",
              "JointModelTranslation": "translation"}
    if short in simple:
        return _Joint(simple[short], **base)
    raise UnsupportedJointError(
        f"joint {index} {name!r} is a {short}: expected revolute, prismatic, unbounded revolute, "
        "free-flyer, spherical or translation joints")


class Model:
    """Constants of a Pinocchio model, ready for symbolic algorithms.

    Parameters
    ----------
    model : pinocchio.Model
        Read, never modified.
    point_masses : sequence of (joint_index, lever, mass)
        Extra point masses rigidly attached to a joint: ``lever`` (3,) in
        that joint's frame (m), ``mass`` a float or a scalar ``casadi.SX``
        (kg) -- a symbolic mass makes it an input of every function built on
        this model.
    mass_scale, inertia_scale : float or casadi.SX
        Factors on every body's mass (centre of mass kept) and on every
        body's rotational inertia about its centre of mass -- a plant that
        differs from the nominal model; symbolic factors make them inputs.
        Point masses are not scaled.
    """

    def __init__(self, model: pin.Model, point_masses: Sequence = (), mass_scale=1.0, inertia_scale=1.0):
        self.model = model
        self.name = model.name
        self.nq, self.nv, self.njoints = model.nq, model.nv, model.njoints
        self.parents = [int(p) for p in model.parents]
        self.names = list(model.names)
        self.joints = [None] + [_classify(model.joints[i], i, model.names[i]) for i in range(1, model.njoints)]
        self.jointPlacements = [_se3(model.jointPlacements[i]) for i in range(model.njoints)]
        bodies = [_clean_inertia(Y) for Y in model.inertias]
        if isinstance(mass_scale, (int, float)) and isinstance(inertia_scale, (int, float)) \
                and mass_scale == 1.0 and inertia_scale == 1.0:
            self.inertias = [ca.SX(Y.matrix()) for Y in bodies]
        else:
            self.inertias = [ca.SX(bodies[0].matrix())] + [
                mass_scale * ca.SX(sp.inertia_matrix(Y.mass, Y.lever, np.zeros((3, 3))))
                + inertia_scale * ca.SX(sp.inertia_matrix(0.0, Y.lever, Y.inertia))
                for Y in bodies[1:]]
        for joint, lever, mass in point_masses:
            self.inertias[joint] = self.inertias[joint] + mass * ca.SX(sp.inertia_matrix(1.0, _clean(lever),
                                                                                          np.zeros((3, 3))))
        self.massless = [sp.is_constant_zero(Y) for Y in self.inertias]
        self.gravity = np.asarray(model.gravity.vector, dtype=float)
        self.frames = [(f.name, int(f.parentJoint)) + _se3(f.placement) for f in model.frames]
        # supports[i]: joints from the root to i, inclusive (universe excluded)
        self.supports = [[]]
        for i in range(1, model.njoints):
            self.supports.append(self.supports[self.parents[i]] + [i])
        self.subtree_nv = [0] * model.njoints
        for i in range(model.njoints - 1, 0, -1):
            self.subtree_nv[i] += self.joints[i].nv
            if self.parents[i] > 0:
                self.subtree_nv[self.parents[i]] += self.subtree_nv[i]

    def createData(self) -> "Data":
        return Data(self.njoints)

    def getFrameId(self, name: str) -> int:
        return self.model.getFrameId(name)

    def dofs(self, i: int) -> slice:
        """Slice of v belonging to joint i."""
        j = self.joints[i]
        return slice(j.idx_v, j.idx_v + j.nv)

    def qslice(self, i: int) -> slice:
        """Slice of q belonging to joint i."""
        j = self.joints[i]
        return slice(j.idx_q, j.idx_q + j.nq)


@dataclass
class Data:
    """Work space of the symbolic algorithms (lists indexed by joint, like ``pinocchio.Data``)."""

    njoints: int
    liMi: list = field(default_factory=list)
    oMi: list = field(default_factory=list)
    oMf: list = field(default_factory=list)
    v: list = field(default_factory=list)
    a: list = field(default_factory=list)
    f: list = field(default_factory=list)
    J: ca.SX | None = None
    tau: ca.SX | None = None
    g: ca.SX | None = None
    nle: ca.SX | None = None
    M: ca.SX | None = None
    C: ca.SX | None = None
    ddq: ca.SX | None = None


def _as_sx(x, n: int, what: str) -> ca.SX:
    x = ca.SX(x)
    if x.shape != (n, 1):
        raise ValueError(f"{what} has shape {x.shape}: expected ({n}, 1)")
    return x


def _placements(cmodel: Model, data: Data, q) -> None:
    data.liMi = [(ca.SX.eye(3), ca.SX.zeros(3, 1))] + [None] * (cmodel.njoints - 1)
    data.oMi = [(ca.SX.eye(3), ca.SX.zeros(3, 1))] + [None] * (cmodel.njoints - 1)
    for i in range(1, cmodel.njoints):
        joint_M = cmodel.joints[i].placement(q[cmodel.qslice(i)])
        data.liMi[i] = sp.compose(cmodel.jointPlacements[i], joint_M)
        data.oMi[i] = sp.compose(data.oMi[cmodel.parents[i]], data.liMi[i])


def forwardKinematics(cmodel: Model, data: Data, q) -> None:
    """Placements ``data.liMi`` and ``data.oMi`` of every joint at configuration q."""
    _placements(cmodel, data, _as_sx(q, cmodel.nq, "q"))


def updateFramePlacements(cmodel: Model, data: Data) -> list:
    """``data.oMf`` from ``data.oMi`` (call :func:`forwardKinematics` first)."""
    data.oMf = [sp.compose(data.oMi[parent], (R, p)) for _, parent, R, p in cmodel.frames]
    return data.oMf


def framesForwardKinematics(cmodel: Model, data: Data, q) -> list:
    """Placements ``data.oMf`` of every frame at configuration q: list of (R (3x3), p (3x1))."""
    forwardKinematics(cmodel, data, q)
    return updateFramePlacements(cmodel, data)


def computeJointJacobians(cmodel: Model, data: Data, q) -> ca.SX:
    """Joint Jacobians in the world frame: ``data.J`` (6 x nv), column k = world motion of dof k."""
    forwardKinematics(cmodel, data, q)
    cols = [None] * cmodel.nv
    for i in range(1, cmodel.njoints):
        Sw = [sp.act_motion(data.oMi[i], ca.SX(s)) for s in cmodel.joints[i].S_np.T]
        for k, col in zip(range(cmodel.joints[i].idx_v, cmodel.joints[i].idx_v + cmodel.joints[i].nv), Sw):
            cols[k] = col
    data.J = ca.horzcat(*cols)
    return data.J


def computeFrameJacobian(cmodel: Model, data: Data, q, frame_id: int,
                         reference_frame=ReferenceFrame.LOCAL) -> ca.SX:
    """Jacobian (6 x nv) of frame ``frame_id``, as ``pinocchio.computeFrameJacobian``.

    ``reference_frame``: ``LOCAL`` (the frame's own axes and origin), ``WORLD``
    (world axes, the twist of the point at the world origin) or
    ``LOCAL_WORLD_ALIGNED`` (world axes, the frame's origin).
    """
    J = computeJointJacobians(cmodel, data, q)
    _, parent, R, p = cmodel.frames[frame_id]
    oMf = sp.compose(data.oMi[parent], (R, p))
    support = {k for i in cmodel.supports[parent] for k in range(cmodel.dofs(i).start, cmodel.dofs(i).stop)}
    cols = []
    for k in range(cmodel.nv):
        col = J[:, k] if k in support else ca.SX.zeros(6, 1)
        if k in support and reference_frame == ReferenceFrame.LOCAL:
            col = sp.act_inv_motion(oMf, col)
        elif k in support and reference_frame == ReferenceFrame.LOCAL_WORLD_ALIGNED:
            col = ca.vertcat(col[0:3] - ca.cross(oMf[1], col[3:6]), col[3:6])
        cols.append(col)
    return ca.horzcat(*cols)


def rnea(cmodel: Model, data: Data, q, v, a) -> ca.SX:
    """Inverse dynamics ``tau = M(q) a + C(q, v) v + G(q)`` (recursive Newton-Euler, local frames)."""
    q = _as_sx(q, cmodel.nq, "q")
    v = _as_sx(v, cmodel.nv, "v")
    a = _as_sx(a, cmodel.nv, "a")
    _placements(cmodel, data, q)
    n = cmodel.njoints
    data.v = [ca.SX.zeros(6, 1)] + [None] * (n - 1)
    data.a = [ca.SX(-cmodel.gravity)] + [None] * (n - 1)
    data.f = [None] * n
    for i in range(1, n):
        S = cmodel.joints[i].S
        dofs = cmodel.dofs(i)
        vJ = ca.mtimes(S, v[dofs])
        parent = cmodel.parents[i]
        data.v[i] = vJ + (sp.act_inv_motion(data.liMi[i], data.v[parent]) if parent > 0 else 0)
        data.a[i] = (ca.mtimes(S, a[dofs]) + sp.motion_cross(data.v[i], vJ)
                     + sp.act_inv_motion(data.liMi[i], data.a[parent]))
        Y = cmodel.inertias[i]
        data.f[i] = (ca.SX.zeros(6, 1) if cmodel.massless[i] else
                     ca.mtimes(Y, data.a[i]) + sp.force_cross(data.v[i], ca.mtimes(Y, data.v[i])))
    tau = [None] * cmodel.nv
    for i in range(n - 1, 0, -1):
        t = ca.mtimes(cmodel.joints[i].S.T, data.f[i])
        for k, row in zip(range(cmodel.dofs(i).start, cmodel.dofs(i).stop), range(t.shape[0])):
            tau[k] = t[row]
        parent = cmodel.parents[i]
        if parent > 0:
            data.f[parent] = data.f[parent] + sp.act_force(data.liMi[i], data.f[i])
    data.tau = ca.vertcat(*tau)
    return data.tau


def nonLinearEffects(cmodel: Model, data: Data, q, v) -> ca.SX:
    """Coriolis, centrifugal and gravity terms ``C(q, v) v + G(q)``."""
    data.nle = rnea(cmodel, data, q, v, ca.SX.zeros(cmodel.nv, 1))
    return data.nle


def computeGeneralizedGravity(cmodel: Model, data: Data, q) -> ca.SX:
    """Generalized gravity ``G(q)`` (Eq. 19)."""
    zero = ca.SX.zeros(cmodel.nv, 1)
    data.g = rnea(cmodel, data, q, zero, zero)
    return data.g


def crba(cmodel: Model, data: Data, q) -> ca.SX:
    """Joint-space inertia matrix ``M(q)`` (composite rigid body algorithm), full and symmetric."""
    _placements(cmodel, data, _as_sx(q, cmodel.nq, "q"))
    n, nv = cmodel.njoints, cmodel.nv
    Ycrb = list(cmodel.inertias)
    M = ca.SX.zeros(nv, nv)
    for i in range(n - 1, 0, -1):
        di = cmodel.dofs(i)
        F = ca.mtimes(Ycrb[i], cmodel.joints[i].S)   # 6 x nv_i, in frame i
        j = i
        while j > 0:
            dj = cmodel.dofs(j)
            block = ca.mtimes(cmodel.joints[j].S.T, F)
            M[dj, di] = block
            M[di, dj] = block.T
            parent = cmodel.parents[j]
            if parent > 0:
                F = ca.mtimes(sp.force_transform(data.liMi[j]), F)
            j = parent
        parent = cmodel.parents[i]
        if parent > 0 and not sp.is_constant_zero(Ycrb[i]):
            X = sp.force_transform(data.liMi[i])
            Ycrb[parent] = Ycrb[parent] + sp.congruence(X, Ycrb[i])
    data.M = M
    return M


def _solve(D, b):
    """``D^-1 b`` for the small symmetric positive-definite ``D = S^T Ia S`` of one joint.

    A scalar division for one-dof joints; otherwise an LDL^T factorisation
    written out entry by entry (a fraction of the operations of CasADi's
    general symbolic ``solve``, which pivots for unsymmetric matrices).
    """
    n = D.shape[0]
    if n == 1:
        return b / D
    L = [[None] * n for _ in range(n)]
    d = [None] * n
    for j in range(n):
        Ld = [L[j][k] * d[k] for k in range(j)]        # row j of L D, shared by the rest of column j
        dj = D[j, j] - sum(L[j][k] * Ld[k] for k in range(j))
        d[j] = dj
        for i in range(j + 1, n):
            L[i][j] = (D[i, j] - sum(L[i][k] * Ld[k] for k in range(j))) / dj
    cols = []
    for c in range(b.shape[1]):
        z = [None] * n
        for i in range(n):                       # L z = b
            z[i] = b[i, c] - sum(L[i][k] * z[k] for k in range(i))
        z = [z[i] / d[i] for i in range(n)]      # D w = z
        x = [None] * n
        for i in reversed(range(n)):             # L^T x = w
            x[i] = z[i] - sum(L[k][i] * x[k] for k in range(i + 1, n))
        cols.append(ca.vertcat(*x))
    return ca.horzcat(*cols)


def _massless_root_chain(cmodel: Model) -> int:
    """The first body with mass, ``k``, when the joints before it are a *massless root chain*, else 0.

    That is: joints ``1 .. k-1`` carry no mass, each is the only child of the one before (joint 1 of the universe)
    and has one dof, joint ``k`` hangs from ``k-1``, and the chain's dofs -- three prismatic, then three revolute,
    joint ``k`` among them -- are six: the Euler root of :mod:`uar_pin.robot.model` (x, y, z, yaw, pitch, roll)
    with the hub as joint ``k``. The chain then moves the hub like a free body, with a 6 x 6 motion subspace
    ``S(q)`` in the hub's frame; :func:`aba` inverts it instead of eliminating the chain one massless joint at a
    time.
    """
    joints, parents = cmodel.joints, cmodel.parents
    children = [[] for _ in range(cmodel.njoints)]
    for i in range(1, cmodel.njoints):
        children[parents[i]].append(i)
    for k in range(1, cmodel.njoints):
        if parents[k] != k - 1 or joints[k].nv != 1 or children[k - 1] != [k]:
            return 0
        if not cmodel.massless[k]:
            kinds = [joints[i].kind for i in range(1, k + 1)]
            return k if kinds == ["prismatic"] * 3 + ["revolute"] * 3 else 0
    return 0


def _inverse3(A) -> ca.SX:
    """``A^-1`` of a 3 x 3 SX: ``A^T`` when ``A`` is a rotation (checked numerically at seeded points), else its
    adjugate over its determinant (Cramer: no pivoting, for the well-conditioned Euler-rate matrix away from
    pitch +-90 deg)."""
    syms = ca.symvar(A)
    f = ca.Function("A", syms, [A])
    rng = np.random.default_rng(0)
    points = [np.array(f(*rng.uniform(-3.0, 3.0, len(syms)))) for _ in range(3)]
    if all(np.allclose(P.T @ P, np.eye(3), atol=1e-13) for P in points):
        return A.T
    cof = ca.SX.zeros(3, 3)
    for i in range(3):
        for j in range(3):
            r = [x for x in range(3) if x != i]
            c = [x for x in range(3) if x != j]
            cof[i, j] = (-1) ** (i + j) * (A[r[0], c[0]] * A[r[1], c[1]] - A[r[0], c[1]] * A[r[1], c[0]])
    det = A[0, 0] * cof[0, 0] + A[0, 1] * cof[0, 1] + A[0, 2] * cof[0, 2]
    return cof.T * (1 / det)


def _inverse_spd3(M) -> ca.SX:
    """``M^-1`` of a symmetric positive-definite 3 x 3 SX: its cofactors over its determinant (Cramer)."""
    c00 = M[1, 1] * M[2, 2] - M[1, 2] * M[1, 2]
    c01 = M[1, 2] * M[0, 2] - M[0, 1] * M[2, 2]
    c02 = M[0, 1] * M[1, 2] - M[1, 1] * M[0, 2]
    c11 = M[0, 0] * M[2, 2] - M[0, 2] * M[0, 2]
    c12 = M[0, 1] * M[0, 2] - M[0, 0] * M[1, 2]
    c22 = M[0, 0] * M[1, 1] - M[0, 1] * M[0, 1]
    det = M[0, 0] * c00 + M[0, 1] * c01 + M[0, 2] * c02
    i00, i01, i02, i11, i12, i22 = (x / det for x in (c00, c01, c02, c11, c12, c22))
    return ca.vertcat(ca.horzcat(i00, i01, i02), ca.horzcat(i01, i11, i12), ca.horzcat(i02, i12, i22))


def _solve_spd6(D, b) -> ca.SX:
    """``D^-1 b`` for a symmetric positive-definite 6 x 6 ``D`` (a free body's articulated inertia): by its 3 x 3
    blocks ``[[A, B], [B^T, C]]``, the Schur complement ``C - B^T A^-1 B`` and two 3 x 3 inverses (:func:
    `_inverse_spd3`).

    About as many operations as the LDL^T of :func:`_solve`, but its chain of dependent operations is a third as
    long: the LDL^T's six pivots divide one after another, here two divisions do (the dynamics run each stage's
    operations in sequence, so the chain, not the count, sets the time)."""
    A, B, C = D[0:3, 0:3], D[0:3, 3:6], D[3:6, 3:6]
    Ai = _inverse_spd3(A)
    P = ca.mtimes(Ai, B)                                     # A^-1 B
    Sc = ca.SX.zeros(3, 3)                                   # C - B^T A^-1 B, symmetric
    for i in range(3):
        for j in range(i, 3):
            Sc[i, j] = C[i, j] - ca.dot(B[:, i], P[:, j])
            Sc[j, i] = Sc[i, j]
    Si = _inverse_spd3(Sc)
    y = ca.mtimes(Ai, b[0:3, :])
    x2 = ca.mtimes(Si, b[3:6, :] - ca.mtimes(B.T, y))
    return ca.vertcat(y - ca.mtimes(P, x2), x2)


def aba(cmodel: Model, data: Data, q, v, tau, fext: dict | None = None) -> ca.SX:
    """Forward dynamics ``ddq = M^-1 (tau - C v - G)`` (articulated body algorithm, local frames).

    ``fext``: external wrenches on the bodies, ``{joint index: 6-vector [f; n]}`` in that joint's frame, as
    ``pinocchio.aba``'s ``fext`` (its missing entries zero). A wrench on a body enters the recursion once, where
    mapping it through the Jacobian to ``tau`` and back costs a product each way.

    On a massless root chain (:func:`_massless_root_chain`: the Euler root) the chain's six dofs are solved at
    once in the hub's frame, ``S ddq_root = Ia^-1 (S^-T tau_root - pA) - a0`` with ``a0`` the hub's acceleration
    at ``ddq_root = 0`` (:func:`_root_chain_accelerations`), rather than eliminating the six joints one at a time;
    a root joint of several dofs (the free-flyer) takes one solve of ``u - U^T a`` instead of ``D^-1 U^T`` in full.
    The same dynamics in fewer and shorter-chained operations: the paper's robot's ABA 920 -> 793 operations on
    the Euler root (its plant's ode 1,120 -> 993; x8_arm3's 1,349 -> 1,208; on the free-flyer root 1,233 -> 1,011).
    """
    q = _as_sx(q, cmodel.nq, "q")
    v = _as_sx(v, cmodel.nv, "v")
    tau = _as_sx(tau, cmodel.nv, "tau")
    _placements(cmodel, data, q)
    n = cmodel.njoints
    fext = {int(i): ca.SX(f) for i, f in (fext or {}).items()}
    if any(not 0 < i < n or f.shape != (6, 1) for i, f in fext.items()):
        raise ValueError(f"fext: expected {{joint in 1..{n - 1}: 6-vector}}, got {sorted(fext)}")
    root = _massless_root_chain(cmodel)
    if any(i < root for i in fext):          # a wrench on the chain's massless joints: the joint-by-joint path
        root = 0
    vel = [ca.SX.zeros(6, 1)] + [None] * (n - 1)
    c = [None] * n
    Ia = list(cmodel.inertias)
    pA = [None] * n
    for i in range(1, n):
        S = cmodel.joints[i].S
        vJ = ca.mtimes(S, v[cmodel.dofs(i)])
        parent = cmodel.parents[i]
        vel[i] = vJ + (sp.act_inv_motion(data.liMi[i], vel[parent]) if parent > 0 else 0)
        c[i] = sp.motion_cross(vel[i], vJ)
        pA[i] = (ca.SX.zeros(6, 1) if cmodel.massless[i] else
                 sp.force_cross(vel[i], ca.mtimes(Ia[i], vel[i])))
        if i in fext:
            pA[i] = pA[i] - fext[i]
    U, Dinv_u, Dinv_Ut = [None] * n, [None] * n, [None] * n
    for i in range(n - 1, root, -1):
        S = cmodel.joints[i].S
        U[i] = ca.mtimes(Ia[i], S)
        D = ca.mtimes(S.T, U[i])
        u = tau[cmodel.dofs(i)] - ca.mtimes(S.T, pA[i])
        parent = cmodel.parents[i]
        if parent == 0:                      # a root joint: one solve, in the forward pass below
            Dinv_u[i] = (D, u)
            continue
        Dinv_u[i] = _solve(D, u)
        Dinv_Ut[i] = _solve(D, U[i].T)
        Ia_a = sp.symmetric_minus_product(Ia[i], U[i], Dinv_Ut[i])
        pa = pA[i] + ca.mtimes(Ia_a, c[i]) + ca.mtimes(U[i], Dinv_u[i])
        X = sp.force_transform(data.liMi[i])
        Ia[parent] = Ia[parent] + sp.congruence(X, Ia_a)
        pA[parent] = pA[parent] + sp.act_force(data.liMi[i], pa)
    acc = [ca.SX(-cmodel.gravity)] + [None] * (n - 1)
    ddq = [None] * cmodel.nv
    if root:
        ddq[0:root], acc[root] = _root_chain_accelerations(cmodel, data, c, Ia[root], pA[root], tau, root)
    for i in range(root + 1, n):
        S = cmodel.joints[i].S
        parent = cmodel.parents[i]
        a_i = sp.act_inv_motion(data.liMi[i], acc[parent]) + c[i]
        if parent == 0:                      # D^-1 (u - U^T a) once, not D^-1 U^T in full for a known a
            D, u = Dinv_u[i]
            b = u - ca.mtimes(U[i].T, a_i)
            qdd = _solve_spd6(D, b) if D.shape[0] == 6 else _solve(D, b)
        else:
            qdd = Dinv_u[i] - ca.mtimes(Dinv_Ut[i], a_i)
        acc[i] = a_i + ca.mtimes(S, qdd)
        for k, row in zip(range(cmodel.dofs(i).start, cmodel.dofs(i).stop), range(qdd.shape[0])):
            ddq[k] = qdd[row]
    data.ddq = ca.vertcat(*ddq)
    return data.ddq


def _root_chain_accelerations(cmodel: Model, data: Data, c: list, Ia, pA, tau, k: int):
    """The six root accelerations of a massless root chain ending at the hub ``k``, and the hub's acceleration.

    The chain carries no mass, so the wrench it passes to the hub's subtree is one ``f`` (hub frame) with
    ``tau_root = S^T f``, ``S = [[A, B], [0, C]]`` the chain's motion subspace in the hub's frame (prismatic
    columns ``A``, revolute ``[B; C]``); the hub obeys ``f = Ia a + pA`` with ``a = a0 + S ddq_root``.
    """
    assert [cmodel.joints[j].idx_v for j in range(1, k + 1)] == list(range(k))   # one dof each, in order
    cols, a0 = [None] * k, ca.SX(-cmodel.gravity)
    M = (ca.SX.eye(3), ca.SX.zeros(3, 1))            # the hub's placement in frame j, j = k, k-1, ..., 1
    for j in range(k, 0, -1):
        cols[j - 1] = sp.act_inv_motion(M, cmodel.joints[j].S)
        M = sp.compose(data.liMi[j], M)
    for j in range(1, k + 1):                         # the hub's acceleration with the chain's ddq = 0
        a0 = sp.act_inv_motion(data.liMi[j], a0) + c[j]
    S = ca.horzcat(*cols)
    A, B, C = S[0:3, 0:3], S[0:3, 3:6], S[3:6, 3:6]
    assert sp.is_constant_zero(S[3:6, 0:3])           # prismatic columns never turn the hub
    Ai, Ci = _inverse3(A), _inverse3(C)
    t_lin, t_ang = tau[0:3], tau[3:6]
    f_lin = ca.mtimes(Ai.T, t_lin)                    # f = S^-T tau_root
    f_ang = ca.mtimes(Ci.T, t_ang - ca.mtimes(B.T, f_lin))
    a = _solve_spd6(Ia, ca.vertcat(f_lin, f_ang) - pA)
    rel = a - a0                                      # = S ddq_root
    dd_ang = ca.mtimes(Ci, rel[3:6])
    dd_lin = ca.mtimes(Ai, rel[0:3] - ca.mtimes(B, dd_ang))
    return [dd_lin[0], dd_lin[1], dd_lin[2], dd_ang[0], dd_ang[1], dd_ang[2]], a


def computeCoriolisMatrix(cmodel: Model, data: Data, q, v) -> ca.SX:
    """Coriolis matrix ``C(q, v)`` in Pinocchio's convention.

    ``C v`` is the velocity-product term of RNEA and ``dM/dt - 2 C`` is skew
    symmetric. Transcribes Pinocchio's ``computeCoriolisMatrix`` (world-frame
    quantities, the body-level factor ``B_i = Y_i.variation(v_i / 2) +
    crf(h_i / 2)`` summed over subtrees); for a free-flyer, whose velocity is
    not a coordinate derivative, this differs from the Christoffel-symbol C.
    """
    q = _as_sx(q, cmodel.nq, "q")
    v = _as_sx(v, cmodel.nv, "v")
    _placements(cmodel, data, q)
    n, nv = cmodel.njoints, cmodel.nv
    oY = [None] * n
    B = [None] * n
    vloc = [ca.SX.zeros(6, 1)] + [None] * (n - 1)
    J = [None] * nv
    dJ = [None] * nv
    for i in range(1, n):
        S = cmodel.joints[i].S
        parent = cmodel.parents[i]
        vloc[i] = ca.mtimes(S, v[cmodel.dofs(i)]) + (
            sp.act_inv_motion(data.liMi[i], vloc[parent]) if parent > 0 else 0)
        Xf = sp.force_transform(data.oMi[i])
        oY[i] = sp.congruence(Xf, cmodel.inertias[i])
        ov = sp.act_motion(data.oMi[i], vloc[i])
        oh = ca.mtimes(oY[i], ov)
        for k, s in zip(range(cmodel.dofs(i).start, cmodel.dofs(i).stop), cmodel.joints[i].S_np.T):
            J[k] = sp.act_motion(data.oMi[i], ca.SX(s))
            dJ[k] = sp.motion_cross(ov, J[k])
        half_v, half_h = 0.5 * ov, 0.5 * oh
        variation = ca.mtimes(sp.force_cross_matrix(half_v), oY[i]) - ca.mtimes(oY[i], sp.motion_cross_matrix(half_v))
        cross_h = ca.SX.zeros(6, 6)
        cross_h[0:3, 3:6] = -sp.skew(half_h[0:3])
        cross_h[3:6, 0:3] = -sp.skew(half_h[0:3])
        cross_h[3:6, 3:6] = -sp.skew(half_h[3:6])
        B[i] = variation + cross_h
    C = ca.SX.zeros(nv, nv)
    dFdv = [None] * nv
    for i in range(n - 1, 0, -1):
        di = cmodel.dofs(i)
        J_i = ca.horzcat(*J[di])
        dJ_i = ca.horzcat(*dJ[di])
        F = ca.mtimes(oY[i], dJ_i) + ca.mtimes(B[i], J_i)
        for k, col in zip(range(di.start, di.stop), range(F.shape[1])):
            dFdv[k] = F[:, col]
        sub = range(di.start, di.start + cmodel.subtree_nv[i])
        C[di, di.start:di.start + cmodel.subtree_nv[i]] = ca.mtimes(J_i.T, ca.horzcat(*[dFdv[k] for k in sub]))
        Ag_i = ca.mtimes(oY[i], J_i)
        JtB = ca.mtimes(J_i.T, B[i])
        for j in cmodel.supports[cmodel.parents[i]]:
            for k in range(cmodel.dofs(j).start, cmodel.dofs(j).stop):
                C[di, k] = ca.mtimes(Ag_i.T, dJ[k]) + ca.mtimes(JtB, J[k])
        parent = cmodel.parents[i]
        if parent > 0:
            oY[parent] = oY[parent] + oY[i]
            B[parent] = B[parent] + B[i]
    data.C = C
    return C


def _robot_parts(robot_or_model):
    """(pinocchio model, point masses, symbolic payload or None) for a Robot or a bare pinocchio.Model."""
    if isinstance(robot_or_model, pin.Model):
        return robot_or_model, (), None
    from ..robot.model import payload_inertia  # a Robot: payload at its payload frame

    robot = robot_or_model
    mp = ca.SX.sym("payload_mass")
    joint, inertia = payload_inertia(robot.model, robot.payload_frame, 1.0)
    lever = inertia.lever
    # the robot's model may already hold a numeric payload: remove it, the input replaces it
    points = [(joint, lever, mp - robot.payload_mass)]
    return robot.model, points, mp


def gravity_torque(model: pin.Model, q) -> ca.SX:
    """Generalized gravity ``G(q)`` (nv) of a ``pinocchio.Model`` as an expression in ``q`` (SX or numbers).

    The one term a controller needs from the dynamics (e.g. the arm's gravity torque at the
    measured pose), without building every :func:`dynamics_functions`.
    """
    cmodel = Model(model)
    return computeGeneralizedGravity(cmodel, cmodel.createData(), q)


def dynamics_functions(robot_or_model) -> dict[str, ca.Function]:
    """The rigid-body dynamics of a robot as ``casadi.Function``s.

    Parameters
    ----------
    robot_or_model : uar_pin.Robot or pinocchio.Model
        For a :class:`~uar_pin.robot.model.Robot`, every function takes the payload
        mass (kg, a point mass at ``ee``) as its last input, so one function
        serves before and after a grasp. A bare ``pinocchio.Model`` (any
        robot) gives the same functions without that input.

    Returns
    -------
    dict of casadi.Function
        ``"M"(q) -> M`` (nv x nv), ``"C"(q, v) -> C`` (nv x nv),
        ``"G"(q) -> G`` (nv), ``"nle"(q, v) -> C v + G``,
        ``"rnea"(q, v, a) -> tau``, ``"aba"(q, v, tau) -> ddq``; each with
        ``payload_mass`` appended for a Robot. Units SI: q in m and rad (or
        quaternion), v in m/s and rad/s, tau in N and N m.
    """
    model, points, mp = _robot_parts(robot_or_model)
    cmodel = Model(model, points)
    q = ca.SX.sym("q", model.nq)
    v = ca.SX.sym("v", model.nv)
    a = ca.SX.sym("a", model.nv)
    tau = ca.SX.sym("tau", model.nv)
    extra = [mp] if mp is not None else []
    extra_names = ["payload_mass"] if mp is not None else []

    def fn(name, inputs, in_names, output, out_name):
        return ca.Function(name, inputs + extra, [output], in_names + extra_names, [out_name])

    d = cmodel.createData()
    return {
        "M": fn("M", [q], ["q"], crba(cmodel, d, q), "M"),
        "C": fn("C", [q, v], ["q", "v"], computeCoriolisMatrix(cmodel, d, q, v), "C"),
        "G": fn("G", [q], ["q"], computeGeneralizedGravity(cmodel, d, q), "G"),
        "nle": fn("nle", [q, v], ["q", "v"], nonLinearEffects(cmodel, d, q, v), "nle"),
        "rnea": fn("rnea", [q, v, a], ["q", "v", "a"], rnea(cmodel, d, q, v, a), "tau"),
        "aba": fn("aba", [q, v, tau], ["q", "v", "tau"], aba(cmodel, d, q, v, tau), "ddq"),
    }


def frame_functions(robot_or_model, frame: str,
                    reference_frame=ReferenceFrame.LOCAL_WORLD_ALIGNED) -> dict[str, ca.Function]:
    """Placement and Jacobian of one frame as ``casadi.Function``s of q.

    Returns
    -------
    dict of casadi.Function
        ``"placement"(q) -> (R (3x3), p (3x1))``: the frame in world
        coordinates; ``"jacobian"(q) -> J`` (6 x nv, ``[linear; angular]``) in
        ``reference_frame``.
    """
    model, _, _ = _robot_parts(robot_or_model)
    cmodel = Model(model)
    fid = model.getFrameId(frame)
    if fid >= model.nframes:
        raise ValueError(f"frame {frame!r}: expected one of the model's frames {[f.name for f in model.frames]}")
    q = ca.SX.sym("q", model.nq)
    d = cmodel.createData()
    R, p = framesForwardKinematics(cmodel, d, q)[fid]
    J = computeFrameJacobian(cmodel, d, q, fid, reference_frame)
    return {
        "placement": ca.Function(f"oMf_{frame}", [q], [R, p], ["q"], ["R", "p"]),
        "jacobian": ca.Function(f"J_{frame}", [q], [J], ["q"], ["J"]),
    }
