"""The arm loop's default tuning scenario comes from the robot description (``Robot.arm_tuning``).

The paper's printed config is the one main printed before the steps moved into the robot description: the text
``uar tune --print-config`` printed at commit 7a9715a (``tests/tuning/data/tuning_config_*.toml``, written by that
commit's own ``config_text`` -- regenerate with ``git show 7a9715a:uar_pin/tuning/config.py`` if it ever must
change), for the paper's robot and for the example robots whose files have no ``[arm.tuning]``; the configs the
parser builds from it and from nothing are the same. x8_arm3's file has a table: ``uar tune --print-config
--robot`` prints those steps, and the arm loop tunes on them.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import uar_pin
from uar_pin.cli import main
from uar_pin.tuning.config import DEFAULT_CONFIG, config_text, parse_config
from uar_pin.tuning.run import run_tuning

from conftest import REPO

URDF_DIR = REPO / "urdf"
X8 = URDF_DIR / "x8_arm3.toml"
BEFORE = Path(__file__).parent / "data"          # what main printed at 7a9715a, per robot


def _before(name: str) -> str:
    return (BEFORE / f"tuning_config_{name}.toml").read_text()


def _loops(cfg) -> dict:
    return {name: dataclasses.asdict(lc) for name, lc in cfg.loops.items()}


def test_the_default_config_names_no_joint():
    arm = DEFAULT_CONFIG.split("\n[arm]\n")[1]
    assert "eps1" not in DEFAULT_CONFIG and "[[arm.steps]]" not in arm
    assert not any(line.startswith(("channels", "duration")) for line in arm.splitlines())


def test_the_papers_printed_config_is_the_one_main_printed(capsys):
    old = _before("paper")
    assert 'channel = "eps2"' in old
    assert main(["tune", "--print-config"]) == 0
    assert capsys.readouterr().out == old
    for robot in (uar_pin.load_robot(), uar_pin.load_robot(robot_file=URDF_DIR / "uar.toml")):
        assert config_text(robot) == old
        assert _loops(parse_config(None, robot=robot)) == _loops(parse_config(old, robot=robot))
    assert _loops(parse_config(None)) == _loops(parse_config(old))
    assert parse_config(None).text == old         # what a run records: a checkpoint of main's resumes


@pytest.mark.parametrize("name", ["quad_arm1", "hex_tilt_arm2", "cad_arm"])
def test_an_example_robot_without_the_table_prints_what_main_printed(name):
    robot = uar_pin.load_robot(robot_file=URDF_DIR / f"{name}.toml")
    old = _before(name)
    assert config_text(robot) == old
    assert _loops(parse_config(None, robot=robot)) == _loops(parse_config(old, robot=robot))


def test_an_example_robots_own_table_is_printed_and_parsed(capsys):
    assert main(["tune", "--print-config", "--robot", str(X8)]) == 0
    text = capsys.readouterr().out
    arm = text.split("\n[arm]\n")[1]
    assert arm.startswith('channels = ["turret", "shoulder", "elbow"]\nduration = 5.0\n')
    robot = uar_pin.load_robot(robot_file=X8)
    printed, built_in = parse_config(text, robot=robot).loops["arm"], parse_config(None, robot=robot).loops["arm"]
    assert printed == built_in
    assert [(s.channel, s.time, s.value) for s in printed.steps] == [
        ("shoulder", 0.25, 0.5), ("elbow", 1.75, -0.4), ("turret", 3.25, 0.6)]       # x8_arm3.toml's [arm.tuning]
    assert printed.duration == 5.0


def test_a_users_config_still_overrides_the_robots_steps():
    robot = uar_pin.load_robot(robot_file=X8)
    user = '[arm]\nchannels = ["elbow"]\nduration = 2.0\n[[arm.steps]]\nchannel = "elbow"\ntime = 0.5\nvalue = 0.3\n'
    lc = parse_config(user, "mine.toml", robot).loops["arm"]
    assert lc.channels == ("elbow",) and lc.duration == 2.0
    assert [(s.channel, s.time, s.value) for s in lc.steps] == [("elbow", 0.5, 0.3)]
    # channels alone: the robot's steps stay
    lc = parse_config('[arm]\nchannels = ["shoulder"]\n', "mine.toml", robot).loops["arm"]
    assert lc.channels == ("shoulder",) and len(lc.steps) == 3 and lc.duration == 5.0


def test_a_short_arm_loop_tuning_on_the_robots_own_steps():
    """A tiny colony, 16 evaluations: the run flies x8_arm3's three steps, tunes the three joints, never does worse
    than the defaults (food source 0 is the default gains)."""
    robot = uar_pin.load_robot(robot_file=X8)
    cfg = parse_config("[abc]\nfood_sources = 4\nlimit = 4\n", "tiny.toml", robot)
    res = run_tuning("arm", budget=16, seed=3, config=cfg, robot=robot, progress=False, plots=False)
    assert res.evaluations == 16 and res.finished
    assert res.problem.lc.channels == ("turret", "shoulder", "elbow")
    assert [s.channel for s in res.problem.lc.steps] == ["shoulder", "elbow", "turret"]
    assert res.best_cost <= res.default_cost
    terms = res.problem.evaluate_gains(res.gains)
    assert not terms["diverged"] and [s["channel"] for s in terms["steps"]] == ["shoulder", "elbow", "turret"]
    assert terms["cost"] == pytest.approx(res.best_cost, rel=1e-12)
