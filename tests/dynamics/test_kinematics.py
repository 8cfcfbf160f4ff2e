"""The paper's kinematics (Eqs. 2-9) against Pinocchio's frames and Jacobians."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import uar_pin
from uar_pin.dynamics import kinematics as kin

from conftest import N_STATES, assert_rel, random_configuration

ERRORS: dict[str, float] = {}


def _np(x):
    return np.asarray(ca.evalf(x) if isinstance(x, ca.SX) else ca.DM(x))


def _record(what, err):
    ERRORS[f"kinematics: {what}"] = max(ERRORS.get(f"kinematics: {what}", 0.0), err)


@pytest.fixture(scope="module")
def setup():
    robot = uar_pin.load_robot(root="euler")
    model = robot.model.copy()
    # frames at the link CoMs, to read Pinocchio's Jacobians of the points of Eq. 6
    for joint_name, name in (("arm_joint1", "link1_com"), ("arm_joint2", "link2_com")):
        j = model.getJointId(joint_name)
        model.addFrame(pin.Frame(name, j, 0, pin.SE3(np.eye(3), model.inertias[j].lever), pin.FrameType.OP_FRAME))
    return robot, model


def test_kinematics_match_pinocchio(setup):
    robot, model = setup
    p = robot.params
    data = model.createData()
    rng = np.random.default_rng(21)
    body = robot.body_frame_id
    for _ in range(N_STATES):
        q = random_configuration(model, rng)
        dq = rng.normal(size=8)
        pin.framesForwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)
        R_B = data.oMf[body].rotation
        _record("R_B (Eq. 2)", assert_rel(_np(kin.rotation_zyx(*q[3:6])), R_B, what="R_B"))
        J_body_world = pin.getFrameJacobian(model, data, body, pin.LOCAL_WORLD_ALIGNED)
        J_body_local = pin.getFrameJacobian(model, data, body, pin.LOCAL)
        _record("T (Eq. 4)", assert_rel(_np(kin.euler_rate_matrix(*q[3:6])), J_body_world[3:6, 3:6], what="T"))
        _record("R_B^T T (Eq. 5)", assert_rel(_np(kin.body_rate_matrix(*q[3:6])), J_body_local[3:6, 3:6], what="RtT"))
        A = kin.stacked_matrices(p, q)
        _record("A1", assert_rel(_np(A["A1"]), J_body_world[0:3], what="A1"))
        _record("A2", assert_rel(_np(A["A2"]), J_body_world[3:6], what="A2"))
        coms = kin.link_com_positions(p, q[6:8])
        jacs = kin.arm_jacobians(p, q[6:8], "com")
        for i, name in enumerate(("link1_com", "link2_com")):
            fid = model.getFrameId(name)
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            p_i = q[0:3] + R_B @ _np(coms[i][1]).ravel()
            _record("link CoM (Eq. 6)", assert_rel(p_i, data.oMf[fid].translation, what=f"p_{i + 1}"))
            _record("A3 (Eq. 9)", assert_rel(_np(A["A3"][i]), J[0:3], what=f"A3_{i + 1}"))
            _record("A4 (Eq. 9)", assert_rel(_np(A["A4"][i]), J[3:6], what=f"A4_{i + 1}"))
            JP, JO = (_np(x) for x in jacs[i])
            _record("J_P (Eq. 7)", assert_rel(JP, R_B.T @ J[0:3, 6:8], what=f"J_P {i + 1}"))
            _record("J_O (Eq. 7)", assert_rel(JO, R_B.T @ J[3:6, 6:8], what=f"J_O {i + 1}"))
        ee = robot.ee_frame_id
        J_ee = pin.getFrameJacobian(model, data, ee, pin.LOCAL_WORLD_ALIGNED)
        _record("A3/A4 end effector", max(assert_rel(_np(A["A3_ee"]), J_ee[0:3], what="A3_ee"),
                                          assert_rel(_np(A["A4_ee"]), J_ee[3:6], what="A4_ee")))
        # DH frame 2 is the URDF's ee frame: the URDF and Table 2 agree
        R2, p2 = kin.arm_frames(p, q[6:8])[2]
        bMee = data.oMf[body].actInv(data.oMf[ee])
        _record("DH frame 2 = ee frame", max(assert_rel(_np(R2), bMee.rotation, what="R_ee"),
                                             assert_rel(_np(p2).ravel(), bMee.translation, what="p_ee")))
        # Eq. 8: world velocity of the CoM, from Eq. 9's blocks
        v_com = _np(A["A3"][1]) @ dq
        assert_rel(v_com, J[0:3] @ dq, what="Eq. 8")


def test_euler_rate_matrix_singular_at_gimbal_lock():
    """T loses rank at theta = +-90 deg (ZYX singularity), nowhere else in (-90, 90)."""
    assert np.linalg.matrix_rank(_np(kin.euler_rate_matrix(0.3, np.pi / 2, 0.1)), tol=1e-9) == 2
    for theta in np.linspace(-1.5, 1.5, 7):
        assert abs(np.linalg.det(_np(kin.euler_rate_matrix(0.3, theta, 0.1)))) > 0.05


def test_dh_matches_table2():
    """Link lengths and twists of Table 2, read back from the generated kinematics."""
    p = uar_pin.default_params()
    frames = kin.arm_frames(p, np.zeros(2))
    (R0, o0), (R1, o1), (R2, o2) = ((_np(R), _np(o).ravel()) for R, o in frames)
    assert np.linalg.norm(o1 - o0) == pytest.approx(0.050, abs=1e-12)
    assert np.linalg.norm(o2 - o1) == pytest.approx(0.103, abs=1e-12)
    assert np.degrees(np.arccos(np.clip(R0[:, 2] @ R1[:, 2], -1, 1))) == pytest.approx(90.0, abs=1e-9)
    assert np.degrees(np.arccos(np.clip(R1[:, 2] @ R2[:, 2], -1, 1))) == pytest.approx(0.0, abs=1e-6)
    # the arm hangs straight down under the hub at eps = 0
    np.testing.assert_allclose(o2, [0.0, 0.0, -0.1 - 0.153], atol=1e-12)
