"""``uar analyze`` end to end: the paper's robot and an example robot, every kind, a gains file."""

from __future__ import annotations

import json

import pytest

import uar_pin
from conftest import REPO
from uar_pin.cli import main
from uar_pin.control.gains import default_gains
from uar_pin.control.kinds import KIND_NAMES
from uar_pin.control.margins import channel_loop, channel_margins

QUAD = REPO / "urdf" / "quad_arm1.toml"


@pytest.mark.parametrize("robot_file", [None, QUAD], ids=["paper", "quad_arm1"])
def test_analyze_writes_the_margins_of_every_channel_and_kind(robot_file, tmp_path, capsys):
    out = tmp_path / "an"
    argv = ["analyze", "--out", str(out)] + (["--robot", str(robot_file)] if robot_file else [])
    assert main(argv) == 0
    robot = uar_pin.load_robot(robot_file=robot_file) if robot_file else uar_pin.load_robot()
    doc = json.loads((out / "margins.json").read_text())
    rows = doc["channels"]
    assert [(r["kind"], r["channel"]) for r in rows] == [(k, c) for k in KIND_NAMES for c in robot.channels]
    for r in rows:      # every default loop is stable, with margins on both sides
        assert r["stable"] and r["phase_margin_deg"] > 0 and r["gain_margin_db"] > 0
        assert r["gain_reduction_margin_db"] < 0 and r["delay_margin_s"] > 0 and r["sensitivity_peak"] >= 1.0
        assert r["bandwidth_hz"] == pytest.approx(r["bandwidth_rad_s"] / (2 * 3.141592653589793), rel=1e-12)
    # the numbers are those of the control layer
    g = default_gains(robot, "pid")
    want = channel_margins(channel_loop(robot, g, "yaw"))
    keys = ("gain_margin_db", "gain_reduction_margin_db", "phase_margin_deg", "delay_margin_s", "sensitivity_peak",
            "bandwidth_rad_s", "rate_hz", "b", "lag_s")
    assert {k: rows[len(robot.channels) + 3][k] for k in keys} == pytest.approx({k: want[k] for k in keys}, rel=1e-12)
    table = (out / "margins.md").read_text()
    assert table.count("\n| ") == 1 + len(rows)          # the header and one row per channel and kind
    for loop, chans in robot.loops.items():
        if chans:
            for name in (f"bode_{loop}.png", f"nyquist_{loop}.png"):
                assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob(".*"))                         # no temporary file left
    assert "smallest phase margin" in capsys.readouterr().out


def test_analyze_takes_a_gains_file_for_its_kind(tmp_path):
    robot = uar_pin.load_robot()
    g = default_gains(robot, "ladrc")
    roll = g.channels["roll"]
    slower = g.with_channels(roll=type(roll)(wo=roll.wo / 2, wc=roll.wc, b0=roll.b0))
    (tmp_path / "g.toml").write_text(slower.to_toml())
    out = tmp_path / "an"
    assert main(["analyze", "--kind", "ladrc", "--gains", str(tmp_path / "g.toml"), "--out", str(out)]) == 0
    doc = json.loads((out / "margins.json").read_text())
    rows = {r["channel"]: r for r in doc["channels"]}
    assert {r["kind"] for r in doc["channels"]} == {"ladrc"}
    assert doc["gains"] == {"ladrc": str(tmp_path / "g.toml")}
    assert rows["roll"]["phase_margin_deg"] == pytest.approx(
        channel_margins(channel_loop(robot, slower, "roll"))["phase_margin_deg"], rel=1e-12)
    assert rows["roll"]["phase_margin_deg"] != pytest.approx(rows["pitch"]["phase_margin_deg"], rel=1e-3)
    assert rows["pitch"]["phase_margin_deg"] == pytest.approx(
        channel_margins(channel_loop(robot, g, "pitch"))["phase_margin_deg"], rel=1e-12)
