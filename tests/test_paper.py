"""The paper's Section 4 results, reproduced on the compiled closed loop.

* Fig. 7: attitude step responses with input noise of variance 0.01 settle.
* Fig. 8's claim: under a roll torque disturbance -- nominal, with a 0.3 kg
  payload at the end effector, with the true inertia 0.7x and 1.4x the
  nominal -- LADRC at its default wo/wc has a smaller maximum error and ITAE
  than the bandwidth-matched PID.
* Hover holds within 2 cm while the arm follows Table 4.
* The size of the advantage depends on wo/wc (measured, not assumed).
"""

from __future__ import annotations

import numpy as np
import pytest

import uar_pin
from uar_pin.sim.closedloop import ClosedLoop
from uar_pin.control import default_gains
from uar_pin.scenario.metrics import scenario_metrics
from uar_pin.scenario.spec import Step
from uar_pin.scenario.trajectory import table4_joint_references

ERRORS: dict[str, float] = {}   # here: the measured ratios LADRC / PID, printed at the end of the run


@pytest.fixture(scope="module")
def robot():
    return uar_pin.load_robot()


@pytest.fixture(scope="module")
def loops(robot):
    return {kind: ClosedLoop(robot, kind) for kind in ("ladrc", "pid")}


def _roll_disturbance(loop, robot, gains, n=5000, payload=0.0, inertia_scale=1.0, noise_var=0.0, seed=0):
    t = np.arange(n) * loop.dt
    tau = np.zeros((n, 8))
    tau[(t >= 1.0) & (t < 2.0), 5] = 0.5                  # N m on roll for 1 s
    noise = np.zeros((n, 6))
    noise[:, 0:4] = np.random.default_rng(seed).normal(0, np.sqrt(noise_var), (n, 4))
    W = loop.inputs(n, reference=[0, 0, 1.0, 0, 0, 0, 0, 0], tau_D=tau, payload_mass=payload,
                    inertia_scale=inertia_scale, input_noise=noise, horizontal=0.0)
    res = loop.run(loop.initial_state(gains, payload_mass=payload), W, gains)
    assert not res.diverged, res.message()
    return scenario_metrics(res)["channels"]["roll"]


def test_fig7_attitude_steps_settle_under_input_noise(loops, robot):
    n = 8000
    t = np.arange(n) * 1e-3
    ref = np.tile([0, 0, 1.0, 0, 0, 0, 0, 0], (n, 1))
    ref[t >= 1.0, 5] = 0.2
    ref[t >= 4.0, 4] = -0.2
    steps = (Step("roll", 1.0, 0.2), Step("pitch", 4.0, -0.2))
    for kind, loop in loops.items():
        g = default_gains(robot, kind)
        noise = np.zeros((n, 6))
        noise[:, 0:4] = np.random.default_rng(7).normal(0, np.sqrt(0.01), (n, 4))   # variance 0.01
        res = loop.run(loop.initial_state(g), loop.inputs(n, reference=ref, input_noise=noise, horizontal=0.0), g)
        m = scenario_metrics(res, steps)["channels"]
        for c in ("roll", "pitch"):
            assert m[c]["settled"] and m[c]["settling_time"] < 3.0, (kind, c, m[c]["steps"])
            ERRORS[f"fig7 {kind} {c}: settling time (s)"] = m[c]["settling_time"]


@pytest.mark.parametrize("case", ["nominal", "payload 0.3 kg", "inertia x0.7", "inertia x1.4"])
def test_fig8_ladrc_beats_pid_under_roll_disturbance(loops, robot, case):
    kwargs = {"nominal": {}, "payload 0.3 kg": {"payload": 0.3}, "inertia x0.7": {"inertia_scale": 0.7},
              "inertia x1.4": {"inertia_scale": 1.4}}[case]
    ladrc = _roll_disturbance(loops["ladrc"], robot, default_gains(robot, "ladrc"), **kwargs)
    pid = _roll_disturbance(loops["pid"], robot, default_gains(robot, "pid"), **kwargs)
    ERRORS[f"fig8 {case}: max error LADRC/PID"] = ladrc["max_error"] / pid["max_error"]
    ERRORS[f"fig8 {case}: ITAE LADRC/PID"] = ladrc["itae"] / pid["itae"]
    assert ladrc["max_error"] < pid["max_error"]
    assert ladrc["itae"] < pid["itae"]


def test_advantage_grows_with_observer_bandwidth(loops, robot):
    """Peak-error ratio LADRC/PID against wo/wc: about equal at 5, about half at 10 (the issue's bare-plant figures)."""
    pid = _roll_disturbance(loops["pid"], robot, default_gains(robot, "pid"))
    ratios = {}
    for k in (3, 5, 10, 20):
        m = _roll_disturbance(loops["ladrc"], robot, default_gains(robot, "ladrc", wo_ratio=k))
        ratios[k] = m["max_error"] / pid["max_error"]
        ERRORS[f"wo/wc = {k}: peak roll error LADRC/PID"] = ratios[k]
    assert ratios[3] > ratios[5] > ratios[10] > ratios[20]
    assert 0.8 < ratios[5] < 1.6 and 0.4 < ratios[10] < 0.8


def test_hover_holds_while_the_arm_follows_table4(loops, robot):
    loop = loops["ladrc"]
    g = default_gains(robot, "ladrc")
    n = 30_000                                            # 0-30 s covers every move of Table 4
    t = np.arange(n) * loop.dt
    ref = np.tile([0, 0, 1.0, 0, 0, 0, 0, 0], (n, 1))
    ref[:, 6:8] = table4_joint_references(t)
    q0 = np.zeros(8)
    q0[2] = 1.0
    q0[6:8] = ref[0, 6:8]
    res = loop.run(loop.initial_state(g, q0), loop.inputs(n, reference=ref), g)
    assert not res.diverged
    deviation = np.abs(res.q[:, 0:3] - [0, 0, 1.0]).max()
    joint_error = np.abs(res.q[:-1, 6:8] - ref[:, 6:8]).max()
    ERRORS["table4 hover: largest position deviation (m)"] = deviation
    ERRORS["table4 hover: largest joint tracking error (rad)"] = joint_error
    assert deviation < 0.02
    assert joint_error < np.radians(3.0)
