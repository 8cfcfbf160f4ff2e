"""Lost control is a failure (uar_pin.scenario.health): runs that lose control are marked failed with the time,
the channel and the reason; runs that fly are not; the rule's numbers come from the file."""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest

import uar_pin
from uar_pin.cli import main
from uar_pin.control.gains import default_gains
from uar_pin.jobs.mission import evaluate_mission, mission_scenario
from uar_pin.scenario.health import (DEFAULT_FAILURE_RULE, REASONS, assess, limited_inputs, saturation_windows,
                                     tracking_bounds, update_rows)
from uar_pin.scenario.metrics import tracked_reference
from uar_pin.scenario.run import run_scenario
from uar_pin.scenario.spec import DEFAULT_CONFIG, ScenarioError, parse_scenario

WINDOW = DEFAULT_FAILURE_RULE.saturation_window          # s
# a step on every channel, one after another (m, rad; pitch and roll: offsets on the position loop's commands)
EVERY_STEP = "".join(f'[[reference.steps]]\nchannel = "{c}"\ntime = {t}\nvalue = {v}\n' for c, t, v in (
    ("x", 0.5, 1.0), ("y", 1.0, -1.0), ("z", 1.5, 1.5), ("yaw", 2.0, 0.5), ("pitch", 2.5, 0.2), ("roll", 3.0, -0.2),
    ("eps1", 3.5, -0.5), ("eps2", 4.0, 0.5)))


@pytest.fixture(scope="module")
def robot():
    return uar_pin.load_robot()


def _scaled_gains(robot, kind: str, channel: str, factor: float):
    """The default gains with one channel's loop gain times ``1 / factor`` (LADRC: b0 times ``factor``)."""
    g = default_gains(robot, kind)
    c = g.channels[channel]
    if kind == "ladrc":
        return g.with_channels(**{channel: dataclasses.replace(c, b0=c.b0 * factor)})
    return g.with_channels(**{channel: dataclasses.replace(c, kp=c.kp / factor, ki=c.ki / factor, kd=c.kd / factor)})


def _fly(tmp_path, robot, text: str, gains=None):
    """Run scenario ``text`` (gains written beside it when given); return (result, metrics)."""
    if gains is not None:
        (tmp_path / "gains.toml").write_text(gains.to_toml())
        text = f'[controller]\nkind = "{gains.kind}"\ngains = "gains.toml"\n' + text
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return run_scenario(parse_scenario(text, str(path)), robot)


# -- the rule and the file ------------------------------------------------------------------------------------------

def test_the_default_rule_is_the_default_config():
    assert parse_scenario(DEFAULT_CONFIG, "default").failure_rule == DEFAULT_FAILURE_RULE
    assert parse_scenario("", "empty").failure_rule == DEFAULT_FAILURE_RULE
    assert "[failure]" in DEFAULT_CONFIG and "saturation_limit" in DEFAULT_CONFIG


@pytest.mark.parametrize("text, message", [
    ("[failure]\nposition_flor = 1.0\n", r"\[failure\] position_flor = 1.0: unknown key"),
    ("[failure]\nposition_floor = 0.0\n", r"failure.position_floor = 0.0: expected a number > 0"),
    ("[failure]\nsaturation_limit = 1.0\n", r"failure.saturation_limit = 1.0: expected a number in \[0, 1\)"),
    ("[failure]\ntracking_factor = -1.0\n", r"failure.tracking_factor = -1.0: expected a number >= 0"),
    ("[failure]\nsaturation_window = \"1 s\"\n", r"failure.saturation_window = '1 s': expected a number"),
    ("failure = 3\n", r"failure = 3: expected a table \[failure\]"),
])
def test_bad_failure_section_is_one_line(text, message):
    with pytest.raises(ScenarioError, match=r"^s\.toml: " + message) as info:
        parse_scenario(text, "s.toml")
    assert "\n" not in str(info.value)


def test_a_rule_built_in_python_is_checked_too():
    with pytest.raises(uar_pin.UarError, match=r"^FailureRule: failure.saturation_window = 0.0: expected a number > 0$"):
        dataclasses.replace(DEFAULT_FAILURE_RULE, saturation_window=0.0)


def test_the_rules_numbers_come_from_the_file(tmp_path, robot):
    """A 1 m step on x: within the default bound; with the file's floor 0.1 m and factor 0.5 the bound is
    0.1 + 0.5 x 1 = 0.6 m < 1 m, so it fails at the step itself; the file's saturation limit likewise."""
    step = '[sim]\nduration = 2.0\n[[reference.steps]]\nchannel = "x"\ntime = 0.5\nvalue = 1.0\n'
    _, m = _fly(tmp_path, robot, step)
    assert not m["failed"] and m["failure"] is None
    scn_text = step + "[failure]\nposition_floor = 0.1\ntracking_factor = 0.5\n"
    _, m = _fly(tmp_path, robot, scn_text)
    f = m["failure"]
    assert m["failed"] and (f["reason"], f["channel"]) == ("tracking", "x")
    assert f["time"] == pytest.approx(0.5, abs=1e-9)
    assert "bound 0.6 m (floor 0.1 m + 0.5 x reference range 1 m)" in f["detail"]
    # the PID's 1 m step cuts the thrust and the pitch torque at the updates just after it (14 % of the worst
    # 1 s window, not a failure by default): with the file's 10 % of a 0.5 s window it fails
    pid = default_gains(robot, "pid")
    _, m = _fly(tmp_path, robot, step, pid)
    assert not m["failed"]
    _, m = _fly(tmp_path, robot, step + "[failure]\nsaturation_limit = 0.1\nsaturation_window = 0.5\n", pid)
    f = m["failure"]
    assert m["failed"] and f["reason"] == "saturation" and 0.5 < f["time"] < 1.0, f
    assert re.match(r"1\d\.\d % of the 250 attitude updates in ", f["detail"])


# -- runs that lose control -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["ladrc", "pid"])
def test_an_absurd_z_gain_fails_on_z_saturation_within_a_window(tmp_path, robot, kind):
    """LADRC b0 x 0.05 on z, the PID's z gains x 50: after a 0.2 m step on z at 0.5 s the thrust is pinned to its
    limits. (The PID's gains x 20 bang the thrust between its limits at 88-92 % of the updates: that run fails
    too, 1.1 s after the step.)"""
    res, m = _fly(tmp_path, robot, '[sim]\nduration = 3.0\n[[reference.steps]]\nchannel = "z"\ntime = 0.5\n'
                  'value = 1.2\n', _scaled_gains(robot, kind, "z", 0.05 if kind == "ladrc" else 0.02))
    f = m["failure"]
    assert m["failed"] and not m["diverged"]
    assert (f["reason"], f["channel"]) == ("saturation", "z")
    k = update_rows(res)
    began = res.t[k[np.argmax(limited_inputs(res, k + 1)["z"])]]         # the first update whose thrust was cut
    assert 0.5 <= began < 0.51                                           # it began with the step
    assert began + DEFAULT_FAILURE_RULE.saturation_limit * WINDOW <= f["time"] <= began + WINDOW


def test_a_robot_that_cannot_hold_its_weight_fails_on_z_within_a_window(tmp_path, robot):
    """Every mass x 2.5: the weight is 103 N, the rotors make 90 N at most; it falls from t = 0."""
    res, m = _fly(tmp_path, robot, "[sim]\nduration = 2.0\n[vehicle]\nmass_scale = 2.5\n")
    f = m["failure"]
    assert m["failed"] and not m["diverged"] and f["channel"] == "z" and f["reason"] in ("tracking", "saturation")
    assert 0.0 < f["time"] <= WINDOW + 1e-9
    # the definition, sample by sample: the first sample whose z error exceeds the floor (no z reference motion)
    k = np.flatnonzero(np.abs(res.q[:, 2] - 1.0) > DEFAULT_FAILURE_RULE.position_floor)[0]
    assert f["reason"] == "tracking" and f["time"] == res.t[k]


def test_a_robot_that_climbs_saturated_is_not_a_success(tmp_path, robot):
    """The issue's failure: b0 x 0.05 on roll pins the allocation; the robot climbs (22 m in 10 s) with no state
    out of the plant's bounds. It fails on saturation, named after roll (the thrust is cut to make room for it)."""
    res, m = _fly(tmp_path, robot, "[sim]\nduration = 3.0\n", _scaled_gains(robot, "ladrc", "roll", 0.05))
    f = m["failure"]
    assert not m["diverged"] and res.q[-1, 2] > 2.0                      # climbing
    assert m["failed"] and (f["reason"], f["channel"]) == ("saturation", "roll")
    assert f["time"] <= 2 * WINDOW
    assert re.search(r"inputs cut: .*roll", f["detail"])


def test_a_diverged_run_fails_with_the_channel_that_left_its_bounds(tmp_path, robot):
    res, m = _fly(tmp_path, robot, '[sim]\nduration = 1.0\n[[disturbance.steps]]\nchannel = "yaw"\ntime = 0.5\n'
                  'value = 1.0e5\nduration = 0.1\n')
    f = m["failure"]
    assert m["diverged"] and m["failed"] and (f["reason"], f["channel"]) == ("diverged", "yaw")
    assert f["time"] == m["diverged_at"] and "\n" not in f["detail"]


def test_a_diverged_freeflyer_run_names_the_channel_of_its_euler_view(tmp_path):
    """On the free-flyer root the state holds a quaternion and body rates; the channel named is read from the
    state's Euler view (the channels' coordinates), as on the Euler root: a 1e5 N m yaw torque spins it out of
    the rate bound on yaw."""
    res, m = _fly(tmp_path, uar_pin.load_robot(root="freeflyer"), '[sim]\nduration = 1.0\n[[disturbance.steps]]\n'
                  'channel = "yaw"\ntime = 0.5\nvalue = 1.0e5\nduration = 0.1\n')
    f = m["failure"]
    assert m["diverged"] and (f["reason"], f["channel"]) == ("diverged", "yaw"), f
    assert "yaw = " in f["detail"]


# -- runs that fly --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["ladrc", "pid", "geometric"])
def test_hover_and_a_step_on_every_channel_are_not_failures(tmp_path, robot, kind):
    gains = default_gains(robot, kind)
    for text in ("[sim]\nduration = 3.0\n", "[sim]\nduration = 6.0\n" + EVERY_STEP):
        res, m = _fly(tmp_path, robot, text, gains)
        assert not m["failed"] and m["failure"] is None, (kind, m["failure"])
        # and not by a hair: the largest error is below 0.7 of its bound on every channel (measured: LADRC 0.46,
        # on yaw, pitch, roll and the joints right after their steps; PID 0.63, yaw, given up by the allocation
        # while the y step saturates it)
        ref = tracked_reference(res)
        floors = DEFAULT_FAILURE_RULE.floors(robot.loops)
        bound = tracking_bounds(ref, np.array([floors[c] for c in robot.channels]),
                                DEFAULT_FAILURE_RULE.tracking_factor)
        assert np.max(np.abs(ref - res.q) / bound) < 0.7


@pytest.mark.parametrize("kind", ["ladrc", "pid", "geometric"])
def test_the_mission_is_not_a_failure(robot, kind):
    scn = mission_scenario(None, kind)
    res, m = run_scenario(scn, robot)
    assert not m["failed"] and m["failure"] is None
    assert evaluate_mission(res, scn, robot)["criteria"]["in_control"] == {"ok": True, "failure": None,
                                                                          "diverged_at": None}


def test_x_and_y_are_not_tracked_under_altitude_hold(tmp_path, robot):
    """position_hold = "z": a roll step makes y drift far (nothing holds it); that is not lost control."""
    res, m = _fly(tmp_path, robot, '[sim]\nduration = 3.0\n[controller]\nposition_hold = "z"\n'
                  '[[reference.steps]]\nchannel = "roll"\ntime = 0.5\nvalue = 0.2\n')
    assert np.abs(res.q[:, 1]).max() > 2 * DEFAULT_FAILURE_RULE.position_floor
    assert not m["failed"]


def test_a_mission_that_loses_control_fails_in_control(robot):
    from uar_pin.jobs.mission import MISSION_CONFIG

    scn = parse_scenario(MISSION_CONFIG + "\n[vehicle]\nmass_scale = 2.5\n", "heavy mission")
    res, _ = run_scenario(scn, robot)
    ev = evaluate_mission(res, scn, robot)
    assert not ev["success"] and "in_control" in ev["failed"]
    assert ev["criteria"]["in_control"]["failure"]["channel"] == "z"


# -- what the rule reads, against direct computations ---------------------------------------------------------------

def test_the_reconstructed_flags_are_the_cascades_saturation_flag(tmp_path, robot):
    """The union of the inputs cut by a limit (and the tilt limit) is the cascade's ``saturated`` flag, update for
    update, on runs that hit the tilt limit (the PID's and the geometric kind's), the total thrust, the allocation and
    a joint's effort."""
    cases = [("[sim]\nduration = 4.0\n[[reference.steps]]\nchannel = \"x\"\ntime = 0.5\nvalue = 3.0\n",
              default_gains(robot, "pid")),
             ("[sim]\nduration = 4.0\n[[reference.steps]]\nchannel = \"x\"\ntime = 0.5\nvalue = 3.0\n",
              default_gains(robot, "geometric")),
             ("[sim]\nduration = 2.0\n", _scaled_gains(robot, "ladrc", "roll", 0.05)),
             ("[sim]\nduration = 2.0\n[[reference.steps]]\nchannel = \"eps1\"\ntime = 0.2\nvalue = -0.5\n",
              _scaled_gains(robot, "ladrc", "eps1", 0.05))]
    hit = set()
    for text, gains in cases:
        res, _ = _fly(tmp_path, robot, text, gains)
        k = update_rows(res)
        count = res.x[:, -1]                                    # the closed loop's count of saturated updates
        flag = (count[k + 1] - count[k]) > 0.5
        limited = limited_inputs(res, k + 1, tilt=True)
        np.testing.assert_array_equal(np.logical_or.reduce(list(limited.values())), flag)
        assert flag.sum() > 50
        hit |= {c for c, v in limited.items() if v.any()}
    assert {"z", "pitch", "roll", "eps1"} <= hit


def test_saturation_windows_and_tracking_bounds_are_their_definitions(tmp_path, robot):
    """Against a plain loop over windows and over samples, for seeded random window lengths (exact: counts)."""
    res, _ = _fly(tmp_path, robot, "[sim]\nduration = 3.0\n[noise]\ninput_variance = 0.01\n",
                  _scaled_gains(robot, "pid", "roll", 0.1))
    h = res.loop.cascade.options.h_attitude
    k = update_rows(res)
    np.testing.assert_array_equal(k, np.arange(0, len(res.t) - 1, 2))   # every other plant step at divider 2
    flags = np.logical_or.reduce(list(limited_inputs(res, k + 1).values()))
    assert 0.1 < flags.mean() < 0.99
    rng = np.random.default_rng(20260415)
    for window in rng.uniform(0.01, 1.5, 5):
        fraction, rows, n_w = saturation_windows(res, window)
        assert n_w == max(1, round(window / h))
        direct = [flags[j - n_w + 1:j + 1].mean() for j in range(n_w - 1, len(k))]
        np.testing.assert_allclose(fraction, direct, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(rows, k[n_w - 1:] + 1)
    ref = rng.normal(size=(200, 3)).cumsum(axis=0)
    floors = rng.uniform(0.1, 1.0, 3)
    bound = tracking_bounds(ref, floors, 1.5)
    for n in (1, 17, 200):
        np.testing.assert_allclose(bound[n - 1], floors + 1.5 * (ref[:n].max(axis=0) - ref[:n].min(axis=0)),
                                   rtol=0, atol=1e-12)


def test_assess_reports_the_earliest_failure(tmp_path, robot):
    """One run, three rules: saturation only, tracking only, both possible -- the last reports the earlier."""
    res, _ = _fly(tmp_path, robot, "[sim]\nduration = 3.0\n", _scaled_gains(robot, "ladrc", "roll", 0.05))
    loose = dataclasses.replace(DEFAULT_FAILURE_RULE, position_floor=100.0, attitude_floor=10.0, joint_floor=10.0)
    both = dataclasses.replace(DEFAULT_FAILURE_RULE, position_floor=0.2)
    sat = assess(res, loose)
    track = assess(res, dataclasses.replace(both, saturation_window=100.0))      # no whole window: no saturation
    assert sat["reason"] == "saturation" and track["reason"] == "tracking" and sat["time"] != track["time"]
    assert assess(res, both) == min(sat, track, key=lambda f: f["time"])
    assert REASONS == ("diverged", "tracking", "saturation")


# -- the command ----------------------------------------------------------------------------------------------------

def test_uar_simulate_exits_3_with_one_line(tmp_path, capsys):
    config = tmp_path / "heavy.toml"
    config.write_text("[sim]\nduration = 2.0\n[vehicle]\nmass_scale = 2.5\n")
    out = tmp_path / "out"
    assert main(["simulate", str(config), "--out", str(out)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert re.fullmatch(r"uar simulate: .*heavy\.toml: failed at t = 0\.\d{3} s on z: tracking \(\|error\| = .*\)",
                        err[0]), err[0]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["failed"] is True and metrics["diverged"] is False
    assert set(metrics["failure"]) == {"time", "channel", "reason", "detail"}
    assert metrics["failure"]["channel"] == "z" and metrics["failure"]["reason"] == "tracking"


def test_uar_simulate_of_a_good_run_exits_0_with_failed_false(tmp_path, capsys):
    config = tmp_path / "hover.toml"
    config.write_text("[sim]\nduration = 1.0\n")
    assert main(["simulate", str(config), "--out", str(tmp_path / "o")]) == 0
    assert capsys.readouterr().err == ""
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert metrics["failed"] is False and metrics["failure"] is None


@pytest.mark.parametrize("robot_file", [None, "urdf/x8_arm3.toml"])
def test_disturbance_columns_on_both_roots(robot_file):
    """A disturbance's channel goes to its own coordinate on the Euler root; on the free-flyer root to the body wrench
    entry of the same axis (x, y, z forces; roll, pitch, yaw torques about body x, y, z) and the joints' own."""
    from uar_pin.scenario.inputs import disturbance_columns
    from uar_pin.sim.closedloop import ClosedLoop

    for root in ("euler", "freeflyer"):
        robot = uar_pin.load_robot(robot_file=robot_file, root=root) if robot_file else uar_pin.load_robot(root=root)
        loop = ClosedLoop(robot, "pid")
        columns = disturbance_columns(loop)
        assert sorted(columns.values()) == list(range(robot.model.nv)) and list(columns) == list(robot.channels)
        hub = [columns[c] for c in ("x", "y", "z", "roll", "pitch", "yaw")]
        assert hub == ([0, 1, 2, 5, 4, 3] if root == "euler" else [0, 1, 2, 3, 4, 5])
        assert [columns[c] for c in robot.channels[6:]] == list(range(6, robot.model.nv))
