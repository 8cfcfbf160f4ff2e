"""The arm's poses in the pick-and-place mission: where it rests and how it reaches down to grasp.

Where a robot carries its arm in flight and the pose it grasps in are facts of the robot (the paper's arm rests
at eps2 = -30 deg and grasps at eps1 = -60 deg, Table 4; a 3-joint arm has other poses), so they are part of the
robot description: the optional ``[arm.mission]`` table of a robot file (:mod:`uar_pin.robot.robotfile`) and of
the paper's parameter file (``data/uar_params.toml``)::

    [arm.mission]                # the arm's poses in the pick-and-place mission (uar mission)
    rest = [0.0, -0.5236]        # rad (m for a prismatic joint), one per joint in [arm] names order
    grasp = [-1.0472, 0.0]       # rad: the pose the arm grasps the payload in
    note = "Table 4"             # optional: where the poses come from (written beside the mission's knots)

The mission (:mod:`uar_pin.scenario.mission`) starts and ends with the arm at ``rest``, moves it to ``grasp``
for the grasp and back, at Table 4's times; the bottle stands where the payload frame is with the arm at
``grasp``. A robot without the table flies the poses of :func:`default_arm_poses`. :func:`parse_arm_poses`
checks what the table can say alone (keys, types, finite numbers, the two poses of one length);
:func:`check_arm_poses` checks it against the loaded arm (one value per joint, within its limits).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.config import Checker

__all__ = ["ArmPoses", "parse_arm_poses", "check_arm_poses", "default_arm_poses", "arm_poses_toml",
           "MAX_ARM_MOVE", "REST_MARGIN"]

# the rule for an arm whose description has no [arm.mission] (default_arm_poses)
REST_MARGIN = 0.1                   # the rest pose keeps this fraction of each joint's range inside its limits
MAX_ARM_MOVE = math.radians(45.0)   # rad, the largest move of a joint from rest to the default grasp pose

_KEYS = ("rest", "grasp", "note")
_REQUIRED = ("rest", "grasp")


@dataclass(frozen=True)
class ArmPoses:
    """The arm's poses in the pick-and-place mission.

    Attributes
    ----------
    rest : tuple of float
        The pose it flies in (take-off, transit, landing), rad (m for a prismatic joint), one per joint in the
        order of the arm's channels (``[arm] names``).
    grasp : tuple of float
        The pose it grasps the payload in, rad (m), in the same order.
    note : str
        Where the poses come from ("" if the description does not say; the paper's: ``"Table 4"``).
    """

    rest: tuple
    grasp: tuple
    note: str = ""


def parse_arm_poses(chk: Checker, table, where: str = "arm.mission") -> ArmPoses:
    """Validate an ``[arm.mission]`` table alone (:func:`check_arm_poses` checks it against the arm).

    Parameters
    ----------
    chk : Checker
        The file's checker: its error class and name start every message.
    table : object
        The raw table (a dict once checked).
    where : str
        The table's name in the file.

    Returns
    -------
    ArmPoses

    Raises
    ------
    UarError
        (as ``chk``'s error) ``FILE: arm.mission.grasp[1] = nan: expected a finite joint position (rad)``: an
        unknown or missing key, a pose that is not a non-empty list of finite numbers, two poses of different
        lengths, a note that is not a string.
    """
    table = chk.keys(chk.table(where, table), _KEYS, where, required=_REQUIRED)
    poses = {}
    for key in _REQUIRED:
        raw = table[key]
        if not isinstance(raw, list) or not raw:
            chk.fail(f"{where}.{key}", raw, "a non-empty list of joint positions (rad), one per joint in [arm] "
                                            "names order")
        poses[key] = tuple(chk.number(f"{where}.{key}[{i}]", x, expected="a finite joint position (rad)")
                           for i, x in enumerate(raw))
    if len(poses["grasp"]) != len(poses["rest"]):
        chk.fail(f"{where}.grasp", table["grasp"], f"as many positions as {where}.rest ({len(poses['rest'])})")
    note = chk.string(f"{where}.note", table.get("note", ""), expected="a string (where the poses come from)")
    return ArmPoses(rest=poses["rest"], grasp=poses["grasp"], note=note)


def check_arm_poses(chk: Checker, poses: ArmPoses, joints, where: str = "arm.mission") -> None:
    """Check parsed poses against the loaded arm: one position per joint, each within its joint's limits.

    Parameters
    ----------
    chk : Checker
        Raises the robot's error naming its file.
    poses : ArmPoses
    joints : ArmJoints
        The arm (:class:`uar_pin.robot.nominal.ArmJoints`): channel names and position limits, rad.
    where : str
        The table's name in the file.
    """
    names = tuple(joints.coordinates)
    for key in ("rest", "grasp"):
        pose = getattr(poses, key)
        if len(pose) != len(names):
            chk.fail(f"{where}.{key}", list(pose), f"{len(names)} positions, one per arm joint {list(names)} "
                                                   "([arm] names order)")
        for k, (name, x) in enumerate(zip(names, pose)):
            lo, hi = float(joints.lower[k]), float(joints.upper[k])
            if not lo <= x <= hi:
                chk.fail(f"{where}.{key}[{k}]", x, f"a position within {name}'s limits [{lo:.6g}, {hi:.6g}] rad")


def default_arm_poses(joints) -> ArmPoses:
    """The poses of an arm whose description does not give them.

    Rest: every joint at 0, or the nearest point :data:`REST_MARGIN` of its range inside its limits. Grasp: each
    joint moved from rest towards the limit it has more room to (that margin kept), by half that room, at most
    :data:`MAX_ARM_MOVE`. Both lie within the joints' limits.

    Parameters
    ----------
    joints : ArmJoints
        The arm: position limits, rad.
    """
    margin = REST_MARGIN * (joints.upper - joints.lower)
    lo, hi = joints.lower + margin, joints.upper - margin
    rest = np.clip(0.0, lo, hi)
    up, down = hi - rest, rest - lo
    grasp = rest + np.where(up > down, 1.0, -1.0) * np.minimum(0.5 * np.maximum(up, down), MAX_ARM_MOVE)
    return ArmPoses(rest=tuple(float(x) for x in rest), grasp=tuple(float(x) for x in grasp))


def arm_poses_toml(poses: ArmPoses) -> str:
    """The ``[arm.mission]`` table that :func:`parse_arm_poses` reads back as ``poses`` (numbers round-trip)."""
    row = lambda pose: ", ".join(repr(float(x)) for x in pose)  # noqa: E731
    note = f'note = "{poses.note}"              # where the poses come from\n' if poses.note else ""
    return (f"[arm.mission]                # the arm's poses in the pick-and-place mission (uar mission)\n"
            f"rest = [{row(poses.rest)}]   # rad, one per joint ([arm] names order): in flight\n"
            f"grasp = [{row(poses.grasp)}]  # rad: grasping the payload\n{note}")
