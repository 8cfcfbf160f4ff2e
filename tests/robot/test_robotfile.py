"""Robot files: the committed paper's robot file, and `uar model --check --robot` on broken copies of the examples.

Each broken copy is one of the example robots (urdf/*.toml + .urdf) written to tmp_path with one thing wrong;
``uar model --check --robot`` must answer with exactly one line naming the file and what was expected.
"""

from __future__ import annotations

import re
import shutil

import numpy as np
import pytest

import uar_pin
from uar_pin.cli import main
from uar_pin.robot.meshes import missing_meshes, resolve_mesh
from uar_pin.robot.robotfile import ROBOT_TEMPLATE, paper_robot_file_text

from conftest import REPO

URDF_DIR = REPO / "urdf"
ROBOT_FILE = URDF_DIR / "uar.toml"


def test_committed_robot_file_is_generated():
    assert ROBOT_FILE.read_text() == paper_robot_file_text(uar_pin.default_params()), (
        "urdf/uar.toml is stale: run `uar model --write-robot urdf/uar.toml`")


def test_paper_robot_file_gives_the_paper_robot():
    """load_robot(robot_file="urdf/uar.toml") is load_robot(): rotors, joints, nominal model, channels."""
    a, b = uar_pin.load_robot(), uar_pin.load_robot(robot_file=ROBOT_FILE)
    assert a.channels == b.channels and a.loops == b.loops
    assert a.model.nq == b.model.nq and a.model.nv == b.model.nv
    assert a.rotors.names == b.rotors.names
    for key in ("drag_to_thrust", "thrust_min", "thrust_max", "motor_time_constant", "thrust_coefficient",
                "wrench", "mixer"):
        np.testing.assert_allclose(getattr(b.rotors, key), getattr(a.rotors, key), rtol=0, atol=1e-15, err_msg=key)
    for key in ("positions", "axes", "spin"):
        np.testing.assert_allclose(getattr(b.rotors.geometry, key), getattr(a.rotors.geometry, key), rtol=0,
                                   atol=1e-15, err_msg=key)
    assert (a.joints.names, a.joints.coordinates) == (b.joints.names, b.joints.coordinates)
    for key in ("lower", "upper", "effort", "velocity"):
        np.testing.assert_array_equal(getattr(b.joints, key), getattr(a.joints, key), err_msg=key)
    assert (a.joints.limit_stiffness, a.joints.limit_damping) == (b.joints.limit_stiffness, b.joints.limit_damping)
    np.testing.assert_allclose(b.nominal.M, a.nominal.M, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.nominal.gravity_torque, a.nominal.gravity_torque, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.nominal.hover_thrust, a.nominal.hover_thrust, rtol=0, atol=1e-12)
    assert b.nominal.weight == pytest.approx(a.nominal.weight, rel=1e-15)
    assert b.nominal.b0 == pytest.approx(a.nominal.b0, rel=1e-12)
    assert (b.gravity, b.total_mass) == pytest.approx((a.gravity, a.total_mass), rel=1e-15)


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_print_and_write_robot(tmp_path, capsys):
    code, out, _ = _run(capsys, ["model", "--print-robot"])
    assert code == 0 and out == ROBOT_TEMPLATE
    path = tmp_path / "sub" / "uar.toml"
    code, out, _ = _run(capsys, ["model", "--write-robot", str(path)])
    assert code == 0 and path.read_text() == ROBOT_FILE.read_text() and f"wrote {path}" in out


@pytest.mark.parametrize("name", ["quad_arm1", "x8_arm3", "hex_tilt_arm2", "cad_arm", "uar"])
def test_check_prints_every_number_with_its_source(capsys, name):
    robot = uar_pin.load_robot(robot_file=URDF_DIR / f"{name}.toml")
    code, out, err = _run(capsys, ["model", "--check", "--robot", str(URDF_DIR / f"{name}.toml")])
    assert code == 0, err
    assert f"robot file    {URDF_DIR / name}.toml" in out and "check         ok" in out
    assert f"{robot.rotors.count} rotors, {robot.joints.count} arm joints, {len(robot.channels)} channels" in out
    assert f"channels      {', '.join(robot.channels)}" in out
    assert "mixer         rank 4 of 4" in out
    assert "hover thrust  " + ", ".join(f"{f:.3f}" for f in robot.nominal.hover_thrust) in out
    for key in ("[URDF]", "[robot file]", "rad/s [uar_pin.control.gains]", "[nominal model at hover]"):
        assert key in out, key
    for joint in robot.joints.names:
        assert re.search(rf"\d  {joint}\s", out), joint
    if name == "cad_arm":   # its package:// meshes are not shipped: a warning per mesh, not an error
        assert err.count("uar: warning: ") == len(missing_meshes(robot.urdf_text, robot.spec.urdf)) > 0
        assert "mesh 'package://my_uav_description/meshes/Body_Link.STL' not found" in err
        assert "[robot file]" in out.split("rotors        ")[1].splitlines()[0]       # poses from the robot file
    else:
        assert err == ""


def test_check_shows_a_robot_file_override(tmp_path, capsys):
    folder = _copy(tmp_path, "hex_tilt_arm2")
    toml = folder / "hex_tilt_arm2.toml"
    toml.write_text(toml.read_text() + "\n[arm.override.elbow_pitch]\neffort = 2.5\n")
    code, out, _ = _run(capsys, ["model", "--check", "--robot", str(toml)])
    assert code == 0
    line = next(x for x in out.splitlines() if "elbow_pitch" in x)
    assert "2.500" in line and "effort: robot file override" in line and "lower: URDF" in line


def _copy(tmp_path, name):
    folder = tmp_path / name
    folder.mkdir()
    for ext in ("toml", "urdf"):
        shutil.copy(URDF_DIR / f"{name}.{ext}", folder / f"{name}.{ext}")
    return folder


def _edit(path, old, new, count=1):
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, count))


def _zero_mass(path):
    """Everything beyond the shoulder (the arm link and the gripper fixed to it) without mass or inertia."""
    text = path.read_text()
    for name in ("arm_link", "gripper"):
        link = re.search(rf'<link name="{name}">.*?</link>', text, re.S).group(0)
        edited = re.sub(r'<mass value="[^"]*"/>', '<mass value="0"/>', link)
        edited = re.sub(r'(i[xyz]{2})="[^"]*"', r'\1="0"', edited)
        text = text.replace(link, edited)
    path.write_text(text)


# name -> (example robot, file to edit, edit, the error's pattern)
BROKEN = {
    "missing frame": ("quad_arm1", "toml", lambda p: _edit(p, 'end_effector = "ee"', 'end_effector = "tool"'),
                      r"robot.end_effector = 'tool': expected a link or frame of the URDF"),
    "missing rotor frame": ("quad_arm1", "toml", lambda p: _edit(p, '"prop_rear_left"', '"prop_back_left"'),
                            r"rotors.frames = 'prop_back_left': expected a link or frame of the URDF"),
    "duplicate rotor positions": (
        "cad_arm", "toml", lambda p: _edit(p, "position = [-0.15, -0.22, 0.045]", "position = [0.15, 0.22, 0.045]"),
        r"rotors pose1 and pose3 are at the same position \[0.15, 0.22, 0.045\] m with the same axis and spin"),
    "spin list of the wrong length": ("quad_arm1", "toml", lambda p: _edit(p, "spin = [1, -1, 1, -1]", "spin = [1, -1, 1]"),
                                      r"rotors.spin = \[1, -1, 1\]: expected 4 entries, one per rotor"),
    "arm not a chain from the hub": (
        "hex_tilt_arm2", "toml", lambda p: _edit(p, 'joints = ["shoulder_pitch", "elbow_pitch"]',
                                                 'joints = ["elbow_pitch", "shoulder_pitch"]'),
        r"arm joint 'elbow_pitch' hangs from 'shoulder_pitch': expected a chain from the hub outwards"),
    "payload frame not on the arm": ("quad_arm1", "toml", lambda p: _edit(p, 'payload_frame = "ee"',
                                                                          'payload_frame = "prop_front_left"'),
                                     r"robot.payload_frame = 'prop_front_left': expected a frame on the arm"),
    "negative mass": ("quad_arm1", "urdf", lambda p: _edit(p, '<mass value="0.22"/>', '<mass value="-0.22"/>'),
                      r'<link name="arm_link"><mass value="-0.22">: expected a mass >= 0 kg'),
    "mass not finite": ("quad_arm1", "urdf", lambda p: _edit(p, '<mass value="0.22"/>', '<mass value="nan"/>'),
                        r"<link name=\"arm_link\"><mass>: value='nan': expected a finite number"),
    "inertia not finite": ("quad_arm1", "urdf", lambda p: _edit(p, 'ixx="0.001064"', 'ixx="inf"'),
                           r"<link name=\"arm_link\"><inertia>: ixx='inf': expected a finite number"),
    "inertia zero": ("quad_arm1", "urdf", lambda p: _edit(p, 'ixx="0.001064"', 'ixx="0"'),
                     r'<link name="arm_link"><inertia> has principal moments .* expected a positive-definite'),
    "inertia negative": ("quad_arm1", "urdf", lambda p: _edit(p, 'izz="1.584e-05"', 'izz="-1.584e-05"'),
                         r'<link name="arm_link"><inertia> has principal moments .* expected a positive-definite'),
    "origin not finite": ("quad_arm1", "urdf", lambda p: _edit(p, '<origin xyz="0 0 -0.05" rpy="0 0 0"/>',
                                                               '<origin xyz="0 nan -0.05" rpy="0 0 0"/>'),
                          r"<joint name=\"shoulder_pitch\"><origin>: xyz='0 nan -0.05': expected 3 finite numbers"),
    "zero-mass distal link": ("quad_arm1", "urdf", _zero_mass,
                              r"the mass matrix at hover has eigenvalue .*: expected it positive definite"),
    "all spins equal": ("quad_arm1", "toml", lambda p: _edit(p, "spin = [1, -1, 1, -1]", "spin = [1, 1, 1, 1]"),
                        r"the rotor layout's mixer has rank 3: expected 4, .* it cannot make tau_z \(every rotor "
                        r"spins the same way"),
}


@pytest.mark.parametrize("case", list(BROKEN))
def test_check_rejects_a_broken_robot_with_one_line(tmp_path, capfd, case):
    name, ext, edit, pattern = BROKEN[case]
    folder = _copy(tmp_path, name)
    edit(folder / f"{name}.{ext}")
    code = main(["model", "--check", "--robot", str(folder / f"{name}.toml")])
    out, err = capfd.readouterr()
    ours = [line for line in err.splitlines() if line.startswith("uar:")]      # urdfdom may print to fd 2 too
    assert code == 1 and out == "" and len(ours) == 1, err
    assert ours[0].startswith(f"uar: error: {folder}/{name}."), ours[0]
    assert re.search(pattern, ours[0]), ours[0]


def test_meshes_resolve_from_the_urdf_folder_and_its_parents(tmp_path):
    pkg = tmp_path / "my_uav_description"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    urdf = pkg / "urdf" / "robot.urdf"
    text = ('<robot name="r"><link name="a"><visual><geometry><mesh filename="package://my_uav_description/meshes/a.stl"/>'
            '</geometry></visual><collision><geometry><mesh filename="../meshes/b.stl"/></geometry></collision>'
            '</link><link name="c"><visual><geometry><mesh filename="package://other_pkg/c.dae"/></geometry></visual>'
            '</link></robot>')
    urdf.write_text(text)
    assert [m for m, _ in missing_meshes(text, urdf)] == ["package://my_uav_description/meshes/a.stl",
                                                           "../meshes/b.stl", "package://other_pkg/c.dae"]
    (pkg / "meshes" / "a.stl").write_text("solid a\n")          # package:// PKG is the URDF folder's parent
    (pkg / "meshes" / "b.stl").write_text("solid b\n")          # a plain path is relative to the URDF
    (tmp_path / "other_pkg").mkdir()
    (tmp_path / "other_pkg" / "c.dae").write_text("<COLLADA/>")  # DIR/PKG/path for a parent DIR
    assert missing_meshes(text, urdf) == []
    assert resolve_mesh("file:///abs/x.stl", urdf) == [resolve_mesh("/abs/x.stl", urdf)[0]]
