"""The mission's arm comes from the robot description (``robot.arm_poses``), its plan from the scenario.

The golden files in ``data/`` are the built-in mission texts as they were before the poses moved into the robot
description (``uar mission --print-config [--robot urdf/NAME.toml]``, the robot file's path replaced by
``ROBOT_FILE``): the paper's robot and the example robots without ``[arm.mission]`` must still get exactly them.
Regenerate one only when the mission itself is meant to change, e.g. for quad_arm1::

    uar mission --print-config --robot urdf/quad_arm1.toml | sed "s|$PWD/urdf/quad_arm1.toml|ROBOT_FILE|" \\
        > tests/jobs/data/mission_quad_arm1.toml

(``uar mission --print-config > tests/jobs/data/mission_paper.toml`` for the paper's robot).
"""

from __future__ import annotations

import math
import re
import shutil

import numpy as np
import pytest

import uar_pin
from uar_pin.jobs.mission import end_effector_positions, mission_config, mission_scenario
from uar_pin.robot.armposes import default_arm_poses

from conftest import REPO

DATA = REPO / "tests" / "jobs" / "data"
URDF_DIR = REPO / "urdf"


def _golden(name: str, robot_file=None) -> str:
    text = (DATA / f"mission_{name}.toml").read_text()
    return text if robot_file is None else text.replace("ROBOT_FILE", str(robot_file.resolve()))


def test_the_papers_mission_is_the_papers_experiment():
    """MISSION_CONFIG (both modules), mission_config() and mission_config(the paper's robot): the same text."""
    from uar_pin.jobs.mission import MISSION_CONFIG
    from uar_pin.scenario import mission

    assert MISSION_CONFIG == mission.MISSION_CONFIG == mission_config() == _golden("paper")
    assert mission_config(uar_pin.load_robot()) == _golden("paper")


@pytest.mark.parametrize("name", ["uar", "quad_arm1", "x8_arm3", "cad_arm"])
def test_a_robot_file_without_its_own_poses_gets_the_same_mission(name):
    """urdf/uar.toml (Table 4 in its [arm.mission]) and the examples without the table (the default rule)."""
    path = URDF_DIR / f"{name}.toml"
    assert mission_config(uar_pin.load_robot(robot_file=path)) == _golden(name, path)


def _knots(scn) -> np.ndarray:
    return np.array([k.angles for k in scn.joints])


def test_hex_tilt_arm2_flies_its_own_poses(tmp_path):
    """Its [arm.mission]: rest at the start and the ends, the grasp pose 13-21 s, the bottle where it reaches.

    (test_mission.py's test_mission_on_every_example_robot flies it: every criterion, the grasp among them, holds.)
    """
    robot = uar_pin.load_robot(robot_file=URDF_DIR / "hex_tilt_arm2.toml")
    rest, grasp = np.asarray(robot.arm_poses.rest), np.asarray(robot.arm_poses.grasp)
    scn = mission_scenario(None, "ladrc", robot)
    np.testing.assert_allclose(_knots(scn), [rest, grasp, grasp, rest, rest], rtol=0, atol=math.radians(1e-4))
    assert [k.time for k in scn.joints] == [5.0, 13.0, 21.0, 27.0, 50.0]
    np.testing.assert_array_equal(scn.q0()[6:], rest)
    np.testing.assert_allclose(np.radians(scn.mission["grasp_joints_deg"]), grasp, rtol=0, atol=math.radians(1e-4))
    q = np.concatenate([[2.0, 0.0, 1.0, 0.0, 0.0, 0.0], grasp])[None, :]       # the hub over the pick point, level
    np.testing.assert_allclose(scn.mission["bottle"], end_effector_positions(robot, q)[0], rtol=0, atol=1e-4)
    without = uar_pin.load_robot(robot_file=_without_poses(URDF_DIR / "hex_tilt_arm2.toml", tmp_path))
    default = mission_scenario(None, "ladrc", without)
    assert np.abs(_knots(scn) - _knots(default)).max() > 0.3        # not the default rule's poses


def _without_poses(path, tmp, names=None):
    """``path``'s robot file (and URDF) in ``tmp`` without [arm.mission] (and its channels renamed ``names``)."""
    urdf = path.with_suffix(".urdf")
    shutil.copy(urdf, tmp / urdf.name)
    text = re.sub(r"\n\[arm\.mission\].*", "\n", path.read_text(), flags=re.S)
    if names is not None:
        text = re.sub(r"^names = \[.*?\]", "names = [" + ", ".join(f'"{n}"' for n in names) + "]", text, count=1,
                      flags=re.M)
    out = tmp / path.name
    out.write_text(text)
    return out


@pytest.mark.parametrize("source", ["uar", "hex_tilt_arm2"])
def test_joints_named_eps1_eps2_without_the_table_fly_the_default_poses(tmp_path, source):
    """Channel names eps1, eps2 (the paper's arm: urdf/uar.toml; another arm: hex_tilt_arm2 renamed) do not make
    Table 4 the robot's poses: without [arm.mission] the mission flies the default rule's, at Table 4's times."""
    path = _without_poses(URDF_DIR / f"{source}.toml", tmp_path, names=("eps1", "eps2"))
    robot = uar_pin.load_robot(robot_file=path)
    assert robot.joints.coordinates == ("eps1", "eps2") and robot.origins["arm.mission"] == "default rule"
    poses = default_arm_poses(robot.joints)
    rest, grasp = np.asarray(poses.rest), np.asarray(poses.grasp)
    text = mission_config(robot)
    assert "# Table 4\n" not in text and "# rest -> grasp pose -> rest (Table 4's times)" in text
    scn = mission_scenario(None, "ladrc", robot)
    np.testing.assert_allclose(_knots(scn), [rest, grasp, grasp, rest, rest], rtol=0, atol=math.radians(1e-4))
    table4 = np.radians([[0.0, -30.0], [-60.0, 0.0]])
    assert np.abs(_knots(scn)[:2] - table4).max() > 0.1
