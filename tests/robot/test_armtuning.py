"""The arm loop's tuning scenario in the robot description (``[arm.tuning]``, uar_pin.robot.armtuning).

Where it comes from (the paper's parameter file, its generated robot file, an example robot's file, the
default rule), and every bad table answered with one line naming the file, the field, the value and what
was expected -- before any work, when the robot is loaded.
"""

from __future__ import annotations

import re
import shutil

import numpy as np
import pytest

import uar_pin
from uar_pin.core.errors import UarError
from uar_pin.robot.armtuning import ArmStep, ArmTuning, default_arm_tuning
from uar_pin.robot.params import DEFAULT_PARAMS_PATH, load_params
from uar_pin.robot.robotfile import RobotFileError, parse_robot_file

from conftest import REPO

URDF_DIR = REPO / "urdf"
X8 = URDF_DIR / "x8_arm3.toml"
# the paper's arm-loop sequence (the steps the tuning config named before they moved into the robot description)
PAPER = ArmTuning(4.0, (ArmStep("eps1", 0.25, -0.5), ArmStep("eps2", 1.5, 0.5), ArmStep("eps1", 2.75, -0.2)))


def test_the_paper_robot_carries_the_paper_sequence():
    """load_robot() (parameter file) and load_robot(robot_file="urdf/uar.toml") (its generated file) give it."""
    a, b = uar_pin.load_robot(), uar_pin.load_robot(robot_file=URDF_DIR / "uar.toml")
    assert a.arm_tuning == b.arm_tuning == uar_pin.default_params().arm.tuning == PAPER
    assert (a.origins["arm.tuning"], b.origins["arm.tuning"]) == ("parameters", "robot file")
    assert PAPER.joints == ("eps1", "eps2")


def test_an_example_robot_file_gives_its_own_steps():
    robot = uar_pin.load_robot(robot_file=X8)
    assert robot.origins["arm.tuning"] == "robot file"
    assert robot.arm_tuning == ArmTuning(5.0, (ArmStep("shoulder", 0.25, 0.5), ArmStep("elbow", 1.75, -0.4),
                                                ArmStep("turret", 3.25, 0.6)))
    assert robot.arm_tuning.joints == ("shoulder", "elbow", "turret")


@pytest.mark.parametrize("name", ["quad_arm1", "hex_tilt_arm2", "cad_arm"])
def test_without_the_table_the_default_rule(name):
    """Each joint in turn 0.2 rad towards the roomier side of its limits, 1.25 s apart, 1 s to settle."""
    robot = uar_pin.load_robot(robot_file=URDF_DIR / f"{name}.toml")
    j = robot.joints
    assert robot.origins["arm.tuning"] == "default rule" and robot.arm_tuning == default_arm_tuning(j)
    steps = robot.arm_tuning.steps
    assert [s.joint for s in steps] == list(j.coordinates)
    assert [s.time for s in steps] == [0.25 + 1.25 * k for k in range(j.count)]
    np.testing.assert_array_equal([s.value for s in steps], np.where(j.upper >= -j.lower, 0.2, -0.2))
    assert robot.arm_tuning.duration == 0.25 + 1.25 * j.count + 1.0


def test_both_table_layouts_read_the_same():
    """``steps = [ {...}, ... ]`` and ``[[arm.tuning.steps]]`` tables are the same TOML."""
    text = X8.read_text()
    inline = parse_robot_file(text, "x8.toml").arm_tuning
    head = text.split("[arm.tuning]")[0]
    tables = "".join(f"\n[[arm.tuning.steps]]\njoint = \"{s.joint}\"\ntime = {s.time!r}\nvalue = {s.value!r}\n"
                     for s in inline.steps)
    assert parse_robot_file(f"{head}[arm.tuning]\nduration = 5.0\n{tables}", "x8.toml").arm_tuning == inline


# name -> (text in x8_arm3.toml's [arm.tuning], its replacement, the message after "FILE: ")
BAD = {
    "unknown joint": ('joint = "shoulder", time = 0.25', 'joint = "wrist", time = 0.25',
                      r"arm.tuning.steps[0].joint = 'wrist': expected one of the arm's channels "
                      r"['turret', 'shoulder', 'elbow'] ([arm] names)"),
    "joint not a string": ('joint = "shoulder", time = 0.25', 'joint = 2, time = 0.25',
                           "arm.tuning.steps[0].joint = 2: expected a joint's channel name (a string of [arm] names)"),
    "time negative": ("time = 0.25", "time = -0.25",
                      "arm.tuning.steps[0].time = -0.25: expected a time in [0, arm.tuning.duration = 5) s"),
    "time at the end": ("time = 3.25", "time = 5.0",
                        "arm.tuning.steps[2].time = 5.0: expected a time in [0, arm.tuning.duration = 5) s"),
    "times out of order": ("time = 1.75", "time = 0.25",
                           "arm.tuning.steps[1].time = 0.25: expected a time after the step before it (0.25 s): "
                           "one step at a time, in order"),
    "value beyond the limits": ("value = 0.5 }", "value = 1.7 }",
                                "arm.tuning.steps[0].value = 1.7: expected a reference within shoulder's limits "
                                "[-0.3, 1.6] rad"),
    "value below the limits": ("value = -0.4 }", "value = -1.6 }",
                               "arm.tuning.steps[1].value = -1.6: expected a reference within elbow's limits "
                               "[-1.5, 1.5] rad"),
    "value not finite": ("value = 0.6 }", "value = nan }",
                         "arm.tuning.steps[2].value = nan: expected a finite joint reference (rad)"),
    "value no change": ("value = 0.5 }", "value = 0.0 }",
                        "arm.tuning.steps[0].value = 0.0: expected a change of shoulder's reference (it is already 0 "
                        "rad before the step; every joint starts at zero)"),
    "duration infinite": ("duration = 5.0 ", "duration = inf ",
                          "arm.tuning.duration = inf: expected a duration > 0 (s)"),
    "duration missing": ("duration = 5.0 ", "# duration = 5.0 ",
                         "arm.tuning.duration is missing: expected all of ['duration', 'steps']"),
    "empty list": (None, "steps = []",
                   "arm.tuning.steps = []: expected a non-empty list of steps { joint = NAME, time = s, value = rad }"),
    "unknown key of a step": ("value = 0.5 }", "value = 0.5, speed = 1.0 }",
                              "arm.tuning.steps[0].speed = 1.0: unknown key: expected one of ['joint', 'time', "
                              "'value']"),
    "missing key of a step": (", value = 0.5 }", " }",
                              "arm.tuning.steps[0].value is missing: expected all of ['joint', 'time', 'value']"),
    "unknown key of the table": ("duration = 5.0 ", "ramp = 1.0\nduration = 5.0 ",
                                 "arm.tuning.ramp = 1.0: unknown key: expected one of ['duration', 'steps']"),
}


def _broken_copy(tmp_path, old, new):
    """x8_arm3 (robot file and URDF) in tmp_path, its [arm.tuning] edited: ``old`` -> ``new`` (``None``: the
    whole steps list is ``new``)."""
    for ext in ("toml", "urdf"):
        shutil.copy(URDF_DIR / f"x8_arm3.{ext}", tmp_path / f"x8_arm3.{ext}")
    path = tmp_path / "x8_arm3.toml"
    head, table = path.read_text().split("[arm.tuning]")
    if old is None:
        table = re.sub(r"^steps = \[.*?^\]\n", new + "\n", table, count=1, flags=re.S | re.M)
    else:
        assert old in table, old
        table = table.replace(old, new, 1)
    path.write_text(f"{head}[arm.tuning]{table}")
    return path


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_table_is_one_line_naming_file_field_and_value(tmp_path, case):
    old, new, message = BAD[case]
    path = _broken_copy(tmp_path, old, new)
    with pytest.raises(UarError) as info:
        uar_pin.load_robot(robot_file=path)
    assert str(info.value) == f"{path}: {message}"


def test_the_check_command_answers_with_that_line(tmp_path, capfd):
    from uar_pin.cli import main

    path = _broken_copy(tmp_path, *BAD["value beyond the limits"][:2])
    assert main(["model", "--check", "--robot", str(path)]) == 1
    out, err = capfd.readouterr()
    ours = [line for line in err.splitlines() if line.startswith("uar:")]
    assert out == "" and ours == [f"uar: error: {path}: {BAD['value beyond the limits'][2]}"], err


def test_a_table_of_the_wrong_type_is_refused_when_the_file_is_read():
    text = X8.read_text().split("\n[arm.tuning]")[0] + "\ntuning = 3\n"      # a key of [arm], the file's last table
    with pytest.raises(RobotFileError, match=re.escape("x8.toml: arm.tuning = 3: expected a table [arm.tuning]")):
        parse_robot_file(text, "x8.toml")


def test_the_parameter_files_table_is_checked_too(tmp_path):
    """The paper's parameter file: its table is parsed with the file (ParameterError), its limits at load time."""
    text = DEFAULT_PARAMS_PATH.read_text()
    bad = tmp_path / "params.toml"
    bad.write_text(text.replace('{ joint = "eps2", time = 1.5, value = 0.5 }',
                                '{ joint = "eps2", time = 1.5, value = 0.5, speed = 2 }'))
    with pytest.raises(UarError, match=re.escape(f"{bad}: arm.tuning.steps[1].speed = 2: unknown key")):
        load_params(bad)
    # eps1's Table 2 range is -60 ... 10 deg: +0.5 rad (28.6 deg) is beyond it
    bad.write_text(text.replace('{ joint = "eps1", time = 0.25, value = -0.5 }',
                                '{ joint = "eps1", time = 0.25, value = 0.5 }'))
    with pytest.raises(UarError) as info:
        uar_pin.load_robot(params=load_params(bad))
    assert str(info.value) == (f"{bad}: arm.tuning.steps[0].value = 0.5: expected a reference within eps1's limits "
                               "[-1.0472, 0.174533] rad")
    bad.write_text(re.sub(r"\n\[arm\.tuning\].*", "\n", text, flags=re.S))
    with pytest.raises(UarError, match=re.escape(f"{bad}: arm.tuning is missing: expected the arm loop's default "
                                                 "tuning scenario")):
        load_params(bad)


def test_the_check_command_prints_the_scenario_and_where_it_came_from(capsys):
    from uar_pin.cli import main

    for argv, line in (([], "eps1 -0.5 rad at 0.25 s, eps2 +0.5 rad at 1.5 s, eps1 -0.2 rad at 2.75 s; 4 s "
                            "(uar tune --loop arm) [parameters]"),
                       (["--robot", str(X8)], "shoulder +0.5 rad at 0.25 s, elbow -0.4 rad at 1.75 s, turret +0.6 rad "
                                              "at 3.25 s; 5 s (uar tune --loop arm) [robot file]"),
                       (["--robot", str(URDF_DIR / "quad_arm1.toml")], "shoulder +0.2 rad at 0.25 s; 2.5 s (uar tune "
                                                                       "--loop arm) [default rule]")):
        assert main(["model", "--check", *argv]) == 0
        assert f"arm tuning    {line}\n" in capsys.readouterr().out
