"""The mission cost (uar_pin.tuning.mission_cost): the mean of per-trial scores of Monte-Carlo rows, common random
numbers, failures dominating, resume and the CLI path; and ``uar montecarlo --gains``.

Every flight is the 50 s mission under "lab" on the paper's robot, K = 2 trials (seed 1000), budgets of a few
evaluations: the whole file flies a few dozen missions.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from uar_pin.cli import main
from uar_pin.control.gains import load_gains
from uar_pin.control.kinds import KIND_NAMES, controller_kind
from uar_pin.jobs.montecarlo import run_campaign, run_trials
from uar_pin.robot.model import load_robot
from uar_pin.scenario.trials import fly_trials
from uar_pin.tuning.config import load_config, parse_config
from uar_pin.tuning.mission_cost import mission_problem, trial_score
from uar_pin.tuning.run import run_tuning

TINY = "[abc]\nfood_sources = 2\nlimit = 2\n[mission]\ntrials = 2\nbatch = 4\n"


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def problem(robot):
    return mission_problem("position", "ladrc", parse_config(TINY, "<tiny>", robot), robot)


@pytest.fixture(scope="module")
def default_rows(problem):
    """run_trials' rows of the tuning trials with the mission's own gains (what the default point flies)."""
    return run_trials("ladrc", problem.indices, problem.mc)


def test_cost_is_the_mean_of_the_trials_scores(problem, default_rows):
    """The default gains' cost equals the mean of trial_score over run_trials' rows of the same trials, exactly
    (the same flights; lanes are bitwise the scalar loop), and a score is what its docstring's formula gives."""
    assert len(default_rows) == 2 and all(r["success"] for r in default_rows)
    scores = [trial_score(r, 2, problem.timeline, problem.groups, problem.settings) for r in default_rows]
    got = problem.evaluate_gains(problem.defaults)
    assert got["scores"] == scores
    assert got["cost"] == float(np.mean(scores))
    u = problem.space.default_point        # the defaults through the cube (exp(log) may round in the last bit)
    assert problem.evaluate(u[None])[0] == problem.evaluate_gains(problem.space.gains(u))["cost"]
    r, s = default_rows[0], problem.settings           # the formula by hand, for a trial that flew
    pos = np.mean([r["tracking_rmse"][c] / s.position_scale for c in ("x", "y", "z")])
    att = np.mean([r["tracking_rmse"][c] / s.angle_scale for c in ("yaw", "pitch", "roll")])
    arm = np.mean([r["tracking_rmse"][c] / s.angle_scale for c in ("eps1", "eps2")])
    tau = (pos + s.attitude_weight * att + s.arm_weight * arm) / (1 + s.attitude_weight + s.arm_weight)
    np.testing.assert_allclose(scores[0], tau / (1 + tau), rtol=1e-12, atol=0)
    m = problem.base.mission                     # with the criteria's margins on (weight 2)
    margins = [r["grasp_distance_m"] / m["grasp_tolerance"], r["release_distance_m"] / m["drop_radius"],
               r["landing_height_error_m"] / m["landing_tolerance"], r["landing_speed_m_s"] / m["landing_speed"],
               r["max_tilt_deg"] / m["max_tilt_deg"]]
    tau2 = (pos + s.attitude_weight * att + s.arm_weight * arm + 2.0 * np.mean(np.square(margins))) / (
        3 + s.attitude_weight + s.arm_weight)
    with_margins = dataclasses.replace(s, margin_weight=2.0)
    np.testing.assert_allclose(trial_score(r, 2, problem.timeline, problem.groups, with_margins), tau2 / (1 + tau2),
                               rtol=1e-12, atol=0)


def test_common_random_numbers(problem):
    """The same gain set costs the same, bit for bit, in another batch and at another place in it; another gain set
    flies the very same trials (the same draws)."""
    rng = np.random.default_rng(7)
    a, b = rng.uniform(0.3, 0.7, (2, problem.space.dim))
    first = problem.evaluate(np.stack([a, b]))
    again = problem.evaluate(np.stack([b, problem.space.default_point, a]))
    assert first[0] == again[2] and first[1] == again[0]
    rows = problem.rows_of_gains([problem.space.gains(a), problem.space.gains(b)])
    assert [r["draws"] for r in rows[0]] == [r["draws"] for r in rows[1]]
    assert [r["trial"] for r in rows[0]] == problem.indices


def test_a_failed_criterion_costs_more_than_any_flight(problem):
    """A gain set that fails one criterion in one of its trials costs more than any gain set whose trials all fly,
    whatever their tracking errors (seeded random rows, RMSE up to 100 m; a trial that flies has a finite RMSE, one
    that diverged may not); the earlier it failed the more."""
    rng = np.random.default_rng(3)
    chans = [c for g in problem.groups.values() for c in g]
    K = len(problem.indices)

    def row(failed=(), lost=None, big=1.0):
        return {"tracking_rmse": {c: float(v) for c, v in zip(chans, rng.uniform(0, big, len(chans)))},
                "failed": list(failed), "lost_control_at": lost, "success": not failed,
                "rmse": {c: 0.0 for c in "xyz"}}

    def cost(rows):
        return float(np.mean([trial_score(r, K, problem.timeline, problem.groups, problem.settings) for r in rows]))

    flying = [cost([row(big=10.0 ** rng.uniform(-4, 2)) for _ in range(K)]) for _ in range(200)]
    failing = [cost([row(failed=[c], big=1e-6)] + [row(big=1e-6) for _ in range(K - 1)])
               for c in ("grasp", "release", "landed", "attitude", "in_control")]
    failing.append(cost([dict(row(failed=["in_control"], lost=50.0), tracking_rmse={c: float("nan") for c in chans})]
                        + [row(big=1e-6) for _ in range(K - 1)]))
    assert max(flying) < 1.0 <= min(failing)
    early = cost([row(failed=["in_control", "landed"], lost=3.0, big=1e-6)] + [row(big=1e-6)] * (K - 1))
    late = cost([row(failed=["in_control", "landed"], lost=40.0, big=1e-6)] + [row(big=1e-6)] * (K - 1))
    assert early > late > min(failing)


def test_resume_and_the_cli(tmp_path, robot):
    """`uar tune --cost mission` runs end to end; a run stopped after its first cycle and resumed ends where the
    uninterrupted CLI run ends (gains and cost bit for bit); gains.toml loads, and flying it in `uar montecarlo
    --gains` flies exactly those gains."""
    cfg = tmp_path / "t.toml"
    cfg.write_text(TINY)
    argv = ["tune", "--cost", "mission", "--loop", "position", "--budget", "10", "--config", str(cfg),
            "--conditions", "lab", "--trials", "1", "--trial-seed", "1000", "--no-progress"]
    assert main([*argv, "--out", str(tmp_path / "cli")]) == 0
    whole = json.loads((tmp_path / "cli" / "tuning.json").read_text())
    assert whole["cost"] == "mission" and whole["scenario"]["conditions"] == "lab"
    assert whole["best"]["cost"] <= whole["default"]["cost"]
    part = run_tuning("position", "ladrc", 10, 0, tmp_path / "api", config=cfg, progress=False, max_cycles=1,
                      cost="mission", conditions="lab", trials=1, trial_seed=1000, plots=False)
    assert not part.finished
    with pytest.raises(Exception, match="trial"):     # another trial seed is another run: refused
        run_tuning("position", "ladrc", 10, 0, tmp_path / "api", config=cfg, progress=False, resume=True,
                   cost="mission", conditions="lab", trials=1, trial_seed=1001, plots=False)
    done = run_tuning("position", "ladrc", 10, 0, tmp_path / "api", config=cfg, progress=False, resume=True,
                      cost="mission", conditions="lab", trials=1, trial_seed=1000, plots=False)
    assert done.finished and done.best_cost == whole["best"]["cost"]
    assert (tmp_path / "api" / "gains.toml").read_text() == (tmp_path / "cli" / "gains.toml").read_text()

    gains = load_gains(tmp_path / "cli" / "gains.toml", robot)
    mc = tmp_path / "mc.toml"
    mc.write_text("[montecarlo]\nseed = 5\n")
    summary = run_campaign(1, tmp_path / "camp", kinds=("ladrc",), config=mc, conditions="lab",
                           gains={"ladrc": str(tmp_path / "cli" / "gains.toml")}, progress=False)
    recorded = json.loads((tmp_path / "camp" / "trials.jsonl").read_text().splitlines()[0])
    cfg_mc = summary["config"]
    direct = fly_trials("ladrc", [0], dict(cfg_mc, gains=None), gains=[gains])[0]
    assert recorded["rmse"] == direct["rmse"] and recorded["tracking_rmse"] == direct["tracking_rmse"]
    default = fly_trials("ladrc", [0], dict(cfg_mc, gains=None))[0]
    assert default["tracking_rmse"] != direct["tracking_rmse"]      # the gains file was flown, not the defaults


def test_all_loops_space(robot):
    """`--loop all` tunes every loop's channels, each in its own loop's box."""
    cfg = load_config(None, robot)
    cfg = dataclasses.replace(cfg, loops={**cfg.loops, "arm": dataclasses.replace(
        cfg.loops["arm"], box={**cfg.loops["arm"].box, "ladrc": {"wc": (0.5, 2.0), "wo_ratio": (3.0, 20.0),
                                                                  "b0": (0.7, 1.5)}})})
    p = mission_problem("all", "ladrc", cfg, robot)
    assert p.space.channels == tuple(c for n in robot.loops for c in cfg.loops[n].channels)
    assert p.space.dim == 3 * len(robot.channels)
    i = p.space.names.index("eps1.wc")
    assert (p.space.factor_lo[i], p.space.factor_hi[i]) == (0.5, 2.0)
    j = p.space.names.index("x.wc")
    assert (p.space.factor_lo[j], p.space.factor_hi[j]) == cfg.loops["position"].box["ladrc"]["wc"]


@pytest.mark.parametrize("kind", KIND_NAMES)
def test_every_kind(kind, robot):
    """The mission cost takes every registered controller kind, its search space from the kind's own tuning keys
    (no branching on names): the default point is the mission's gains and its cost is finite."""
    p = mission_problem("position", kind, parse_config(TINY.replace("trials = 2", "trials = 1"), "<tiny>", robot),
                        robot)
    law = controller_kind(kind)
    assert p.space.names == [f"{c}.{k}" for c in robot.loops["position"] for k in law.tuning_keys]
    assert p.defaults.kind == kind
    assert np.isfinite(p.evaluate(p.space.default_point[None])[0])
