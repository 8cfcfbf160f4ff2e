"""Monte-Carlo trials without trajectories (uar_pin.scenario.summary) against the whole-trajectory evaluation.

``run_trials`` flies a batch through the closed loop extended by accumulators and evaluates the mission from
them; the reference flies the same trials (same draws and inputs) through the scalar compiled loop, keeps
every state and evaluates the mission with NumPy (``evaluate_mission`` on a ``ClosedLoopResult``). Every
verdict, failed criterion, failure (time, channel, reason, detail), saturation fraction, maximum and FK
distance is *equal*; the integrals (RMSE, ITAE, control effort) agree to ``RTOL`` relative (a running sum in C
against NumPy's pairwise sum: their order of summation only). Cases: the paper's robot with LADRC under the
"lab" conditions, with PID in ideal conditions including trials that saturate and diverge (heavy vehicles,
strong gusts), and an example robot (quad_arm1) with LADRC.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import REPO
from uar_pin.jobs.mission import evaluate_mission, mission_scenario
from uar_pin.jobs.montecarlo import SAME_TRIAL_RTOL, load_mc_config, run_trials, same_trial
from uar_pin.scenario.trials import campaign_robot as _campaign_robot, campaign_setup, trial_row as _trial_row, \
    trial_start as _trial_start     # the Monte-Carlo trial's own module (below tuning, which flies trials too)
from uar_pin.scenario.inputs import build_inputs, reference_signals
from uar_pin.scenario.run import closed_loop
from uar_pin.scenario.spec import check_gains, with_conditions

RTOL = 1e-9     # integrals: the order of summation only (measured ~1e-14)

QUAD = str(REPO / "urdf" / "quad_arm1.toml")


def _config(tmp_path, name: str, text: str = "", robot: str | None = None, conditions: str = "") -> dict:
    path = tmp_path / f"{name}.toml"
    path.write_text("[montecarlo]\n" + text)
    cfg = load_mc_config(path)
    cfg["robot"] = robot
    cfg["conditions"] = conditions
    return cfg


def _reference(kind: str, indices, cfg: dict):
    """The trials' rows and mission evaluations from whole trajectories (the scalar compiled loop, NumPy)."""
    robot, base, gains, loop = campaign_setup(kind, cfg)
    rows, evs = [], []
    for i in indices:
        scn, d, x0, W = _trial_start(base, cfg, i, loop, gains)
        X, bad = loop.engine.run_batch(x0[None], W[None], loop.parameters(gains)[None], lanes=False)
        from uar_pin.sim.closedloop import ClosedLoopResult
        from uar_pin.sim.rollout import make_result

        res = make_result(X[0], bad[0], 0.0, loop.dt, cls=ClosedLoopResult, W=W, loop=loop,
                          layout=loop.plant.layout, euler_view=loop.plant.euler_states)
        ev = evaluate_mission(res, scn, robot, path=False)
        rows.append(_trial_row(kind, i, scn, d, res, ev))
        evs.append(ev)
    return rows, evs


def _fast_evaluations(kind: str, indices, cfg: dict):
    """The mission evaluations of ``run_trials``' summaries (flown again the same way, kept)."""
    from uar_pin.scenario.summary import summary_loop

    robot, base, gains, loop = campaign_setup(kind, cfg)
    starts = [_trial_start(base, cfg, i, loop, gains) for i in indices]
    t = np.arange(base.n_steps + 1) * base.dt
    step = lambda s: int(np.searchsorted(t, s))  # noqa: E731
    sums = summary_loop(loop).run(np.array([s[2] for s in starts]), np.array([s[3] for s in starts]),
                                  np.tile(loop.parameters(gains), (len(indices), 1)),
                                  [step(s[0].grasp_time) for s in starts], [step(s[0].release_time) for s in starts],
                                  [s[0].failure_rule for s in starts])
    return [evaluate_mission(r, s[0], robot, path=False) for r, s in zip(sums, starts)]


def _assert_same(fast, ref, path="") -> None:
    """Equal structure and values; floats of the integrals within RTOL, every other number exactly."""
    if isinstance(ref, dict):
        assert set(fast) == set(ref), path
        for k in ref:
            _assert_same(fast[k], ref[k], f"{path}.{k}")
    elif isinstance(ref, (list, tuple)):
        assert len(fast) == len(ref), path
        for k, (a, b) in enumerate(zip(fast, ref)):
            _assert_same(a, b, f"{path}[{k}]")
    elif isinstance(ref, float) and any(w in path for w in ("rmse", "itae", "integral", "impulse")):
        assert math.isclose(fast, ref, rel_tol=RTOL, abs_tol=1e-300), (path, fast, ref)
    else:
        assert fast == ref and type(fast) is type(ref), (path, fast, ref)


CASES = {
    # name: (kind, robot file, conditions, [(config text, trials), ...]: batches of one compiled loop)
    "paper ladrc lab": ("ladrc", None, "lab", [("", [0, 1, 2])]),
    # heavy vehicles (trials 1, 3 saturate for most of a second, 2 flies) and 400 N gusts (0 diverges, 4 fails)
    "paper pid saturating and diverging": ("pid", None, "", [("mass_scale = [1.6, 1.9]\n", [1, 2, 3]),
                                                             ("gust_force = 400.0\ngusts = 3\n", [0, 4])]),
    "quad_arm1 ladrc": ("ladrc", QUAD, "", [("", [0, 1])]),
}


@pytest.mark.parametrize("name", list(CASES))
def test_trials_from_summaries_equal_the_whole_trajectory(name, tmp_path):
    kind, robot, conditions, batches = CASES[name]
    reasons, diverged = [], []
    for b, (text, trials) in enumerate(batches):
        cfg = _config(tmp_path, f"batch{b}", text, robot, conditions)
        rows = run_trials(kind, trials, cfg)
        ref_rows, ref_evs = _reference(kind, trials, cfg)
        for fast, ref in zip(rows, ref_rows):
            _assert_same(fast, ref)
            assert same_trial(fast, ref) and SAME_TRIAL_RTOL == RTOL
        for fast, ref in zip(_fast_evaluations(kind, trials, cfg), ref_evs):
            _assert_same(fast, ref)
        reasons += [(ev["criteria"]["in_control"]["failure"] or {}).get("reason") for ev in ref_evs]
        diverged += [r["diverged_at"] is not None for r in ref_rows]
    if "diverging" in name:         # the case reaches what it is for: saturated, diverged and flown trials
        assert reasons == ["saturation", None, "saturation", "tracking", "tracking"] and diverged[3], (reasons,
                                                                                                      diverged)


def test_inputs_into_a_kept_buffer_are_bitwise_the_inputs(tmp_path):
    """build_inputs into a reused buffer (and with flight conditions) is bitwise a fresh build, whose noise is
    rng.normal's sequence, references reference_signals' and gusts added over their windows."""
    cfg = load_mc_config()
    cfg["conditions"] = "lab"
    robot = _campaign_robot(cfg)
    base = with_conditions(mission_scenario(None, "ladrc"), "lab")
    loop = closed_loop(robot, "ladrc", base.dt, base.conditions, base.observer_lag)
    gains = check_gains(base, robot)
    buf = np.full((base.n_steps, loop.nw), np.nan)
    for i, shared in ((3, False), (5, False), (6, True)):       # 6: the shared inputs left in buf by 5
        scn, _, _, fresh = _trial_start(base, cfg, i, loop, gains)
        _, W = build_inputs(scn, loop, out=buf, shared_in_out=shared)
        assert W is buf and np.array_equal(W, fresh) and not np.signbit(W[W == 0.0]).any()
    ideal = with_conditions(mission_scenario(None, "ladrc"), "ideal")
    loop = closed_loop(robot, "ladrc", ideal.dt)
    cfg["conditions"] = ""
    scn, _, _, W = _trial_start(ideal, cfg, 4, loop, gains)
    t, wi, n = np.arange(scn.n_steps) * scn.dt, loop.w_index, scn.n_steps
    rng = np.random.default_rng(scn.seed)
    noise = loop.noise_index
    wrench = rng.normal(0.0, math.sqrt(scn.input_variance), (n, noise["wrench"].stop - noise["wrench"].start))
    arm = rng.normal(0.0, math.sqrt(scn.arm_input_variance), (n, noise["arm_torque"].stop - noise["arm_torque"].start))
    meas = rng.normal(0.0, scn.measurement_std, (n, len(loop.channels)))
    assert np.array_equal(W[:, wi["input_noise"]], np.hstack([wrench, arm]))
    assert np.array_equal(W[:, wi["measurement_noise"]], meas)
    ref, rate, accel = reference_signals(scn, t)
    assert np.array_equal(W[:, wi["reference"]], ref) and np.array_equal(W[:, wi["reference_accel"]], accel)
    wind = np.tile(np.asarray(scn.wind, dtype=float), (n, 1))
    for g in scn.gusts:
        wind[(t >= g.time) & (t < g.time + g.duration)] += g.force
    assert len(scn.gusts) == 2 and np.array_equal(W[:, wi["wind"]], wind)
    assert np.all(W[:, wi["mass_scale"]] == scn.mass_scale) and np.all(W[:, wi["horizontal"]] == 1.0)


def test_batches_reuse_their_buffers(tmp_path):
    """A batch no larger than the last reuses its inputs, states, parameters and trace (no big allocation)."""
    from uar_pin.scenario.summary import summary_loop

    cfg = load_mc_config()
    cfg["conditions"] = ""
    run_trials("ladrc", [0, 1], cfg)
    base = mission_scenario(None, "ladrc")
    acc = summary_loop(closed_loop(_campaign_robot(cfg), "ladrc", base.dt)).acc
    ids = [id(a) for a in (acc._inputs, acc._trace, acc._X0, acc._final, acc._bad, acc._P)]
    again = run_trials("ladrc", [1], cfg)
    assert [id(a) for a in (acc._inputs, acc._trace, acc._X0, acc._final, acc._bad, acc._P)] == ids
    assert again[0]["rmse"] == run_trials("ladrc", [0, 1], cfg)[1]["rmse"]     # a trial whatever its batch
