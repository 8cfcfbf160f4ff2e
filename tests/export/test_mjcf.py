"""The MJCF twin (uar_pin.export.mjcf) against Pinocchio: same mass matrix, bias forces, accelerations and RK4 step.

MuJoCo is the peer ``uar bench`` times; these checks make sure it is timed on
the same dynamics. For our robot (Euler root, with and without payload) and
for UR5 from example-robot-data, at N_STATES seeded random states:
``mj_fullM`` vs ``crba``, ``qfrc_bias`` vs ``nonLinearEffects``, ``qacc`` vs
``aba``, and one RK4 ``mj_step`` vs a hand-written RK4 step of ``aba``, all at
relative tolerance RTOL.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import mujoco  # a test dependency (the `test` extra): never skipped
import pytest

import uar_pin
from uar_pin.export.mjcf import MjcfError, full_mass_matrix, mjcf_from_model

from conftest import N_STATES, assert_rel, erd_urdf, random_configuration

ERRORS: dict[str, float] = {}
TIMESTEP = 0.001


def _record(key: str, err: float) -> None:
    ERRORS[key] = max(ERRORS.get(key, 0.0), err)


def _models() -> dict:
    return {
        "uar euler": lambda: uar_pin.load_robot(root="euler").model,
        "uar euler payload=0.3": lambda: uar_pin.load_robot(root="euler", payload_mass=0.3).model,
        "ur5": lambda: pin.buildModelFromUrdf(str(erd_urdf("ur_description/urdf/ur5_robot.urdf"))),
    }


MODELS = _models()


@pytest.fixture(scope="module", params=list(MODELS))
def pair(request):
    """(name, Pinocchio model, MuJoCo model) for one robot."""
    model = MODELS[request.param]()
    mj = mujoco.MjModel.from_xml_string(mjcf_from_model(model, timestep=TIMESTEP, integrator="RK4"))
    return request.param, model, mj


def _crba(model, data, q) -> np.ndarray:
    M = pin.crba(model, data, q)
    return np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle only


def test_coordinate_map(pair):
    """MuJoCo's qpos/qvel are Pinocchio's q/v: same sizes, same joint order and names, same addresses."""
    name, model, mj = pair
    assert (mj.nq, mj.nv, mj.njnt) == (model.nq, model.nv, model.njoints - 1), name
    for k in range(mj.njnt):
        joint = model.joints[k + 1]
        assert mj.joint(k).name == model.names[k + 1]
        assert (mj.jnt_qposadr[k], mj.jnt_dofadr[k]) == (joint.idx_q, joint.idx_v)
    assert mj.opt.timestep == TIMESTEP
    assert mj.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert mj.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert mj.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    assert mj.ngeom == 0 and mj.nu == 0 and not mj.jnt_limited.any()
    np.testing.assert_array_equal(mj.opt.gravity, model.gravity.linear)
    moving = sum(model.inertias[i].mass for i in range(1, model.njoints))
    assert abs(mj.body_mass.sum() - moving) <= 1e-12 * moving


def test_euler_root_is_one_body_with_six_joints():
    """The massless PX, PY, PZ, RZ, RY joint bodies are merged: the hub body carries all six root joints, in order."""
    mj = mujoco.MjModel.from_xml_string(mjcf_from_model(uar_pin.load_robot(root="euler").model))
    hub = mj.body("base_link").id
    assert mj.body_jntnum[hub] == 6 and mj.body_jntadr[hub] == 0
    assert [mj.joint(k).name for k in range(6)] == list(uar_pin.EULER_COORDINATES[:6])
    assert mj.nbody == 4  # world, hub, link1, link2


def test_mass_matrix_and_bias_match_pinocchio(pair):
    name, model, mj = pair
    rng = np.random.default_rng(sum(map(ord, name)))
    data, d = model.createData(), mujoco.MjData(mj)
    for _ in range(N_STATES):
        q = random_configuration(model, rng)
        v = rng.normal(size=model.nv)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(mj, d)
        checks = {
            "M (mj_fullM vs crba)": (full_mass_matrix(mj, d), _crba(model, data, q)),
            "bias (qfrc_bias vs nonLinearEffects)": (d.qfrc_bias.copy(), pin.nonLinearEffects(model, data, q, v)),
            "qacc vs aba (tau = 0)": (d.qacc.copy(), pin.aba(model, data, q, v, np.zeros(model.nv))),
        }
        for what, (mj_val, ref) in checks.items():
            key = f"mjcf {name}: {what}"
            _record(key, assert_rel(mj_val, ref, what=key))


def _rk4_step(model, data, q, v, h):
    """One classic RK4 step of dq/dt = v, dv/dt = aba(q, v, 0) (q integrated with pin.integrate)."""
    tau = np.zeros(model.nv)

    def f(qq, vv):
        return vv.copy(), pin.aba(model, data, qq, vv, tau).copy()

    k1q, k1v = f(q, v)
    k2q, k2v = f(pin.integrate(model, q, 0.5 * h * k1q), v + 0.5 * h * k1v)
    k3q, k3v = f(pin.integrate(model, q, 0.5 * h * k2q), v + 0.5 * h * k2v)
    k4q, k4v = f(pin.integrate(model, q, h * k3q), v + h * k3v)
    dq = (k1q + 2 * k2q + 2 * k3q + k4q) / 6.0
    dv = (k1v + 2 * k2v + 2 * k3v + k4v) / 6.0
    return pin.integrate(model, q, h * dq), v + h * dv


def test_rk4_step_matches_pinocchio(pair):
    name, model, mj = pair
    rng = np.random.default_rng(1 + sum(map(ord, name)))
    data, d = model.createData(), mujoco.MjData(mj)
    for _ in range(N_STATES):
        q = random_configuration(model, rng)
        v = rng.normal(size=model.nv)
        mujoco.mj_resetData(mj, d)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_step(mj, d)
        q1, v1 = _rk4_step(model, data, q, v, TIMESTEP)
        for what, mj_val, ref in (("q", d.qpos, q1), ("v", d.qvel, v1)):
            key = f"mjcf {name}: RK4 mj_step {what} vs RK4 of aba"
            _record(key, assert_rel(mj_val.copy(), ref, what=key))
        assert d.time == pytest.approx(TIMESTEP)


def test_armature_is_carried_over():
    """model.armature -> joint armature: both engines add it to the mass-matrix diagonal."""
    model = pin.buildModelFromUrdf(str(erd_urdf("ur_description/urdf/ur5_robot.urdf")))
    model.armature[:] = np.linspace(0.01, 0.06, model.nv)
    mj = mujoco.MjModel.from_xml_string(mjcf_from_model(model))
    np.testing.assert_array_equal(mj.dof_armature, model.armature)
    rng = np.random.default_rng(5)
    data, d = model.createData(), mujoco.MjData(mj)
    for _ in range(10):
        q, v = random_configuration(model, rng), rng.normal(size=model.nv)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(mj, d)
        assert_rel(full_mass_matrix(mj, d), _crba(model, data, q), what="M with armature")
        assert_rel(d.qacc, pin.aba(model, data, q, v, np.zeros(model.nv)), what="qacc with armature")


def test_freeflyer_is_refused_with_a_clear_message():
    model = uar_pin.load_robot(root="freeflyer").model
    with pytest.raises(MjcfError) as exc:
        mjcf_from_model(model)
    msg = str(exc.value)
    for part in ("joint 1", repr(model.names[1]), "JointModelFreeFlyer", "supported", "JointModelRX",
                 'root="euler"'):
        assert part in msg, (part, msg)


def _chain(*joints_and_inertias, placements=None) -> pin.Model:
    model = pin.Model()
    parent = 0
    for k, (joint, inertia) in enumerate(joints_and_inertias):
        placement = placements[k] if placements else pin.SE3.Identity()
        parent = model.addJoint(parent, joint, placement, f"j{k + 1}")
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
    return model


def test_unsupported_and_unmergeable_models_are_refused():
    body = pin.Inertia(1.0, np.array([0.1, 0.0, 0.0]), np.diag([0.01, 0.02, 0.03]))
    zero = pin.Inertia.Zero()
    cases = {
        "JointModelRUBZ": _chain((pin.JointModelRUBZ(), body)),
        "JointModelSpherical": _chain((pin.JointModelSpherical(), body)),
        "has no child joint": _chain((pin.JointModelRZ(), body), (pin.JointModelPX(), zero)),
        "is not the identity": _chain((pin.JointModelPX(), zero), (pin.JointModelRZ(), body),
                                      placements=[pin.SE3.Identity(), pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1]))]),
        "principal moments": _chain((pin.JointModelRZ(), pin.Inertia(1.0, np.array([0.2, 0.0, 0.0]), np.zeros((3, 3)))
                                      )),
        "A \\+ B >= C": _chain((pin.JointModelRZ(), pin.Inertia(1.0, np.zeros(3), np.diag([0.01, 0.01, 0.03])))),
    }
    for expected, model in cases.items():
        with pytest.raises(MjcfError, match=expected):
            mjcf_from_model(model)
    with pytest.raises(MjcfError, match="timestep"):
        mjcf_from_model(uar_pin.load_robot().model, timestep=0.0)
    with pytest.raises(MjcfError, match="integrator"):
        mjcf_from_model(uar_pin.load_robot().model, integrator="rk4")


def test_unaligned_axes_and_merged_prismatic_chain():
    """Unaligned revolute/prismatic axes and a massless multi-joint root match Pinocchio too."""
    rng = np.random.default_rng(9)
    a1, a2 = rng.normal(size=3), rng.normal(size=3)
    body = pin.Inertia(0.7, np.array([0.05, -0.02, 0.03]), np.array([[0.02, 0.001, 0.0], [0.001, 0.03, 0.002],
                                                                     [0.0, 0.002, 0.025]]))
    placement = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 0.5), np.array([0.1, 0.2, -0.3]))
    model = _chain((pin.JointModelPrismaticUnaligned(a1 / np.linalg.norm(a1)), pin.Inertia.Zero()),
                   (pin.JointModelRY(), body),
                   (pin.JointModelRevoluteUnaligned(a2 / np.linalg.norm(a2)), body),
                   placements=[pin.SE3.Identity(), pin.SE3.Identity(), placement])
    mj = mujoco.MjModel.from_xml_string(mjcf_from_model(model))
    assert mj.nbody == 3
    data, d = model.createData(), mujoco.MjData(mj)
    for _ in range(20):
        q, v = random_configuration(model, rng), rng.normal(size=model.nv)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(mj, d)
        key = "mjcf unaligned chain: M, bias"
        _record(key, assert_rel(full_mass_matrix(mj, d), _crba(model, data, q), what=key))
        _record(key, assert_rel(d.qfrc_bias, pin.nonLinearEffects(model, data, q, v), what=key))
