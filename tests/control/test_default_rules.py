"""The rules of the default gains (uar_pin.control.gains), each checked against an independent computation."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

import uar_pin
from conftest import REPO
from uar_pin.control.gains import (DEFAULT_WC, PAPER_MOTOR_TIME_CONSTANT, POSITION_SEPARATION, default_bandwidths,
                                   default_gains, nominal_b0, payload_b0)
from uar_pin.robot.model import payload_inertia


def test_the_paper_robot_keeps_the_papers_bandwidths():
    robot = uar_pin.load_robot()
    wc = default_bandwidths(robot)
    loop_of = {c: loop for loop, chans in robot.loops.items() for c in chans}
    assert wc == {c: DEFAULT_WC[c] if c in DEFAULT_WC else DEFAULT_WC[loop_of[c]] for c in robot.channels}   # exactly


def test_slower_motors_slow_the_hub_loops_in_proportion_and_leave_the_arm():
    robot = uar_pin.load_robot()
    slow = replace(robot, rotors=replace(robot.rotors, motor_time_constant=robot.rotors.motor_time_constant * 2.0))
    assert PAPER_MOTOR_TIME_CONSTANT == float(np.max(robot.rotors.motor_time_constant))
    before, after = default_bandwidths(robot), default_bandwidths(slow)
    for c in robot.channels:
        expected = before[c] if c in robot.loops["arm"] else before[c] / 2.0
        assert after[c] == pytest.approx(expected, rel=1e-12), c


def test_x_and_y_stay_four_times_below_pitch_and_roll():
    for name in ("quad_arm1", "x8_arm3", "hex_tilt_arm2", "cad_arm"):
        robot = uar_pin.load_robot(robot_file=REPO / "urdf" / f"{name}.toml")
        wc = default_bandwidths(robot)
        assert max(wc["x"], wc["y"]) <= min(wc["pitch"], wc["roll"]) / POSITION_SEPARATION * (1 + 1e-12), name


def test_payload_b0_is_the_geometric_mean_of_empty_and_loaded():
    robot = uar_pin.load_robot(robot_file=REPO / "urdf" / "cad_arm.toml")
    joints = np.radians([44.1, -43.5])
    mass = 0.3
    b = payload_b0(robot, mass, joints)
    empty = nominal_b0(robot)
    # independent: Pinocchio's CRBA of a copy of the Euler-root model with the point mass added
    model = pin.Model(robot.model)
    joint, inertia = payload_inertia(model, robot.payload_frame, mass)
    model.inertias[joint] = model.inertias[joint] + inertia
    q = pin.neutral(model)
    q[6:] = joints
    loaded = pin.crba(model, model.createData(), q)
    unloaded = pin.crba(robot.model, robot.model.createData(), q)
    for i, c in enumerate(robot.channels):
        if c in robot.loops["arm"]:        # the arm's own inertia change is followed by the cascade
            b_loaded = empty[c] * unloaded[i, i] / loaded[i, i]
            assert b[c] == pytest.approx(np.sqrt(empty[c] * b_loaded), rel=1e-12), c
            assert b_loaded < b[c] < empty[c], c
        else:                              # the hub's channels: the empty robot's, the largest gain they see
            assert b[c] == empty[c], c
    assert b["elbow"] < 0.5 * empty["elbow"]           # the bottle is heavy for this arm
    # zero payload: the nominal b0 itself
    assert default_gains(robot, payload=(0.0, joints)) == default_gains(robot)


def test_a_scenario_that_grasps_takes_the_payload_b0():
    from uar_pin.jobs.mission import mission_scenario

    robot = uar_pin.load_robot(robot_file=REPO / "urdf" / "cad_arm.toml")
    scn = mission_scenario(robot=robot)
    mass, joints = scn.grasped_payload()
    assert mass == scn.payload_mass > 0.0
    assert np.allclose(joints, np.radians(scn.mission["grasp_joints_deg"]))
    assert scn.gains(robot) == default_gains(robot, scn.kind, payload=(mass, joints))
