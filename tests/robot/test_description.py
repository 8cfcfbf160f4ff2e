"""The robot description: every robot fact read once at load time, from the URDF and the parameters."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest

import uar_pin
from conftest import REPO
from uar_pin.robot.rotors import eq20_mixer, wrench_matrix


@pytest.fixture(scope="module")
def robot():
    return uar_pin.load_robot()


def test_rotors_read_from_the_urdf_frames(robot):
    r = robot.rotors
    assert r.count == 6 and r.names == tuple(f"rotor{i}" for i in range(1, 7))
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.neutral())
    oMb = data.oMf[robot.body_frame_id]
    for i, name in enumerate(r.names):
        M = oMb.actInv(data.oMf[robot.model.getFrameId(name)])
        np.testing.assert_allclose(r.geometry.positions[i], M.translation, rtol=0, atol=1e-15)
        np.testing.assert_allclose(r.geometry.axes[i], M.rotation[:, 2], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(r.spin, robot.params.rotors.spin)
    np.testing.assert_allclose(r.mixer, eq20_mixer(robot.params.rotors.arm_length, robot.params.rotors.drag_to_thrust), rtol=0,
                               atol=1e-15)
    np.testing.assert_array_equal(r.wrench, wrench_matrix(r.geometry, r.drag_to_thrust))
    assert r.total_thrust_max == 6 * robot.params.rotors.thrust_max


def test_nominal_model_is_pinocchio_at_hover(robot):
    nom = robot.nominal
    model = robot.model
    data = model.createData()
    q0 = pin.neutral(model)
    M = pin.crba(model, data, q0)
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_array_equal(nom.M, M)
    np.testing.assert_array_equal(nom.gravity_torque, pin.computeGeneralizedGravity(model, data, q0))
    assert nom.b0 == {c: 1.0 / M[i, i] for i, c in enumerate(robot.channels)}
    assert nom.weight == pytest.approx(robot.total_mass * robot.params.gravity, rel=1e-15)
    assert nom.hover_thrust.sum() == pytest.approx(nom.weight, rel=1e-15)
    # the hover thrusts hold the weight through the mixer: F = weight, no torque
    np.testing.assert_allclose(robot.rotors.mixer @ nom.hover_thrust, [nom.weight, 0, 0, 0], rtol=0, atol=1e-12)


def test_the_free_flyer_root_has_the_same_description():
    euler, ff = uar_pin.load_robot(root="euler"), uar_pin.load_robot(root="freeflyer")
    assert ff.nominal.b0 == euler.nominal.b0
    np.testing.assert_array_equal(ff.nominal.M, euler.nominal.M)
    np.testing.assert_allclose(ff.rotors.wrench, euler.rotors.wrench, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(ff.joints.upper, euler.joints.upper)
    assert ff.channels == euler.channels


def test_the_payload_is_in_the_model_not_in_the_weight():
    bare, held = uar_pin.load_robot(), uar_pin.load_robot(payload_mass=0.3)
    assert held.weight == pytest.approx(bare.weight, rel=1e-15)
    np.testing.assert_allclose(held.hover_thrust(0.3), bare.hover_thrust(0.3), rtol=1e-15)
    g = bare.params.gravity
    assert bare.hover_thrust(0.3).sum() == pytest.approx(bare.weight + 0.3 * g, rel=1e-15)
    assert held.nominal.M[0, 0] == pytest.approx(bare.nominal.M[0, 0] + 0.3, rel=1e-15)


def test_joint_limits_come_from_the_urdf(tmp_path, robot):
    # the packaged URDF states the parameters' limits exactly
    for k, link in enumerate(robot.params.arm.links):
        assert (robot.joints.lower[k], robot.joints.upper[k]) == (link.lower, link.upper)
        assert (robot.joints.effort[k], robot.joints.velocity[k]) == (link.effort, link.velocity)
    # a URDF that says otherwise wins over the parameter file
    text = (REPO / "urdf" / "uar.urdf").read_text()
    joint2 = re.search(r'<joint name="arm_joint2".*?</joint>', text, flags=re.S).group(0)
    changed = re.sub(r'effort="[^"]*"', 'effort="1.25"', joint2)
    path = tmp_path / "stiffer.urdf"
    path.write_text(text.replace(joint2, changed))
    other = uar_pin.load_robot(path)
    assert other.joints.effort[1] == 1.25 and other.joints.effort[0] == robot.joints.effort[0]


def test_nothing_downstream_recomputes_a_robot_fact():
    """Rotor geometry, mass matrices at hover and parameter limits are read in uar_pin.robot, nowhere else."""
    patterns = {
        r"\bpin\.crba\(": "the mass matrix at hover (robot.nominal.M)",
        r"\brotor_geometry\(": "the rotor geometry (robot.rotors.geometry)",
        r"\.params\.rotors\b": "rotor coefficients and limits (robot.rotors)",
        r"\.params\.arm\b": "arm limits (robot.joints)",
        r"dynamics_functions\([^)]*\)\[\"G\"\]": "gravity (dynamics.twin.gravity_torque)",
    }
    # bench.py checks the MuJoCo peer against Pinocchio's crba at random states: a peer check, not a robot fact
    allowed = {("jobs/bench.py", r"\bpin\.crba\(")}
    found = []
    for path in (REPO / "uar_pin").rglob("*.py"):
        rel = path.relative_to(REPO / "uar_pin").as_posix()
        if rel.startswith("robot/"):
            continue
        text = path.read_text()
        for pattern, what in patterns.items():
            if (rel, pattern) not in allowed and re.search(pattern, text):
                found.append(f"uar_pin/{rel}: {what}")
    assert not found, "robot facts recomputed downstream:\n" + "\n".join(found)


@pytest.mark.parametrize("robot_file", [None, "urdf/quad_arm1.toml"])
def test_on_root_loads_the_same_robot_on_the_other_root(robot_file):
    """``on_root``: the same description (robot file or the paper's parameters) and payload on the other root: the
    Euler-root mass matrix is P^T M_ff P of the free-flyer's, so the model is the same robot; itself when on it."""
    from uar_pin.robot.model import on_root

    load = (lambda **kw: uar_pin.load_robot(robot_file=robot_file, **kw)) if robot_file else uar_pin.load_robot
    euler = load(payload_mass=0.2)
    free = on_root(euler, "freeflyer")
    assert on_root(euler, "euler") is euler and free.root == "freeflyer" and free.payload_mass == 0.2
    assert free.channels == euler.channels and free.spec == euler.spec
    back = on_root(free, "euler")
    assert back.root == "euler"
    q = pin.neutral(euler.model)
    np.testing.assert_allclose(pin.crba(back.model, back.model.createData(), q),
                               pin.crba(euler.model, euler.model.createData(), q), rtol=0, atol=1e-12)
    with pytest.raises(uar_pin.UarError, match="root='se3'"):
        on_root(euler, "se3")
