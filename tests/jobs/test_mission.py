"""The pick-and-place mission and the Monte-Carlo campaign."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import uar_pin
from uar_pin.cli import main
from uar_pin.jobs.mission import CRITERIA, MISSION_CONFIG, end_effector_positions, evaluate_mission, mission_scenario
from uar_pin.jobs.montecarlo import McError, run_campaign, trial_scenario, load_mc_config, wilson
from uar_pin.scenario.spec import parse_scenario
from uar_pin.scenario.run import run_scenario
from uar_pin.scenario.trajectory import table4_joint_references

ERRORS: dict[str, float] = {}


@pytest.fixture(scope="module")
def robot():
    return uar_pin.load_robot()


@pytest.fixture(scope="module", params=["ladrc", "pid", "geometric"])
def flown(request, robot):
    scn = mission_scenario(None, request.param)
    result, _ = run_scenario(scn, robot)
    return scn, result, evaluate_mission(result, scn, robot)


def test_mission_config_is_a_scenario():
    scn = parse_scenario(MISSION_CONFIG, "mission")
    assert scn.duration == 50.0 and scn.payload_mass == 0.3 and scn.mission is not None
    assert [j.time for j in scn.joints] == [5.0, 13.0, 21.0, 27.0, 50.0]                # Table 4
    t = np.array([5.0, 13.0, 21.0, 27.0, 50.0])
    from uar_pin.scenario.inputs import reference_signals
    ref, _, _ = reference_signals(scn, t)
    np.testing.assert_allclose(ref[:, 6:8], table4_joint_references(t), atol=1e-12)


def test_the_bottle_is_where_the_arm_reaches(robot):
    """The default bottle is the end effector's position at the pick point with the arm at the grasp pose."""
    q = np.array([[2.0, 0.0, 1.0, 0, 0, 0, np.radians(-60), 0.0]])
    np.testing.assert_allclose(end_effector_positions(robot, q)[0],
                               mission_scenario().mission["bottle"], atol=1e-4)


def test_mission_succeeds(flown):
    scn, result, ev = flown
    kind = scn.kind
    assert ev["success"], ev["failed"]
    for c in ("x", "y", "z"):
        ERRORS[f"mission {kind}: {c} RMSE (m)"] = ev["tracking"][c]["rmse"]
        assert ev["tracking"][c]["max_error"] < 0.10
    ERRORS[f"mission {kind}: grasp distance (m)"] = ev["criteria"]["grasp"]["distance_m"]


def test_criteria_without_the_path_are_the_same_numbers(flown, robot):
    """``path=False`` (Monte-Carlo trials) places the end effector at the grasp and release alone: same criteria,
    bit for bit, as from the whole path."""
    scn, result, ev = flown
    light = evaluate_mission(result, scn, robot, path=False)
    assert "ee_path" not in light and ev["ee_path"].shape == (len(result.t), 3)
    assert light == {k: v for k, v in ev.items() if k != "ee_path"}


def test_failed_criteria_are_named(robot):
    """Move the bottle out of reach and put the drop area elsewhere: exactly those criteria fail."""
    text = MISSION_CONFIG.replace("bottle = [2.1325, 0.0, 0.8235]", "bottle = [2.1325, 0.5, 0.8235]")
    text = text.replace("drop_center = [2.0, 2.0]", "drop_center = [-3.0, 2.0]")
    scn = parse_scenario(text, "moved")
    result, _ = run_scenario(scn, robot)
    ev = evaluate_mission(result, scn, robot)
    assert not ev["success"] and ev["failed"] == ["grasp", "release"]
    assert ev["criteria"]["grasp"]["distance_m"] == pytest.approx(0.5, abs=0.02)


def test_uar_mission_writes_the_report(tmp_path, capsys):
    """The default replay is replay.html (no GIF); report.md and report.html hold the metrics.json numbers."""
    from conftest import assert_self_contained, metric_numbers

    out = tmp_path / "m"
    assert main(["mission", "--out", str(out)]) == 0
    metrics = json.loads((out / "ladrc" / "metrics.json").read_text())
    assert metrics["mission"]["success"] and set(metrics["mission"]["criteria"]) == set(CRITERIA)
    for name in ("position.png", "attitude.png", "velocity.png", "angular_velocity.png", "joints.png",
                 "path3d.png", "replay.html", "trajectory.npz", "arm.png", "actuators.png", "observer.png"):
        assert (out / "ladrc" / name).stat().st_size > 5_000, name
    assert not (out / "ladrc" / "replay.gif").exists()
    report = (out / "report.md").read_text()
    assert "| x rmse (m) |" in report and "| success | yes |" in report and "(ladrc/replay.html)" in report
    page = (out / "report.html").read_text()
    assert_self_contained(page)
    assert 'class="pass">yes<' in page and "uarReplay" in page
    mission = metrics["mission"]
    numbers = metric_numbers(mission["tracking"], ("rmse", "max_error", "itae"))
    numbers += [mission["criteria"]["grasp"]["distance_m"], mission["criteria"]["release"]["distance_m"],
                mission["criteria"]["attitude"]["max_tilt_deg"]]
    from uar_pin.scenario.report import fmt
    missing = [x for x in numbers if fmt(x) not in page]
    assert not missing, f"numbers of metrics.json not in report.html: {missing}"
    printed = capsys.readouterr().out
    assert "report:" in printed and re.search(r"replay: .*replay.html \(\d+\.\d MB, 1251 frames at 25 fps", printed)


def test_replay_option_and_the_deprecated_no_gif(monkeypatch, capsys):
    """`--replay` reaches the mission as given (html by default); `--no-gif` still works, with a warning, and means
    "no GIF": html stays html, both becomes html, gif becomes none."""
    import uar_pin.jobs.mission as mission

    seen = []
    monkeypatch.setattr(mission, "run_mission", lambda *a, **k: seen.append(k["replay"]) or {})
    for argv in ([], ["--replay", "gif"], ["--replay", "none"], ["--no-gif"], ["--replay", "both", "--no-gif"],
                 ["--replay", "gif", "--no-gif"]):
        assert main(["mission", *argv]) == 0
    assert seen == ["html", "gif", "none", "html", "html", "none"]
    assert capsys.readouterr().err.count("--no-gif is deprecated") == 3
    with pytest.raises(SystemExit):
        main(["mission", "--replay", "mp4"])
    assert "invalid choice: 'mp4'" in capsys.readouterr().err


def test_mission_without_mission_section_is_an_error(tmp_path, capsys):
    bad = tmp_path / "plain.toml"
    bad.write_text("[sim]\nduration = 1.0\n")
    assert main(["mission", "--config", str(bad), "--out", str(tmp_path / "o")]) == 1
    assert re.search(r"no \[mission\] section", capsys.readouterr().err)


def test_trials_are_reproducible_and_independent():
    cfg = load_mc_config()
    base = mission_scenario()
    a, da = trial_scenario(base, cfg, 7)
    b, db = trial_scenario(base, cfg, 7)
    c, _ = trial_scenario(base, cfg, 8)
    assert da == db and a == b and a != c
    assert cfg["mass_scale"][0] <= da["mass_scale"] <= cfg["mass_scale"][1]
    assert len(da["gusts"]) == cfg["gusts"]


def test_wilson_interval():
    lo, hi = wilson(5, 16)
    assert lo == pytest.approx(0.1417, abs=1e-3) and hi == pytest.approx(0.5560, abs=1e-3)
    assert wilson(0, 0) == (0.0, 1.0)


def test_campaign_resumes_where_it_stopped(tmp_path):
    out = tmp_path / "mc"
    first = run_campaign(3, out, kinds=("ladrc",), progress=False)
    assert first["ladrc"]["trials"] == 3
    with pytest.raises(McError, match="exists: expected --resume"):
        run_campaign(5, out, kinds=("ladrc",), progress=False)
    lines_before = (out / "trials.jsonl").read_text().splitlines()
    resumed = run_campaign(5, out, kinds=("ladrc",), resume=True, progress=False)
    lines = (out / "trials.jsonl").read_text().splitlines()
    assert lines[:3] == lines_before and len(lines) == 5                       # kept, then appended
    assert resumed["ladrc"]["trials"] == 5
    fresh = run_campaign(5, tmp_path / "fresh", kinds=("ladrc",), progress=False)
    assert fresh["ladrc"]["rmse_median"] == resumed["ladrc"]["rmse_median"]    # same trials, same numbers
    assert (out / "distributions.png").stat().st_size > 10_000


def test_a_swallowed_ctrl_c_stops_the_campaign_after_its_batch(tmp_path, monkeypatch):
    """A Ctrl-C recorded but whose KeyboardInterrupt a library swallowed (uar_pin.core.interrupt) stops the campaign
    once the batch in flight is written; --resume then flies only the rest."""
    import uar_pin.jobs.montecarlo as mc
    from uar_pin.core import interrupt

    real = mc.run_trials

    def swallowed(kind, idx, cfg):
        rows = real(kind, idx, cfg)
        interrupt.request()
        return rows

    (tmp_path / "mc.toml").write_text("[montecarlo]\nbatch = 1\n")
    monkeypatch.setattr(mc, "run_trials", swallowed)
    try:
        with pytest.raises(KeyboardInterrupt):
            run_campaign(3, tmp_path / "mc", kinds=("ladrc",), config=tmp_path / "mc.toml", progress=False)
    finally:
        interrupt.clear()
    assert len((tmp_path / "mc" / "trials.jsonl").read_text().splitlines()) == 1
    monkeypatch.setattr(mc, "run_trials", real)
    resumed = run_campaign(3, tmp_path / "mc", kinds=("ladrc",), config=tmp_path / "mc.toml", resume=True,
                           progress=False)
    assert resumed["ladrc"]["trials"] == 3


def test_campaign_on_a_dask_cluster(tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        summary = run_campaign(2, tmp_path / "dask", kinds=("pid",), scheduler=cluster.scheduler_address,
                               progress=False)
    local = run_campaign(2, tmp_path / "local", kinds=("pid",), progress=False)
    assert summary["pid"]["trials"] == 2
    assert summary["pid"]["rmse_median"] == local["pid"]["rmse_median"]


def test_bad_montecarlo_config(tmp_path):
    bad = tmp_path / "mc.toml"
    bad.write_text("[montecarlo]\nmass_scale = [1.2, 0.8]\n")
    with pytest.raises(McError, match=r"montecarlo.mass_scale = \[1.2, 0.8\]: expected \[low, high\]"):
        load_mc_config(bad)
    bad.write_text("[montecarlo]\ntrails = 3\n")
    with pytest.raises(McError, match="unknown key"):
        load_mc_config(bad)


def test_campaign_worker_count_goes_with_the_call(tmp_path):
    """``workers`` is an option of the call: the compiled loop the process shares keeps its own count."""
    from uar_pin.scenario.run import closed_loop

    loop = closed_loop(uar_pin.load_robot(), "ladrc", mission_scenario(None, "ladrc").dt)   # what the trials use
    before = loop.engine.workers
    one = run_campaign(2, tmp_path / "w1", kinds=("ladrc",), workers=1, progress=False)
    assert loop.engine.workers == before
    more = run_campaign(2, tmp_path / "w2", kinds=("ladrc",), workers=before + 1, progress=False)
    assert loop.engine.workers == before
    assert one["ladrc"]["rmse_median"] == more["ladrc"]["rmse_median"]        # threads change nothing but speed
    assert (one["config"]["workers"], more["config"]["workers"]) == (1, before + 1)


# the mission for any robot -----------------------------------------------------------------------------------------

from conftest import REPO  # noqa: E402

EXAMPLES = ("quad_arm1", "hex_tilt_arm2", "cad_arm", "x8_arm3")
# every example robot flies the mission with its default LADRC gains (uar_pin.control.gains: bandwidths from its
# authority and motor lag, b0 spanning the empty and the loaded robot); a robot that cannot goes in this dict
KNOWN_LADRC_FAILURES: dict[str, str] = {}
WALL: dict[str, float] = {}


def test_default_arm_poses_are_within_the_limits():
    """The rule for an arm without [arm.mission] (uar_pin.robot.armposes), on every example arm."""
    from uar_pin.robot.armposes import MAX_ARM_MOVE, default_arm_poses

    for name in EXAMPLES:
        robot = uar_pin.load_robot(robot_file=REPO / "urdf" / f"{name}.toml")
        poses = default_arm_poses(robot.joints)
        rest, grasp = np.asarray(poses.rest), np.asarray(poses.grasp)
        lo, hi = robot.joints.lower, robot.joints.upper
        assert np.all((lo < rest) & (rest < hi) & (lo < grasp) & (grasp < hi)), name
        moved = np.abs(grasp - rest)
        assert np.all(moved > np.radians(5.0)) and np.all(moved <= MAX_ARM_MOVE + 1e-12), name   # every joint moves


def test_the_bottle_is_where_any_robots_arm_reaches():
    """For another robot the bottle is the payload frame's position at the pick point with the arm at the grasp
    pose: the knots' pose at the grasp time, or [mission] grasp_joints_deg."""
    robot = uar_pin.load_robot(robot_file=REPO / "urdf" / "x8_arm3.toml")
    scn = mission_scenario(None, "ladrc", robot)
    assert scn.channels[6:] == ("turret", "shoulder", "elbow") and len(scn.joints) == 5
    grasp = np.radians(scn.mission["grasp_joints_deg"])
    np.testing.assert_allclose(scn.joints[1].angles, grasp, atol=1e-6)           # the knot at 13 s
    q = np.concatenate([[2.0, 0.0, 1.0, 0.0, 0.0, 0.0], grasp])[None, :]
    np.testing.assert_allclose(end_effector_positions(robot, q)[0], scn.mission["bottle"], atol=1e-4)
    # a mission file without a bottle, with its own grasp pose: the bottle follows that pose
    from uar_pin.jobs.mission import mission_config
    text = re.sub(r"bottle = .*\n", "", mission_config(robot))
    text = re.sub(r"grasp_joints_deg = .*\n", "grasp_joints_deg = [0.0, 0.0, 0.0]\n", text)
    scn = parse_scenario(text, "<no bottle>")
    from uar_pin.jobs.mission import bottle_position
    np.testing.assert_allclose(bottle_position(scn, robot), [2.0, 0.0, 1.0 - 0.79], atol=1e-9)  # ee 0.79 m below


def test_paper_mission_from_the_paper_robot_file():
    """urdf/uar.toml flies Table 4 with the bottle the paper's mission names (derived, to 1e-4 m)."""
    robot = uar_pin.load_robot(robot_file=REPO / "urdf" / "uar.toml")
    scn = mission_scenario(None, "ladrc", robot)
    assert [j.angles for j in scn.joints] == [j.angles for j in mission_scenario().joints]
    np.testing.assert_allclose(scn.mission["bottle"], mission_scenario().mission["bottle"], atol=1e-4)


def test_a_paper_mission_file_for_another_robot_names_the_joint(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(MISSION_CONFIG)
    from uar_pin.scenario.spec import ScenarioError
    with pytest.raises(ScenarioError, match=r"initial.*eps2|eps2.*expected"):
        mission_scenario(path, "ladrc", uar_pin.load_robot(robot_file=REPO / "urdf" / "quad_arm1.toml"))


def test_mission_on_every_example_robot(tmp_path, capsys):
    """`uar mission --robot urdf/NAME.toml --no-gif` for each example robot, with LADRC."""
    import time

    outcome = {}
    for name in EXAMPLES:
        t0 = time.perf_counter()
        code = main(["mission", "--robot", str(REPO / "urdf" / f"{name}.toml"), "--no-gif",
                     "--out", str(tmp_path / name)])
        WALL[name] = time.perf_counter() - t0
        summary = json.loads((tmp_path / name / "summary.json").read_text())["ladrc"]
        outcome[name] = summary["success"]
        assert code == (0 if summary["success"] else 3)
        assert (tmp_path / name / "report.md").exists() and (tmp_path / name / "ladrc" / "joints.png").exists()
        intro = (tmp_path / name / "report.md").read_text()       # the report names this robot, not the paper's
        assert f"mission with {name}.toml" in intro and "Section 5" not in intro
        assert (tmp_path / name / "ladrc" / "replay.html").exists() and (tmp_path / name / "report.html").exists()
    err = capsys.readouterr().err
    assert err.count("not found: the replay draws its inertia box") == 4      # cad_arm's four missing meshes
    expected = {name: name not in KNOWN_LADRC_FAILURES for name in EXAMPLES}
    assert outcome == expected, f"mission successes {outcome}, expected {expected}; wall times {WALL} s"


def test_geometric_mission_on_every_example_robot():
    """The geometric SE(3) kind with its default gains flies every example robot's mission (the API of
    `uar mission --robot urdf/NAME.toml --controller geometric`, without the figures)."""
    failed = {}
    for name in EXAMPLES:
        robot = uar_pin.load_robot(robot_file=REPO / "urdf" / f"{name}.toml")
        scn = mission_scenario(None, "geometric", robot)
        result, _ = run_scenario(scn, robot)
        ev = evaluate_mission(result, scn, robot, path=False)
        for c in ("x", "y", "z"):
            ERRORS[f"mission geometric {name}: {c} RMSE (m)"] = ev["tracking"][c]["rmse"]
        if not ev["success"]:
            failed[name] = ev["failed"]
    assert not failed, failed


def test_campaign_for_a_robot(tmp_path):
    quad = REPO / "urdf" / "quad_arm1.toml"
    summary = run_campaign(2, tmp_path / "quad", kinds=("ladrc",), robot=quad, progress=False)
    assert summary["ladrc"]["trials"] == 2 and summary["config"]["robot"] == str(quad.resolve())
    rows = [json.loads(x) for x in (tmp_path / "quad" / "trials.jsonl").read_text().splitlines()]
    assert {r["trial"] for r in rows} == {0, 1}
    with pytest.raises(McError, match="expected a robot file"):
        run_campaign(1, tmp_path / "paper", kinds=("ladrc",), robot=uar_pin.load_robot(), progress=False)


def test_monte_carlo_scales_of_zero_and_an_unreachable_scheduler_are_one_line(tmp_path, monkeypatch):
    from uar_pin.jobs import montecarlo
    from uar_pin.jobs.montecarlo import McError, load_mc_config

    cfg = tmp_path / "mc.toml"
    cfg.write_text("[montecarlo]\nmass_scale = [0.0, 0.0]\n")
    with pytest.raises(McError, match=r"montecarlo.mass_scale = \[0.0, 0.0\]: expected \[low, high\]: two finite "
                                      r"numbers > 0"):
        load_mc_config(cfg)
    cfg.write_text("[montecarlo]\npayload_mass = [0.0, 0.0]\n")
    assert load_mc_config(cfg)["payload_mass"] == [0.0, 0.0]     # no bottle is a campaign one may run
    with pytest.raises(McError, match=r"^--scheduler = 'tcp://127.0.0.1:9': no Dask scheduler answered within 1 s"):
        montecarlo.run_campaign(1, tmp_path / "mc", kinds=("ladrc",), scheduler="tcp://127.0.0.1:9", progress=False,
                                scheduler_timeout=1.0)
    assert not (tmp_path / "mc").exists()                   # nothing written for a campaign that did not start


def test_resume_files_are_checked_and_another_config_is_refused(tmp_path):
    from uar_pin.jobs.montecarlo import McError, _read, run_campaign

    log = tmp_path / "trials.jsonl"
    good = json.dumps({"controller": "ladrc", "trial": 0, "success": True, "rmse": {"x": 0.1, "y": 0.1, "z": 0.1},
                       "max_error": {"x": 0.2, "y": 0.2, "z": 0.2}})
    log.write_text(good + "\n" + good[:25])                   # the last line cut by a kill: dropped, re-run
    assert len(_read(log)) == 1
    cases = [
        (b"\xff\xfe\x00binary", "not UTF-8 text"),
        ((good + "\n{oops\n" + good + "\n").encode(), "trials.jsonl:2: not a JSON object"),
        (b"[1, 2]\n", "trials.jsonl:1: '[1, 2]': expected a JSON object"),
        ((json.dumps({"controller": "ladrc", "trial": 0}) + "\n").encode(), "trials.jsonl:1: success = None"),
        ((good.replace('"trial": 0', '"trial": -1') + "\n").encode(), "expected a trial index >= 0"),
    ]
    for data, words in cases:
        log.write_bytes(data)
        with pytest.raises(McError) as err:
            _read(log)
        assert words in str(err.value) and "\n" not in str(err.value), str(err.value)

    out = tmp_path / "camp"
    run_campaign(1, out, kinds=("ladrc",), progress=False)
    cfg = tmp_path / "other.toml"
    cfg.write_text("[montecarlo]\nseed = 7\n")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(McError, match=r"montecarlo.seed = 0 in the campaign being resumed, 7 now"):
        run_campaign(2, out, kinds=("ladrc",), config=cfg, resume=True, progress=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before     # nothing rewritten


def test_resume_with_nothing_recorded_starts_the_campaign(tmp_path):
    """A campaign killed before its first trial is continued by --resume: nothing recorded, so it starts."""
    from uar_pin.jobs.montecarlo import run_campaign

    summary = run_campaign(1, tmp_path / "fresh", kinds=("ladrc",), resume=True, progress=False)
    assert summary["ladrc"]["trials"] == 1


def test_campaign_report_and_the_replay_of_a_trial(tmp_path, capsys):
    """report.md/.html of a campaign: the success rate and its Wilson interval, failures per criterion, median
    errors, the distributions; --replay-trial 1 flies trial 1 again from its seed -- the same flight as in its
    batch -- and embeds its replay."""
    from conftest import assert_self_contained

    out = tmp_path / "mc"
    assert main(["montecarlo", "--trials", "2", "--controller", "ladrc", "--out", str(out), "--replay-trial", "1"]) == 0
    summary = json.loads((out / "summary.json").read_text())["ladrc"]
    page, md = (out / "report.html").read_text(), (out / "report.md").read_text()
    assert_self_contained(page)
    assert (out / "replay_trial1_ladrc.html").stat().st_size > 500_000 and "uarReplay" in page
    assert "Trial 1 flown again from its seed: the same result as in trials.jsonl." in md
    assert f"replay of trial 1: {out / 'replay_trial1_ladrc.html'}" in capsys.readouterr().out
    lo, hi = summary["ci95"]
    assert f"{100 * lo:.1f}-{100 * hi:.1f} %" in page and f"{100 * summary['success_rate']:.1f} %" in page
    assert "31.2 %" in page and "distributions.png" in md and page.count("<img ") == 1
    from uar_pin.scenario.report import fmt
    assert all(fmt(summary["rmse_median"][c]) in page for c in ("x", "y", "z"))
    capsys.readouterr()
    assert main(["montecarlo", "--trials", "2", "--out", str(tmp_path / "bad"), "--replay-trial", "2"]) == 1
    err = capsys.readouterr().err
    assert err.strip() == ("uar: error: --replay-trial = 2: expected a trial index from 0 to 1 (--trials 2)")
    assert not (tmp_path / "bad").exists()


def test_mission_on_the_freeflyer_root_flies_the_euler_roots_trajectory(tmp_path):
    """`uar mission --root freeflyer`: the plant integrates the quaternion on SE(3) and every controller reads its
    Euler view; over the whole 50 s mission, grasp and release included, the Euler view stays on the Euler root's
    trajectory to 1e-9 (measured 3e-11-5e-11) for every kind, and the report and summary name the root."""
    from uar_pin.control.kinds import KIND_NAMES

    for root in ("euler", "freeflyer"):
        assert main(["mission", "--compare", "--replay", "none", "--root", root, "--out", str(tmp_path / root)]) == 0
    summary = json.loads((tmp_path / "freeflyer" / "summary.json").read_text())
    for kind in KIND_NAMES:
        euler = np.load(tmp_path / "euler" / kind / "trajectory.npz")
        free = np.load(tmp_path / "freeflyer" / kind / "trajectory.npz")
        assert free["q"].shape == euler["q"].shape
        np.testing.assert_allclose(free["q"], euler["q"], rtol=0, atol=1e-9, err_msg=kind)
        assert summary[kind]["success"] and summary[kind]["root"] == "freeflyer"
    assert "free-flyer root" in (tmp_path / "freeflyer" / "report.md").read_text()
    assert "the paper's Section 5 experiment" in (tmp_path / "euler" / "report.md").read_text()
    assert "free-flyer" not in (tmp_path / "euler" / "report.md").read_text()


def test_a_campaign_on_the_missions_freeflyer_root(tmp_path):
    """A mission file's ``[robot] root = "freeflyer"`` reaches every trial of a Monte-Carlo campaign (the worker
    loads the robot on that root): the trials' success and per-channel RMSE equal the Euler root's campaign on the
    same draws to 1e-8 relative (measured 2e-10)."""
    from uar_pin.jobs.mission import MISSION_CONFIG

    rows = {}
    for root in ("euler", "freeflyer"):
        mission = tmp_path / f"mission_{root}.toml"
        mission.write_text(f'[robot]\nroot = "{root}"\n\n' + MISSION_CONFIG)
        config = tmp_path / f"mc_{root}.toml"
        config.write_text(f'[montecarlo]\nmission = "{mission}"\n')
        run_campaign(4, tmp_path / root, kinds=("pid",), config=config, progress=False)
        rows[root] = [json.loads(line) for line in (tmp_path / root / "trials.jsonl").read_text().splitlines()]
    assert len(rows["euler"]) == len(rows["freeflyer"]) == 4
    for a, b in zip(sorted(rows["euler"], key=lambda r: r["trial"]), sorted(rows["freeflyer"], key=lambda r: r["trial"])):
        assert a["success"] and b["success"] and a["draws"] == b["draws"]
        for channel, rmse in a["tracking_rmse"].items():
            assert b["tracking_rmse"][channel] == pytest.approx(rmse, rel=1e-8), channel


def test_an_unknown_root_in_a_scenario_is_one_line():
    with pytest.raises(uar_pin.UarError, match=r"robot\.root = 'quaternion'.*freeflyer"):
        parse_scenario('[robot]\nroot = "quaternion"\n', "bad.toml")
