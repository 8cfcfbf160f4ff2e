"""Flight-conditions profiles (uar_pin.scenario.conditions): files, overrides, the series they draw, and the
paper's mission flown under them.

``ideal`` must leave every result bitwise unchanged (same compiled loop, same inputs); ``lab`` and ``outdoor``
are flown and their success and RMSE printed for the report, without asserting an outcome of ``outdoor``.
Statistical checks are on seeded draws at stated tolerances.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

import uar_pin
from uar_pin.cli import main
from uar_pin.jobs.mission import evaluate_mission, mission_scenario
from uar_pin.robot.robotfile import DRAG_AREA, ROTOR_RADIUS, RobotFileError, parse_robot_file
from uar_pin.scenario.conditions import (IDEAL, PROFILES, SensorGroup, conditions_constants, load_conditions,
                                         realise)
from uar_pin.scenario.run import run_scenario
from uar_pin.scenario.spec import DEFAULT_CONFIG, parse_scenario, with_conditions
from uar_pin.sim.turbulence import INTENSITIES, dryden_scales

PROFILE_DIR = Path(uar_pin.__file__).parent / "scenario" / "profiles"
NC, NR = 7, 4           # channels and rotors of the series drawn alone: realise is sized by its arguments


def test_shipped_profiles_load_and_only_ideal_is_ideal():
    got = {p: load_conditions(p, dt=0.001) for p in PROFILES}
    assert got["ideal"].ideal and IDEAL.ideal
    assert not got["lab"].ideal and not got["outdoor"].ideal
    assert got["outdoor"].turbulence == "light" and got["lab"].turbulence == "none"


@pytest.mark.parametrize("name", PROFILES)
def test_every_number_of_a_profile_says_its_unit_or_source(name):
    for line in (PROFILE_DIR / f"{name}.toml").read_text().splitlines():
        if "=" in line and not line.lstrip().startswith("#"):
            assert "#" in line, f"{name}.toml: {line!r} has no comment (unit, source)"


def test_a_scenario_overrides_keys_of_its_profile():
    text = DEFAULT_CONFIG + '\n[conditions]\nprofile = "lab"\n[conditions.sensing.position]\nlatency_s = 0.02\n'
    c = parse_scenario(text, "<test>").conditions
    lab = load_conditions("lab")
    assert c.sensing["position"].latency_s == 0.02
    assert c.sensing["position"].rate_hz == lab.sensing["position"].rate_hz
    assert dataclasses.replace(c, name=lab.name, source=lab.source,
                               sensing={**c.sensing, "position": lab.sensing["position"]}) == lab
    assert parse_scenario(DEFAULT_CONFIG, "<test>").conditions == IDEAL


def test_battery_fade_is_linear_in_time_and_the_spread_is_per_run():
    c = dataclasses.replace(IDEAL, thrust_spread=0.03, battery_fade=0.05)
    n, dt = 5000, 0.001
    s = realise(c, 7, n, dt, NC, NR)
    k = s["thrust_coefficient"]
    t = np.arange(n) * dt
    np.testing.assert_allclose(s["thrust_scale"], k[None, :] * (1 - 0.05 * t / (n * dt))[:, None], rtol=1e-15)
    assert not np.allclose(k, 1.0)
    draws = np.array([conditions_constants(c, seed, NR)["thrust_coefficient"] for seed in range(1500)])
    assert abs(draws.std() / 0.03 - 1) < 0.05 and abs(draws.mean() - 1) < 3 * 0.03 / math.sqrt(draws.size)
    assert np.array_equal(conditions_constants(c, 7, NR)["thrust_coefficient"], k)       # reproducible


def test_bias_walk_increments_and_white_noise_have_their_std():
    walk_only = {g: SensorGroup(None, 0.0, 0.0, 0.002) for g in ("position", "attitude", "joints")}
    white_only = {g: SensorGroup(None, 0.0, 0.001, 0.0) for g in ("position", "attitude", "joints")}
    n, dt = 200_000, 0.001
    walk = realise(dataclasses.replace(IDEAL, sensing=walk_only), 1, n, dt, NC, NR)["measurement_noise"]
    white = realise(dataclasses.replace(IDEAL, sensing=white_only), 1, n, dt, NC, NR)["measurement_noise"]
    assert np.all(walk[0] == 0.0)                                      # the bias starts at 0
    np.testing.assert_allclose(np.diff(walk, axis=0).std(axis=0), 0.002 * math.sqrt(dt), rtol=0.01)
    np.testing.assert_allclose(white.std(axis=0), 0.001, rtol=0.01)


def test_the_mean_wind_blows_along_its_direction_at_the_log_profile_speed():
    c = load_conditions("outdoor")
    w = realise(c, 3, 20_000, 0.001, NC, NR)["wind_velocity"]
    sc = dryden_scales(INTENSITIES["light"], c.height)
    a = math.radians(c.wind_direction_deg)
    along = w[:, 0] * math.cos(a) + w[:, 1] * math.sin(a)
    assert sc.airspeed == pytest.approx(INTENSITIES["light"] * math.log(10 / 0.15) / math.log(20 / 0.15), rel=1e-12)
    assert abs(along.mean() - sc.airspeed) < 4 * sc.sigma[0]            # 20 s: a few gust correlation times
    assert w[:, 2].std() > 0.1 * sc.sigma[2]


def test_robot_file_gives_rotor_radius_and_drag_area():
    text = (Path(__file__).resolve().parents[2] / "urdf" / "quad_arm1.toml").read_text()
    spec = parse_robot_file(text, "q.toml")
    assert (spec.rotor_radius, spec.drag_area) == (ROTOR_RADIUS, DRAG_AREA)
    rotors = text[text.index("[rotors]"):].split("\n", 1)[0] + "\n"      # the section line, with its comment
    spec = parse_robot_file(text.replace(rotors, rotors + "radius = 0.1\n").replace(
        "[robot]\n", "[robot]\ndrag_area = 0.02\n"), "q.toml")
    assert (spec.rotor_radius, spec.drag_area) == (0.1, 0.02)
    with pytest.raises(RobotFileError, match="rotors.radius = 0"):
        parse_robot_file(text.replace(rotors, rotors + "radius = 0.0\n"), "q.toml")
    with pytest.raises(RobotFileError, match="robot.drag_area = -1"):
        parse_robot_file(text.replace("[robot]\n", "[robot]\ndrag_area = -1.0\n"), "q.toml")


@pytest.fixture(scope="module")
def paper_mission():
    scn = mission_scenario(None, "ladrc")
    return scn, scn.robot()


def _fly(scn, robot):
    res, metrics = run_scenario(scn, robot)
    ev = evaluate_mission(res, scn, robot)
    ev.pop("ee_path")
    return res, metrics, ev


def test_ideal_changes_nothing_bit_for_bit(paper_mission):
    scn, robot = paper_mission
    res, metrics, ev = _fly(scn, robot)
    res_i, metrics_i, ev_i = _fly(with_conditions(scn, "ideal"), robot)
    assert res_i.loop is res.loop                                      # the same compiled loop
    assert np.array_equal(res.x, res_i.x) and np.array_equal(res.W, res_i.W)
    assert json.dumps(ev, default=float) == json.dumps(ev_i, default=float)
    assert json.dumps(metrics, default=float) == json.dumps(metrics_i, default=float)


@pytest.mark.parametrize("profile", ["lab", "outdoor"])
def test_the_paper_mission_under_a_profile(paper_mission, profile):
    scn, robot = paper_mission
    res, _, ev = _fly(scn, robot)
    res_c, metrics_c, ev_c = _fly(with_conditions(scn, profile), robot)
    assert metrics_c["conditions"] == profile and "bottle_offset_m" in ev_c["criteria"]["grasp"]
    assert res_c.loop.sensing is not None and res_c.measured.shape == (len(res_c.t), len(robot.channels))
    rmse = {c: ev_c["tracking"][c]["rmse"] for c in ("x", "y", "z")}
    assert all(np.isfinite(list(rmse.values())))
    assert rmse != {c: ev["tracking"][c]["rmse"] for c in ("x", "y", "z")}     # the conditions act
    print(f"\nmission (ladrc) under {profile}: success {ev_c['success']} (failed: {ev_c['failed']}); x/y/z RMSE "
          + ", ".join(f"{1000 * v:.1f}" for v in rmse.values()) + " mm")


def test_montecarlo_samples_the_conditions_per_trial(tmp_path):
    from uar_pin.jobs.montecarlo import run_campaign

    run_campaign(2, tmp_path / "mc", kinds=("ladrc",), conditions="lab", progress=False, workers=1)
    rows = [json.loads(line) for line in (tmp_path / "mc" / "trials.jsonl").read_text().splitlines()]
    assert [r["conditions"] for r in rows] == ["lab", "lab"]
    assert rows[0]["rmse"] != rows[1]["rmse"]
    drawn = [r["draws"]["conditions"] for r in rows]
    assert drawn[0] != drawn[1] and len(drawn[0]["rotor_thrust_coefficient"]) == uar_pin.load_robot().rotors.count
    assert json.loads((tmp_path / "mc" / "campaign.json").read_text())["conditions"] == "lab"


def test_simulate_with_conditions_on_the_command_line(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text(DEFAULT_CONFIG.replace("duration = 10.0", "duration = 1.0"))
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o"), "--conditions", "lab"]) == 0
    assert json.loads((tmp_path / "o" / "metrics.json").read_text())["conditions"] == "lab"
    assert (tmp_path / "o" / "conditions.png").stat().st_size > 10_000       # true against read, wind, rotors


def test_bench_reports_the_cost_of_the_conditions_side_by_side(paper_mission):
    from uar_pin.jobs.bench import conditions_step_cost

    lines = []
    out = conditions_step_cost(paper_mission[1], steps=200, repeats=1, progress=lines.append)
    assert set(out["conditions_step_us"]) == {"ideal", "outdoor"} and out["conditions_step_cost_ratio"] > 0
    assert "outdoor" in lines[0] and "ideal" in lines[0]
