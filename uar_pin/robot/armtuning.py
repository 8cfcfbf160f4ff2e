"""The arm loop's tuning scenario: the reference steps ``uar tune --loop arm`` tunes a robot's arm on.

Which joint moves, when and how far is a fact of the robot -- a 3-joint arm wants other steps than the
paper's 2-joint one -- so it is part of the robot description: the optional ``[arm.tuning]`` table of a
robot file (:mod:`uar_pin.robot.robotfile`) and of the paper's parameter file (``data/uar_params.toml``)::

    [arm.tuning]                 # the arm loop's default tuning scenario (uar tune --loop arm)
    duration = 4.0               # s
    steps = [                    # each an absolute reference (rad; m for a prismatic joint) from `time` (s) on
        { joint = "eps1", time = 0.25, value = -0.5 },   # joint: a channel name of [arm] names
        { joint = "eps2", time = 1.5, value = 0.5 },
    ]

(``[[arm.tuning.steps]]`` tables say the same.) Every joint starts at zero, the hover pose. A robot
without the table is tuned on :func:`default_arm_tuning`. :func:`parse_arm_tuning` checks what the
table can say alone (keys, types, finite numbers, times in ``[0, duration)`` and increasing, each step a
change of its joint's reference); :func:`check_arm_tuning` checks it against the loaded arm (joint names,
limits). The tuning config (:mod:`uar_pin.tuning.config`) writes it as its ``[arm]`` channels, duration
and steps.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..core.config import Checker

__all__ = ["ArmStep", "ArmTuning", "parse_arm_tuning", "check_arm_tuning", "default_arm_tuning",
           "arm_tuning_toml", "DEFAULT_STEP", "DEFAULT_SPACING", "DEFAULT_START", "DEFAULT_SETTLE"]

# the rule for an arm whose description has no [arm.tuning]: each joint in turn, this far towards the roomier side
# of its limits (rad, or m), this long after the one before (s), from DEFAULT_START s; DEFAULT_SETTLE s after the last
DEFAULT_STEP = 0.2
DEFAULT_SPACING = 1.25
DEFAULT_START = 0.25
DEFAULT_SETTLE = 1.0

_KEYS = ("duration", "steps")
_STEP_KEYS = ("joint", "time", "value")


@dataclass(frozen=True)
class ArmStep:
    """One reference step of the arm's tuning scenario.

    Attributes
    ----------
    joint : str
        The joint's channel name (``[arm] names``; the paper's ``eps1``, ``eps2``).
    time : float
        When the reference changes, s.
    value : float
        The joint's absolute reference from ``time`` on, rad (m for a prismatic joint).
    """

    joint: str
    time: float
    value: float


@dataclass(frozen=True)
class ArmTuning:
    """The arm loop's tuning scenario: reference steps from the hover pose (every joint at zero).

    Attributes
    ----------
    duration : float
        Length of the tuning rollout, s; every step's time lies in ``[0, duration)``.
    steps : tuple of ArmStep
        In strictly increasing time.
    """

    duration: float
    steps: tuple

    @property
    def joints(self) -> tuple:
        """The joints the steps move, in the order they first move (the arm loop's tuned channels)."""
        return tuple(dict.fromkeys(s.joint for s in self.steps))


def parse_arm_tuning(chk: Checker, table, where: str = "arm.tuning") -> ArmTuning:
    """Validate an ``[arm.tuning]`` table alone (:func:`check_arm_tuning` checks it against the arm).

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
    ArmTuning

    Raises
    ------
    UarError
        (as ``chk``'s error) ``FILE: arm.tuning.steps[1].time = 9.0: expected a time in [0, arm.tuning.duration
        = 4) s``: an unknown or missing key, a non-finite number, an empty list, a time outside the rollout or
        out of order, a step to the reference its joint already has.
    """
    table = chk.keys(chk.table(where, table), _KEYS, where, required=_KEYS)
    duration = chk.number(f"{where}.duration", table["duration"], lo=0.0, lo_open=True,
                          expected="a duration > 0 (s)")
    raw = table["steps"]
    if not isinstance(raw, list) or not raw or not all(isinstance(e, dict) for e in raw):
        chk.fail(f"{where}.steps", raw, "a non-empty list of steps { joint = NAME, time = s, value = rad }")
    steps, reference = [], {}
    for i, entry in enumerate(raw):
        at = f"{where}.steps[{i}]"
        chk.keys(entry, _STEP_KEYS, at, required=_STEP_KEYS)
        joint = chk.string(f"{at}.joint", entry["joint"], expected="a joint's channel name (a string of [arm] names)")
        t = chk.number(f"{at}.time", entry["time"], lo=0.0, hi=duration, hi_open=True,
                       expected=f"a time in [0, {where}.duration = {duration:g}) s")
        if steps and t <= steps[-1].time:
            chk.fail(f"{at}.time", entry["time"], f"a time after the step before it ({steps[-1].time:g} s): one "
                                                  "step at a time, in order")
        value = chk.number(f"{at}.value", entry["value"], expected="a finite joint reference (rad)")
        before = reference.get(joint, 0.0)
        if abs(value - before) < 1e-9:
            chk.fail(f"{at}.value", entry["value"], f"a change of {joint}'s reference (it is already {before:g} rad "
                                                    "before the step; every joint starts at zero)")
        reference[joint] = value
        steps.append(ArmStep(joint, t, value))
    return ArmTuning(duration=duration, steps=tuple(steps))


def check_arm_tuning(chk: Checker, tuning: ArmTuning, joints, where: str = "arm.tuning") -> None:
    """Check a parsed scenario against the loaded arm: every step names one of its channels, within its limits.

    Parameters
    ----------
    chk : Checker
        Raises the robot's error naming its file.
    tuning : ArmTuning
    joints : ArmJoints
        The arm (:class:`uar_pin.robot.nominal.ArmJoints`): channel names and position limits, rad.
    where : str
        The table's name in the file.
    """
    names = tuple(joints.coordinates)
    for i, s in enumerate(tuning.steps):
        at = f"{where}.steps[{i}]"
        if s.joint not in names:
            chk.fail(f"{at}.joint", s.joint, f"one of the arm's channels {list(names)} ([arm] names)")
        k = names.index(s.joint)
        lo, hi = float(joints.lower[k]), float(joints.upper[k])
        if not lo <= s.value <= hi:
            chk.fail(f"{at}.value", s.value, f"a reference within {s.joint}'s limits [{lo:.6g}, {hi:.6g}] rad")


def default_arm_tuning(joints) -> ArmTuning:
    """The scenario of an arm whose description does not give one: every joint in turn steps
    :data:`DEFAULT_STEP` away from zero, towards the roomier side of its limits, :data:`DEFAULT_SPACING` s apart.

    Parameters
    ----------
    joints : ArmJoints
        The arm: channel names and position limits, rad.
    """
    steps = []
    for k, c in enumerate(joints.coordinates):
        up = float(joints.upper[k]) >= -float(joints.lower[k])
        steps.append(ArmStep(c, DEFAULT_START + DEFAULT_SPACING * k, DEFAULT_STEP if up else -DEFAULT_STEP))
    return ArmTuning(duration=DEFAULT_START + DEFAULT_SPACING * len(steps) + DEFAULT_SETTLE, steps=tuple(steps))


def arm_tuning_toml(tuning: ArmTuning) -> str:
    """The ``[arm.tuning]`` table that :func:`parse_arm_tuning` reads back as ``tuning`` (numbers round-trip)."""
    rows = "".join(f"    {{ joint = \"{s.joint}\", time = {float(s.time)!r}, value = {float(s.value)!r} }},\n"
                   for s in tuning.steps)
    return (f"[arm.tuning]                 # the arm loop's default tuning scenario (uar tune --loop arm)\n"
            f"duration = {float(tuning.duration)!r}               # s\n"
            f"steps = [                    # joint ([arm] names): its reference, rad, from `time`, s, on\n{rows}]\n")

