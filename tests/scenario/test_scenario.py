"""Scenario files and `uar simulate`: the default config runs; every bad config is one clear line."""

from __future__ import annotations

import json

import numpy as np
import pytest

import uar_pin
from uar_pin.cli import main
from uar_pin.scenario.metrics import step_metrics
from uar_pin.scenario.spec import DEFAULT_CONFIG, parse_scenario

STEP = """
[sim]
duration = 3.0
[controller]
kind = "{kind}"
position_hold = "z"
[[reference.steps]]
channel = "roll"
time = 0.5
value = 0.2
[[disturbance.steps]]
channel = "pitch"
time = 1.5
value = 0.3
duration = 0.5
"""


def test_default_config_is_complete_and_valid():
    scn = parse_scenario(DEFAULT_CONFIG, "default")
    assert scn.duration == 10.0 and scn.dt == 0.001 and scn.kind == "ladrc"
    np.testing.assert_array_equal(scn.q0(), [0, 0, 1, 0, 0, 0, 0, 0])


def test_print_config(capsys):
    assert main(["simulate", "--print-config"]) == 0
    assert capsys.readouterr().out == DEFAULT_CONFIG


@pytest.mark.parametrize("kind", ["ladrc", "pid", "geometric"])
def test_simulate_writes_metrics_trajectory_and_plots(tmp_path, capsys, kind):
    config = tmp_path / "step.toml"
    config.write_text(STEP.format(kind=kind))
    out = tmp_path / "out"
    assert main(["simulate", str(config), "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["channels"]) == {"x", "y", "z", "yaw", "pitch", "roll", "eps1", "eps2"}
    roll = metrics["channels"]["roll"]
    for key in ("rmse", "max_error", "itae", "settling_time", "overshoot"):
        assert key in roll
    assert roll["settled"] and 0 < roll["settling_time"] < 2.0
    assert metrics["diverged"] is False and metrics["diverged_at"] is None
    assert 0.0 <= metrics["saturation_fraction"] <= 1.0
    data = np.load(out / "trajectory.npz")
    for key in ("t", "q", "v", "reference", "rotor_thrust", "joint_torque", "observer"):
        assert key in data
    assert data["q"].shape == (3001, 8) and data["observer"].shape == (3001, 8, 3)
    for png in ("position.png", "attitude.png", "arm.png", "actuators.png"):
        assert (out / png).stat().st_size > 10_000
    assert "wrote" in capsys.readouterr().out


BAD = {
    "unknown section": ("[simulation]\nduration = 1.0\n", r"\[simulation\]: unknown section"),
    "unknown key": ("[sim]\nduratoin = 1.0\n", r"\[sim\] duratoin = 1.0: unknown key"),
    "wrong type": ("[sim]\nduration = \"long\"\n", r"sim.duration = 'long': expected a number"),
    "negative duration": ("[sim]\nduration = -1.0\n", r"sim.duration = -1.0: expected a number > 0"),
    "unknown channel": ("[[reference.steps]]\nchannel = \"rol\"\ntime = 1.0\nvalue = 0.1\n",
                        r"reference.steps\[0\].channel = 'rol': expected one of"),
    "negative disturbance duration": (
        "[[disturbance.steps]]\nchannel = \"roll\"\ntime = 1.0\nvalue = 0.1\nduration = -2.0\n",
        r"disturbance.steps\[0\].duration = -2.0: expected a number > 0"),
    "bad controller": ("[controller]\nkind = \"lqr\"\n", r"controller.kind = 'lqr': expected one of \['ladrc', 'pid', 'geometric'\]"),
    "release before grasp": ("[payload]\nmass = 0.3\ngrasp_time = 5.0\nrelease_time = 2.0\n",
                             r"payload.release_time = 2.0: expected >= payload.grasp_time"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_config_is_one_clear_line_and_nothing_runs(tmp_path, capsys, case):
    text, message = BAD[case]
    config = tmp_path / "bad.toml"
    config.write_text(text)
    out = tmp_path / "out"
    assert main(["simulate", str(config), "--out", str(out)]) == 1
    _, err = capsys.readouterr()
    assert err.startswith(f"uar: error: {config}: ") and err.count("\n") == 1, err
    import re
    assert re.search(message, err), err
    assert not out.exists()


def test_bad_gains_file_is_named(tmp_path, capsys):
    gains = tmp_path / "gains.toml"
    gains.write_text('kind = "ladrc"\n[roll]\nwo = 0.0\n')
    config = tmp_path / "c.toml"
    config.write_text('[sim]\nduration = 0.1\n[controller]\ngains = "gains.toml"\n')
    assert main(["simulate", str(config), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert f"{config}: controller.gains" in err and "[roll] wo = 0.0: expected a finite number > 0" in err
    assert not (tmp_path / "o").exists()
    gains.write_text(uar_pin.control.default_gains(uar_pin.load_robot(), "pid").to_toml())
    assert main(["simulate", str(config), "--out", str(tmp_path / "o")]) == 1
    assert "holds 'pid' gains: expected 'ladrc'" in capsys.readouterr().err


def test_step_metrics_on_a_known_signal():
    t = np.linspace(0, 10, 10_001)
    y = np.where(t < 1, 0.0, 1 - np.exp(-(t - 1) / 0.5) * np.cos(4 * (t - 1)))
    m = step_metrics(t, y, target=1.0, before=0.0, t_step=1.0)
    envelope = 0.5 * np.log(1 / 0.02)                     # exp(-ts/0.5) = 2 %: the envelope bound
    assert 0.5 < m["settling_time"] <= envelope + 1e-3
    assert m["overshoot"] == pytest.approx(100 * (y.max() - 1.0), rel=1e-9)


@pytest.mark.parametrize("section,words", [
    ('[[reference.steps]]\nchannel = "z"\ntime = 12.0\nvalue = 1.5\n', "reference.steps[0].time = 12.0"),
    ('[[disturbance.steps]]\nchannel = "roll"\ntime = 10.0\nvalue = 0.5\nduration = 1.0\n', "disturbance.steps[0].time"),
    ('[[reference.waypoints]]\ntime = 11.0\nduration = 2.0\nx = 1.0\n', "reference.waypoints"),
    ('[payload]\nmass = 0.3\ngrasp_time = 15.0\n', "payload.grasp_time = 15.0"),
    ('[[wind.gusts]]\ntime = 20.0\nduration = 1.0\nforce = [1.0, 0.0, 0.0]\n', "wind.gusts"),
    ('[[reference.joints]]\ntime = 0.0\neps1 = 0.0\neps2 = 0.0\n[[reference.joints]]\ntime = 10.5\neps1 = 0.1\neps2 = 0.0\n',
     "reference.joints"),
])
def test_events_after_the_end_of_the_run_are_errors(section, words):
    """One rule for every timed entry (as the tuning config's): before sim.duration (a joint knot may be at it)."""
    from uar_pin.scenario.spec import ScenarioError, parse_scenario

    with pytest.raises(ScenarioError) as err:
        parse_scenario("[sim]\nduration = 10.0\n" + section, "late.toml")
    assert str(err.value).startswith("late.toml: ") and words in str(err.value)
    assert "before the end of the run (sim.duration = 10 s)" in str(err.value)
    knot_at_end = "[[reference.joints]]\ntime = 0.0\neps1 = 0.0\neps2 = 0.0\n[[reference.joints]]\ntime = 10.0\n" \
                  "eps1 = 0.1\neps2 = 0.0\n"
    assert parse_scenario("[sim]\nduration = 10.0\n" + knot_at_end, "ok.toml").joints[-1].time == 10.0
