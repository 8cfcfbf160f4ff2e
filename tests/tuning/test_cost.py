"""The tuning cost (uar_pin.tuning.cost): its settling time and overshoot are the scenario metrics', and its
compiled loops are cached by what they depend on, never by the robot object's identity."""

from __future__ import annotations

import builtins

import numpy as np
import pytest

import uar_pin
from uar_pin.control import LadrcGains
from uar_pin.scenario import run as scenario_run
from uar_pin.scenario.metrics import scenario_metrics
from uar_pin.sim.closedloop import ClosedLoopResult
from uar_pin.sim.rollout import make_result
from uar_pin.tuning.config import parse_config
from uar_pin.tuning.cost import tuning_problem

# Two roll steps: each step's window is the same for the cost (until the next step of any channel) and for the
# scenario metrics (until the channel's next step), so the two must give the same numbers on the same rollouts.
ROLL_TWICE = """\
[attitude]
duration = 2.0

[[attitude.steps]]
channel = "roll"
time = 0.1
value = 0.2

[[attitude.steps]]
channel = "roll"
time = 1.0
value = -0.1
"""
ATOL_TS = 1e-12   # s: the same samples of the same rollouts, so the same numbers up to rounding
ATOL_OS = 1e-9    # % of the step size

ERRORS: dict[str, float] = {}   # measured numbers, printed at the end of the run


def test_cost_settling_time_and_overshoot_are_the_scenario_metrics():
    p = tuning_problem("attitude", "ladrc", parse_config(ROLL_TWICE, "<roll twice>"))
    d = p.defaults.channels["roll"]
    rng = np.random.default_rng(20261213)
    gain_sets = [p.defaults, p.defaults.with_channels(roll=LadrcGains(wo=1.0, wc=0.5, b0=d.b0))]   # 2nd: unsettled
    gain_sets += [p.space.gains(u) for u in rng.uniform(0.2, 0.8, size=(2, p.space.dim))]
    states, bad = p.simulate_states(gain_sets)
    assert np.all(bad == -1)
    costs = p.cost_of_batch(states, bad)
    settled_seen, ts_err, os_err = set(), 0.0, 0.0
    for i, c in enumerate(costs):
        res = make_result(states[i], int(bad[i]), 0.0, p.dt, cls=ClosedLoopResult, W=p.W, loop=p.loop)
        metric_steps = scenario_metrics(res, p.steps)["channels"]["roll"]["steps"]
        assert len(metric_steps) == len(c["steps"]) == 2
        ends = [1.0, np.inf]
        for m, term, end in zip(metric_steps, c["steps"], ends):
            assert term["settled"] == m["settled"]
            settled_seen.add(m["settled"])
            os_err = max(os_err, abs(term["overshoot"] - m["overshoot"]))
            assert term["overshoot"] == pytest.approx(m["overshoot"], rel=0, abs=ATOL_OS)
            if m["settled"]:
                ts_err = max(ts_err, abs(term["settling_time"] - m["settling_time"]))
                assert term["settling_time"] == pytest.approx(m["settling_time"], rel=0, abs=ATOL_TS)
            else:        # the cost's own rule: an unsettled step's t_s is its window's length
                assert m["settling_time"] is None
                window = np.count_nonzero((res.t >= m["time"]) & (res.t < end))
                assert term["settling_time"] == pytest.approx(window * p.dt, rel=0, abs=ATOL_TS)
    assert settled_seen == {True, False}
    assert costs[1]["steps"][0]["settled"] is False
    ERRORS["cost vs metrics: settling time (s)"] = ts_err
    ERRORS["cost vs metrics: overshoot (%)"] = os_err


def test_equal_robots_share_one_compiled_loop():
    a, b = uar_pin.load_robot(), uar_pin.load_robot()
    assert a is not b
    pa, pb = tuning_problem("attitude", "ladrc", robot=a), tuning_problem("attitude", "ladrc", robot=b)
    assert pa.loop is pb.loop
    assert pa.loop is scenario_run.closed_loop(a, "ladrc", pa.dt)       # the one cache of compiled loops


def test_robots_with_equal_ids_do_not_share_a_loop(monkeypatch):
    """Ids are reused once an object is freed: with every id equal, two different robots still get two loops."""
    built = []

    class Recorder:                  # stands in for the compiled loop: records what it was built for
        def __init__(self, robot, kind, options, cascade_options=None):
            built.append((robot.payload_mass, kind, options.dt))

    a = uar_pin.load_robot()
    b = uar_pin.load_robot(payload_mass=0.3)
    monkeypatch.setattr(scenario_run, "ClosedLoop", Recorder)
    monkeypatch.setattr(scenario_run, "_LOOPS", {})
    monkeypatch.setattr(builtins, "id", lambda obj: 1)
    la, lb = scenario_run.closed_loop(a, "ladrc", 1e-3), scenario_run.closed_loop(b, "ladrc", 1e-3)
    again = scenario_run.closed_loop(uar_pin.load_robot(payload_mass=0.3), "ladrc", 1e-3)
    monkeypatch.undo()
    assert la is not lb and again is lb
    assert built == [(0.0, "ladrc", 1e-3), (0.3, "ladrc", 1e-3)]
