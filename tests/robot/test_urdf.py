"""The committed URDF is the one the parameters generate, and a second parser reads it."""

from __future__ import annotations

import numpy as np
import yourdfpy

import uar_pin
from uar_pin.robot.urdf import ARM_JOINT_NAMES, ROTOR_NAMES, urdf_text

from conftest import REPO

URDF = REPO / "urdf" / "uar.urdf"


def test_committed_urdf_is_generated():
    assert URDF.read_text() == urdf_text(uar_pin.default_params()), (
        "urdf/uar.urdf is stale: run `uar model --write-urdf urdf/uar.urdf`")


def test_yourdfpy_parses_the_urdf():
    robot = yourdfpy.URDF.load(str(URDF), build_scene_graph=True, load_meshes=False)
    assert robot.robot.name == "uar_hexarotor_2dof"
    links = {link.name: link for link in robot.robot.links}
    for name in ROTOR_NAMES + ("ee", "base_link", "link1", "link2"):
        assert name in links
    assert links["base_link"].inertial.mass == 3.64
    assert links["link2"].inertial.mass == 0.409
    joints = {j.name: j for j in robot.robot.joints}
    j1, j2 = (joints[n] for n in ARM_JOINT_NAMES)
    assert j1.type == j2.type == "revolute"
    np.testing.assert_allclose([j1.limit.lower, j1.limit.upper], np.radians([-60, 10]), rtol=0, atol=1e-15)
    np.testing.assert_allclose([j2.limit.lower, j2.limit.upper], np.radians([-90, 90]), rtol=0, atol=1e-15)
    # yourdfpy's forward kinematics agrees with Pinocchio's on where the end effector is
    robot.update_cfg({"arm_joint1": -0.7, "arm_joint2": 0.4})
    T_ee = robot.get_transform("ee", "base_link")
    r = uar_pin.load_robot(root="euler")
    import pinocchio as pin
    q = np.zeros(8)
    q[6:8] = [-0.7, 0.4]
    data = r.model.createData()
    pin.framesForwardKinematics(r.model, data, q)
    np.testing.assert_allclose(T_ee[:3, 3], data.oMf[r.ee_frame_id].translation, rtol=0, atol=1e-12)
    np.testing.assert_allclose(T_ee[:3, :3], data.oMf[r.ee_frame_id].rotation, rtol=0, atol=1e-12)


def test_rotor_layout_is_eq20():
    """Rotor i at azimuth 30 + 60 (i - 1) deg and radius l, thrust along body z."""
    robot = uar_pin.load_robot()
    from uar_pin.robot.model import rotor_geometry
    geo = rotor_geometry(robot)
    l = robot.params.rotors.arm_length
    np.testing.assert_allclose(geo.arm_lengths, l, rtol=0, atol=1e-15)
    np.testing.assert_allclose(geo.azimuths_deg, 30 + 60 * np.arange(6), rtol=0, atol=1e-12)
    np.testing.assert_allclose(geo.axes, np.tile([0, 0, 1.0], (6, 1)), rtol=0, atol=0)
    # Eq. 20's lever arms: tau_phi = sum y_i f_i, tau_theta = -sum x_i f_i
    s30, s60 = np.sin(np.pi / 6), np.sin(np.pi / 3)
    np.testing.assert_allclose(geo.positions[:, 1] / l, [s30, 1, s30, -s30, -1, -s30], atol=1e-15)
    np.testing.assert_allclose(-geo.positions[:, 0] / l, [-s60, 0, s60, s60, 0, -s60], atol=1e-15)
    np.testing.assert_array_equal(geo.spin, [1, -1, 1, -1, 1, -1])
