"""The arm's mission poses in the robot description (``[arm.mission]``, uar_pin.robot.armposes).

Where they come from (the paper's parameter file, its generated robot file, an example robot's file, the default
rule -- also for a robot whose joints are named as the paper's), and every bad table answered with one line naming
the file, the field, the value and what was expected -- before any work, when the robot is loaded.
"""

from __future__ import annotations

import math
import re
import shutil

import numpy as np
import pytest

import uar_pin
from uar_pin.core.errors import UarError
from uar_pin.robot.armposes import ArmPoses, default_arm_poses
from uar_pin.robot.params import DEFAULT_PARAMS_PATH, load_params
from uar_pin.robot.robotfile import RobotFileError, parse_robot_file

from conftest import REPO

URDF_DIR = REPO / "urdf"
HEX = URDF_DIR / "hex_tilt_arm2.toml"
# Table 4: the arm rests at (eps1, eps2) = (0, -30 deg) and grasps at (-60, 0 deg)
PAPER = ArmPoses(rest=(0.0, math.radians(-30.0)), grasp=(math.radians(-60.0), 0.0), note="Table 4")


def test_the_paper_robot_carries_table_4():
    """load_robot() (parameter file) and load_robot(robot_file="urdf/uar.toml") (its generated file) give it."""
    a, b = uar_pin.load_robot(), uar_pin.load_robot(robot_file=URDF_DIR / "uar.toml")
    assert a.arm_poses == b.arm_poses == uar_pin.default_params().arm.mission == PAPER
    assert (a.origins["arm.mission"], b.origins["arm.mission"]) == ("parameters", "robot file")


def test_an_example_robot_file_gives_its_own_poses():
    robot = uar_pin.load_robot(robot_file=HEX)
    assert robot.origins["arm.mission"] == "robot file"
    assert robot.arm_poses == ArmPoses(rest=(0.3, -0.6), grasp=(0.8, -0.3))
    assert robot.arm_poses != default_arm_poses(robot.joints)


@pytest.mark.parametrize("name", ["quad_arm1", "x8_arm3", "cad_arm"])
def test_without_the_table_the_default_rule(name):
    """Rest at 0 (or 10 % of the range inside a limit), grasp half the larger room towards it, at most 45 deg."""
    robot = uar_pin.load_robot(robot_file=URDF_DIR / f"{name}.toml")
    j = robot.joints
    assert robot.origins["arm.mission"] == "default rule" and robot.arm_poses == default_arm_poses(j)
    rest, grasp = np.asarray(robot.arm_poses.rest), np.asarray(robot.arm_poses.grasp)
    lo, hi = j.lower + 0.1 * (j.upper - j.lower), j.upper - 0.1 * (j.upper - j.lower)
    np.testing.assert_array_equal(rest, np.clip(0.0, lo, hi))
    room = np.where(hi - rest > rest - lo, hi - rest, -(rest - lo))
    np.testing.assert_allclose(grasp - rest, np.sign(room) * np.minimum(0.5 * np.abs(room), math.radians(45.0)),
                               rtol=0, atol=1e-15)
    assert robot.arm_poses.note == ""


def _paper_named_robot(tmp_path):
    """urdf/uar.toml (the paper's arm: joints eps1, eps2 with Table 2's limits) without its [arm.mission]."""
    shutil.copy(URDF_DIR / "uar.urdf", tmp_path / "uar.urdf")
    path = tmp_path / "paper_named.toml"
    text = (URDF_DIR / "uar.toml").read_text()
    path.write_text(re.sub(r"\n\[arm\.mission\].*", "\n", text, flags=re.S))
    return path


def test_joints_named_as_the_papers_without_the_table_get_the_default_rule(tmp_path):
    """The paper's arm channels and limits do not make Table 4 the robot's poses: only [arm.mission] does."""
    robot = uar_pin.load_robot(robot_file=_paper_named_robot(tmp_path))
    assert robot.joints.coordinates == ("eps1", "eps2")
    assert robot.origins["arm.mission"] == "default rule"
    assert robot.arm_poses == default_arm_poses(robot.joints)
    assert robot.arm_poses.rest != PAPER.rest and robot.arm_poses.grasp != PAPER.grasp


def test_arm_poses_toml_round_trips():
    """What urdf/uar.toml writes is read back as the parameter file's poses, exactly."""
    from uar_pin.robot.armposes import arm_poses_toml

    rng = np.random.default_rng(7)
    for poses in (PAPER, ArmPoses(tuple(rng.uniform(-1, 1, 3)), tuple(rng.uniform(-1, 1, 3)))):
        head = (URDF_DIR / "x8_arm3.toml").read_text().split("[arm.tuning]")[0]
        assert parse_robot_file(head + arm_poses_toml(poses), "x8.toml").arm_poses == poses


# name -> (text in hex_tilt_arm2.toml's [arm.mission], its replacement, the message after "FILE: ")
BAD = {
    "grasp beyond the limits": ("grasp = [0.8, -0.3]", "grasp = [1.7, -0.3]",
                                "arm.mission.grasp[0] = 1.7: expected a position within shoulder's limits [-0.4, 1.6] "
                                "rad"),
    "rest below the limits": ("rest = [0.3, -0.6]", "rest = [0.3, -1.7]",
                              "arm.mission.rest[1] = -1.7: expected a position within elbow's limits [-1.6, 1.6] rad"),
    "poses of two lengths": ("rest = [0.3, -0.6]", "rest = [0.3, -0.6, 0.0]",
                             "arm.mission.grasp = [0.8, -0.3]: expected as many positions as arm.mission.rest (3)"),
    "not finite": ("grasp = [0.8, -0.3]", "grasp = [0.8, nan]",
                   "arm.mission.grasp[1] = nan: expected a finite joint position (rad)"),
    "not a number": ("rest = [0.3, -0.6]", 'rest = [0.3, "-0.6"]',
                     "arm.mission.rest[1] = '-0.6': expected a finite joint position (rad)"),
    "empty": ("rest = [0.3, -0.6]", "rest = []",
              "arm.mission.rest = []: expected a non-empty list of joint positions (rad), one per joint in [arm] "
              "names order"),
    "not a list": ("rest = [0.3, -0.6]", "rest = 0.3",
                   "arm.mission.rest = 0.3: expected a non-empty list of joint positions (rad), one per joint in "
                   "[arm] names order"),
    "grasp missing": ("grasp = [0.8, -0.3]", "# grasp = [0.8, -0.3]",
                      "arm.mission.grasp is missing: expected all of ['rest', 'grasp']"),
    "unknown key": ("grasp = [0.8, -0.3]", "grasp = [0.8, -0.3]\nhold = 8.0",
                    "arm.mission.hold = 8.0: unknown key: expected one of ['rest', 'grasp', 'note']"),
    "note not a string": ("grasp = [0.8, -0.3]", "grasp = [0.8, -0.3]\nnote = 4",
                          "arm.mission.note = 4: expected a string (where the poses come from)"),
}


def _broken_copy(tmp_path, old, new):
    """hex_tilt_arm2 (robot file and URDF) in tmp_path, its [arm.mission] edited: ``old`` -> ``new``."""
    for ext in ("toml", "urdf"):
        shutil.copy(URDF_DIR / f"hex_tilt_arm2.{ext}", tmp_path / f"hex_tilt_arm2.{ext}")
    path = tmp_path / "hex_tilt_arm2.toml"
    head, table = path.read_text().split("[arm.mission]")
    assert old in table, old
    path.write_text(f"{head}[arm.mission]{table.replace(old, new, 1)}")
    return path


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_table_is_one_line_naming_file_field_and_value(tmp_path, case):
    old, new, message = BAD[case]
    path = _broken_copy(tmp_path, old, new)
    with pytest.raises(UarError) as info:
        uar_pin.load_robot(robot_file=path)
    assert str(info.value) == f"{path}: {message}"


def test_poses_for_another_arm_are_refused_when_the_robot_is_loaded(tmp_path):
    """Both poses of three positions read alone; against the 2-joint arm they are one too many."""
    path = _broken_copy(tmp_path, "rest = [0.3, -0.6]", "rest = [0.3, -0.6, 0.0]")
    path.write_text(path.read_text().replace("grasp = [0.8, -0.3]", "grasp = [0.8, -0.3, 0.1]"))
    with pytest.raises(UarError) as info:
        uar_pin.load_robot(robot_file=path)
    assert str(info.value) == (f"{path}: arm.mission.rest = [0.3, -0.6, 0.0]: expected 2 positions, one per arm "
                               "joint ['shoulder', 'elbow'] ([arm] names order)")


def test_a_table_of_the_wrong_type_is_refused_when_the_file_is_read():
    text = HEX.read_text().split("\n[arm.mission]")[0] + "\nmission = 3\n"      # a key of [arm], the file's last table
    with pytest.raises(RobotFileError, match=re.escape("hex.toml: arm.mission = 3: expected a table [arm.mission]")):
        parse_robot_file(text, "hex.toml")


def test_the_parameter_files_table_is_checked_too(tmp_path):
    """The paper's parameter file: its table is parsed with the file (ParameterError), its limits at load time."""
    text = DEFAULT_PARAMS_PATH.read_text()
    bad = tmp_path / "params.toml"
    bad.write_text(text.replace("grasp = [-1.0471975511965976, 0.0]", "grasp = [-1.0471975511965976, inf]"))
    with pytest.raises(UarError, match=re.escape(f"{bad}: arm.mission.grasp[1] = inf: expected a finite joint "
                                                 "position (rad)")):
        load_params(bad)
    # eps1's Table 2 range is -60 ... 10 deg: -70 deg is beyond it
    bad.write_text(text.replace("grasp = [-1.0471975511965976, 0.0]", "grasp = [-1.2217304763960306, 0.0]"))
    with pytest.raises(UarError) as info:
        uar_pin.load_robot(params=load_params(bad))
    assert str(info.value) == (f"{bad}: arm.mission.grasp[0] = -1.2217304763960306: expected a position within "
                               "eps1's limits [-1.0472, 0.174533] rad")
    bad.write_text(re.sub(r"\n\[arm\.mission\].*", "\n", text, flags=re.S))
    with pytest.raises(UarError, match=re.escape(f"{bad}: arm.mission is missing: expected the arm's rest and grasp "
                                                 "poses in the pick-and-place mission")):
        load_params(bad)


def test_the_check_command_prints_the_poses_and_where_they_came_from(capsys):
    from uar_pin.cli import main

    for argv, line in (([], "rest eps1 +0, eps2 -30 deg; grasp eps1 -60, eps2 +0 deg (uar mission) "
                            "[parameters: Table 4]"),
                       (["--robot", str(HEX)], "rest shoulder +17.19, elbow -34.38 deg; grasp shoulder +45.84, elbow "
                                               "-17.19 deg (uar mission) [robot file]"),
                       (["--robot", str(URDF_DIR / "quad_arm1.toml")], "rest shoulder +0 deg; grasp shoulder +44.98 "
                                                                       "deg (uar mission) [default rule]")):
        assert main(["model", "--check", *argv]) == 0
        assert f"arm poses     {line}\n" in capsys.readouterr().out
