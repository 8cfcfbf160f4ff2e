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


def test_analyze_takes_a_gains_file_for_its_kind_and_names_the_loops_it_destabilises(tmp_path, capsys):
    """A roll b0 a third of the plant's triples the loop gain, beyond the 2.3 dB the default roll loop can take:
    the file's roll loop is analysed, the table says it is unstable, stderr names it; the others keep theirs."""
    robot = uar_pin.load_robot()
    g = default_gains(robot, "ladrc")
    roll = g.channels["roll"]
    weak = g.with_channels(roll=type(roll)(wo=roll.wo, wc=roll.wc, b0=roll.b0 / 3))
    (tmp_path / "g.toml").write_text(weak.to_toml())
    out = tmp_path / "an"
    assert main(["analyze", "--kind", "ladrc", "--gains", str(tmp_path / "g.toml"), "--out", str(out)]) == 0
    doc = json.loads((out / "margins.json").read_text())
    rows = {r["channel"]: r for r in doc["channels"]}
    assert {r["kind"] for r in doc["channels"]} == {"ladrc"}
    assert doc["gains"] == {"ladrc": str(tmp_path / "g.toml")}
    assert not rows["roll"]["stable"] and all(r["stable"] for c, r in rows.items() if c != "roll")
    assert rows["roll"]["max_pole_modulus"] == pytest.approx(
        channel_margins(channel_loop(robot, weak, "roll"))["max_pole_modulus"], rel=1e-12)
    assert rows["pitch"]["phase_margin_deg"] == pytest.approx(
        channel_margins(channel_loop(robot, g, "pitch"))["phase_margin_deg"], rel=1e-12)
    assert "| roll | ladrc |" in (out / "margins.md").read_text() and "| NO |" in (out / "margins.md").read_text()
    assert "unstable sampled loops: ladrc roll" in capsys.readouterr().err


def test_analyze_delay_reaches_the_loops(tmp_path, monkeypatch):
    """``--delay`` is handed to the job, and a sample of delay costs phase on every channel."""
    import uar_pin.jobs.analyze as analyze

    seen = {}
    monkeypatch.setattr(analyze, "run_analysis", lambda *a, **kw: seen.update(kw) or {"rows": [], "paths": []})
    assert main(["analyze", "--kind", "pid", "--delay", "2", "--out", str(tmp_path / "o")]) == 0
    assert seen["delay"] == 2 and seen["kinds"] == ("pid",)
    monkeypatch.undo()
    robot = uar_pin.load_robot()
    res = analyze.run_analysis(tmp_path / "late", robot, kinds=("ladrc",), delay=1, plots=False, progress=None)
    assert json.loads((tmp_path / "late" / "margins.json").read_text())["delay_samples"] == 1
    g = default_gains(robot, "ladrc")
    for r in res["rows"]:
        assert r["delay_samples"] == 1
        assert r["phase_margin_deg"] < channel_margins(channel_loop(robot, g, r["channel"]))["phase_margin_deg"]


def test_the_lag_aware_observers_margins(tmp_path):
    from uar_pin.jobs.analyze import run_analysis

    robot = uar_pin.load_robot()
    plain = run_analysis(tmp_path / "plain", robot, kinds=("ladrc",), plots=False, progress=None)
    aware = run_analysis(tmp_path / "aware", robot, kinds=("ladrc",), plots=False, progress=None, observer_lag=True)
    pm = {name: {r["channel"]: r["phase_margin_deg"] for r in res["rows"]} for name, res in
          (("plain", plain), ("aware", aware))}
    for c in ("z", "yaw", "pitch", "roll"):          # the rotor-driven channels gain margin ...
        assert pm["aware"][c] > pm["plain"][c] + 5.0, c
    for c in ("x", "y", *robot.loops["arm"]):          # ... the others are the same loops
        assert pm["aware"][c] == pm["plain"][c], c
    assert "observer_lag" in (tmp_path / "aware" / "margins.md").read_text()


def test_run_analysis_defaults_to_every_registered_kind(tmp_path):
    """Called from Python without ``kinds`` it analyses what ``uar analyze --kind all`` does, in the same order."""
    from uar_pin.jobs.analyze import run_analysis

    robot = uar_pin.load_robot()
    res = run_analysis(tmp_path / "all", robot, plots=False, progress=None)
    assert [(r["kind"], r["channel"]) for r in res["rows"]] == [(k, c) for k in KIND_NAMES for c in robot.channels]
