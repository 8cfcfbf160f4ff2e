"""Continuous yaw and roll for the controllers on the free-flyer root (uar_pin.sim.closedloop, "Continuous angles").

The free-flyer plant's Euler view wraps yaw and roll at +-pi; the closed loop hands the controllers continuous
angles (:func:`uar_pin.dynamics.integrate.unwrap_near` against the last measured ones). Without that, a heading
crossing 180 deg was a 2 pi step of the measurement: on the paper's robot a 170 -> 190 deg ramp turned the
vehicle 1010 deg (LADRC), 6642 deg (PID), 43 deg (geometric: its rate filter), with limits acting at 24 %, 57 %,
3 % of the attitude updates.

Tolerances (each test states its own; seeded with the ``rng`` fixture):

* the unwrap against ``numpy.unwrap`` on a random walk of 20,000 samples (steps up to 0.95 pi): 1e-12 rad
  relative to the walk's reach (rounding of ``2 pi k``); CasADi's and NumPy's forms of the one formula: equal;
* the crossing runs (every kind; the paper's robot and quad_arm1 on the free-flyer root, 6 s at 1 ms): the
  result's yaw is ``numpy.unwrap`` of the wrapped view to 1e-12 rad; yaw error below 0.5 deg on a 170 -> 190 deg
  ramp (measured <= 0.18 deg) and below 3 deg holding 180 deg under a yaw disturbance (measured <= 2.3 deg;
  the Euler root's: the same), no limit acting at any attitude update (measured: none);
* the two roots flying the same crossing: 1e-9 m / rad on q, 1e-8 on its rates (as
  ``tests/sim/test_freeflyer.py`` away from pi); through a roll upset past 180 deg (spinning at 8 rad/s,
  saturated): 1e-8 and 1e-7 (measured 8e-10, 5e-9; with the wrapped roll they parted by 7.7 rad);
* the Monte-Carlo summary of a crossing run against its whole trajectory: the verdict and maxima equal, the
  sums within 1e-9 relative.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import uar_pin
from uar_pin.control import default_gains
from uar_pin.control.gains import nominal_b0
from uar_pin.control.kinds import KIND_NAMES
from uar_pin.dynamics.integrate import unwrap_near
from uar_pin.scenario.metrics import channel_metrics, tracked_reference
from uar_pin.sim.closedloop import ClosedLoop

from conftest import REPO

ERRORS: dict[str, float] = {}
ROBOTS = {"paper": None, "quad_arm1": REPO / "urdf" / "quad_arm1.toml"}
N_STEPS = 6000                      # 6 s at the default 1 ms
RAMP_TOL_DEG = 0.5                  # yaw error on the 170 -> 190 deg ramp (measured <= 0.18 deg)
HOLD_TOL_DEG = 3.0                  # yaw error holding 180 deg under the disturbance (measured <= 2.3 deg)
DISTURBANCE = 2.0                   # rad/s^2: peak yaw acceleration of the disturbance torque (robot's b0)


def _robot(name, root="freeflyer"):
    path = ROBOTS[name]
    return uar_pin.load_robot(root=root) if path is None else uar_pin.load_robot(robot_file=path, root=root)


def _yaw_disturbance(loop, t):
    """A 0.5 Hz yaw torque over [1, 5] s of peak ``DISTURBANCE / b0_yaw`` (N m), as ``tau_D`` of ``loop``'s root:
    the body z torque on the free-flyer (nv coordinates), the generalized force on psi on the Euler root."""
    tau = np.zeros((len(t), loop.plant.layout.nv))
    column = 5 if loop.plant.layout.root == "freeflyer" else loop.plant.layout.q["psi"]
    amplitude = DISTURBANCE / nominal_b0(loop.plant.robot)["yaw"]
    tau[:, column] = np.where((t > 1.0) & (t < 5.0), amplitude * np.sin(np.pi * (t - 1.0)), 0.0)
    return tau


def crossing(loop, name, wind=(0.0, 0.0, 0.0), x_step=0.0):
    """``(q0, W, yaw reference (n,))`` of a scenario whose heading crosses 180 deg:

    * ``"ramp"``: a minimum-jerk yaw ramp 170 -> 190 deg over [1, 3] s (a continuous reference, its rate and
      acceleration fed forward), from rest at 170 deg;
    * ``"hold"``: a hold at 180 deg from rest there, a yaw disturbance (:func:`_yaw_disturbance`) swinging the
      heading to either side.
    """
    n = N_STEPS
    t = np.arange(n) * loop.dt
    hover = loop.plant.layout.euler.hover_pose()
    ref, rate, accel = np.tile(hover, (n, 1)), np.zeros((n, len(hover))), np.zeros((n, len(hover)))
    ref[t >= 1.5, 0] += x_step
    iyaw = loop.plant.layout.euler.q["psi"]
    tau = np.zeros((n, loop.plant.layout.nv))
    if name == "ramp":
        a, b, T = np.radians(170.0), np.radians(190.0), 2.0
        s = np.clip((t - 1.0) / T, 0.0, 1.0)
        ref[:, iyaw] = a + (b - a) * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)
        rate[:, iyaw] = (b - a) / T * (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4)
        accel[:, iyaw] = np.where((s > 0) & (s < 1), (b - a) / T ** 2 * (60 * s - 180 * s ** 2 + 120 * s ** 3), 0.0)
    else:
        ref[:, iyaw] = np.pi
        tau = _yaw_disturbance(loop, t)
    q0 = hover.copy()
    q0[iyaw] = ref[0, iyaw]
    W = loop.inputs(n, reference=ref, reference_rate=rate, reference_accel=accel, tau_D=tau, wind=list(wind))
    return q0, W, ref[:, iyaw]


@pytest.fixture(scope="module")
def loops():
    """Free-flyer closed loops by (robot, kind), built when first asked for (default plant options)."""
    return {}


def _loop(loops, name, kind, root="freeflyer"):
    if (name, kind, root) not in loops:
        loops[name, kind, root] = ClosedLoop(_robot(name, root), kind)
    return loops[name, kind, root]


def _fly(loop, scenario, **kw):
    gains = default_gains(loop.plant.robot, loop.kind)
    q0, W, yaw_ref = crossing(loop, scenario, **kw)
    return loop.run(loop.initial_state(gains, q0=q0), W, gains), q0, yaw_ref


def _wrapped_yaw(loop, res):
    """The plant's Euler view's yaw (n + 1,), wrapped to (-pi, pi]."""
    return loop.plant.euler_states(res.x[:, :loop.plant.layout.nx])[0][:, loop.plant.layout.euler.q["psi"]]


def test_unwrap_near_is_numpy_unwrap(rng):
    """Sample by sample against the previous result, the unwrap of a wrapped random walk is numpy.unwrap's and the
    walk itself to 1e-12 rad relative to its reach; CasADi's form gives the same doubles as NumPy's; an angle
    already within pi of ``near`` comes back bit for bit."""
    walk = np.cumsum(rng.uniform(-0.95 * np.pi, 0.95 * np.pi, 20_000)) + rng.uniform(-np.pi, np.pi)
    wrapped = np.arctan2(np.sin(walk), np.cos(walk))
    out = np.empty_like(wrapped)
    out[0] = unwrap_near(wrapped[0], walk[0], np.floor)
    for k in range(1, len(wrapped)):
        out[k] = unwrap_near(wrapped[k], out[k - 1], np.floor)
    reach = np.abs(walk).max()
    assert reach > 20 * np.pi and np.abs(np.diff(wrapped)).max() > np.pi            # it wrapped, many turns
    expected = np.unwrap(wrapped) + (out[0] - wrapped[0])
    err = max(np.abs(out - expected).max(), np.abs(out - walk).max()) / reach
    ERRORS["unwrap_near vs numpy.unwrap and the walk, 20,000 samples (relative to the reach)"] = err
    assert err < 1e-12, err
    a, near = ca.SX.sym("a"), ca.SX.sym("near")
    f = ca.Function("unwrap", [a, near], [unwrap_near(a, near)]).map(len(wrapped) - 1)
    symbolic = np.asarray(f(wrapped[1:], out[:-1])).ravel()
    np.testing.assert_array_equal(symbolic, out[1:])
    near = wrapped + rng.uniform(-0.999 * np.pi, 0.999 * np.pi, len(wrapped))
    np.testing.assert_array_equal(unwrap_near(wrapped, near, np.floor), wrapped)


CASES = [(name, kind, scenario) for name in ROBOTS for kind in KIND_NAMES for scenario in ("ramp", "hold")]


@pytest.mark.parametrize("name,kind,scenario", CASES)
def test_a_heading_across_180_degrees_is_tracked(loops, name, kind, scenario):
    """The heading crosses 180 deg (the wrapped view jumps by 2 pi) and every kind tracks it as on the Euler root:
    the controller reads (and the result shows) numpy.unwrap of the view; small yaw error; no limit acts."""
    loop = _loop(loops, name, kind)
    res, q0, yaw_ref = _fly(loop, scenario)
    assert not res.diverged
    iyaw = loop.plant.layout.euler.q["psi"]
    view = _wrapped_yaw(loop, res)
    crossings = int(np.sum(np.abs(np.diff(view)) > np.pi))
    assert crossings >= (1 if scenario == "ramp" else 3), crossings
    yaw = res.q[:, iyaw]
    err_unwrap = np.abs(yaw - (np.unwrap(view) + (yaw[0] - view[0]))).max()
    assert abs(yaw[0] - q0[iyaw]) < 1e-12 and err_unwrap < 1e-12, (yaw[0], q0[iyaw], err_unwrap)
    ref = np.append(yaw_ref, yaw_ref[-1])
    err = np.degrees(np.abs(ref - yaw).max())
    ERRORS[f"yaw error across 180 deg, {name} {kind} {scenario} (deg)"] = err
    assert err < (RAMP_TOL_DEG if scenario == "ramp" else HOLD_TOL_DEG), err
    assert res.saturation_fraction == 0.0, res.saturation_fraction
    # the controller's own record of the yaw it read is continuous too: LADRC's z1, PID's and geometric's last y
    seen = res.observer[:, list(loop.channels).index("yaw"), 2 if kind != "ladrc" else 0]
    assert np.abs(np.diff(seen)).max() < np.radians(1.0)


def test_the_roots_fly_the_same_crossing(loops):
    """A yaw ramp across 180 deg with an x step and wind, LADRC on the paper's robot: the free-flyer's Euler view
    (continuous angles) is the Euler root's trajectory, 1e-9 on q, 1e-8 on its rates, through the crossing."""
    res = {root: _fly(_loop(loops, "paper", "ladrc", root), "ramp", wind=(0.4, -0.3, 0.1), x_step=0.5)[0]
           for root in ("euler", "freeflyer")}
    a, b = res["euler"], res["freeflyer"]
    assert not a.diverged and not b.diverged
    assert np.ptp(a.q[:, 3]) > np.radians(19.0) and np.ptp(a.q[:, 0]) > 0.4
    dq, dv = np.abs(a.q - b.q).max(), np.abs(a.v - b.v).max()
    ERRORS["yaw ramp across 180 deg: Euler root vs free-flyer, q (m, rad)"] = dq
    ERRORS["yaw ramp across 180 deg: Euler root vs free-flyer, dq/dt"] = dv
    assert dq < 1e-9 and dv < 1e-8, (dq, dv)
    # the Euler root's loop has no unwrap state: its layout (and so its rollouts) are the ones before
    euler = _loop(loops, "paper", "ladrc", "euler")
    assert euler.unwrapped == () and euler.nx == euler.plant.layout.nx + euler.cascade.n_state + 1


def test_the_roots_fly_the_same_roll_upset_through_180_degrees(loops):
    """An upset: rolled 170 deg and spinning on at 8 rad/s, 30 m up, level reference, LADRC on the paper's robot.
    The roll passes 180 deg (the free-flyer's view jumps by 2 pi) before the controller turns it back; the
    continuous roll the free-flyer's controller reads makes it fly the Euler root's recovery: 1e-8 on q, 1e-7 on
    its rates (measured 8e-10 and 5e-9, saturated most of the time; the wrapped roll parted them by 7.7 rad)."""
    res = {}
    for root in ("euler", "freeflyer"):
        loop = _loop(loops, "paper", "ladrc", root)
        gains = default_gains(loop.plant.robot, "ladrc")
        E, L = loop.plant.layout.euler, loop.plant.layout
        q0, v0 = E.hover_pose(), np.zeros(E.nv)
        q0[E.q["position"].start + 2], q0[E.q["phi"]], v0[E.q["phi"]] = 30.0, np.radians(170.0), 8.0
        x0 = loop.initial_state(gains, q0=q0)
        x0[:L.nx] = loop.plant.state(q0, v0, thrust=x0[L.state["thrust"]])
        n = 3000
        ref = np.tile(q0, (n, 1))
        ref[:, E.q["phi"]] = 0.0
        res[root] = loop.run(x0, loop.inputs(n, reference=ref), gains)
        assert not res[root].diverged
    a, b = res["euler"], res["freeflyer"]
    loop = _loop(loops, "paper", "ladrc")
    iroll = loop.plant.layout.euler.q["phi"]
    view = loop.plant.euler_states(b.x[:, :loop.plant.layout.nx])[0][:, iroll]
    assert np.abs(np.diff(view)).max() > np.pi and a.q[:, iroll].max() > np.pi          # through 180 deg
    assert np.abs(a.q[-500:, 4:6]).max() < np.radians(45.0)                             # and back up
    dq, dv = np.abs(a.q - b.q).max(), np.abs(a.v - b.v).max()
    ERRORS["roll upset through 180 deg: Euler root vs free-flyer, q (m, rad)"] = dq
    ERRORS["roll upset through 180 deg: Euler root vs free-flyer, dq/dt"] = dv
    assert dq < 1e-8 and dv < 1e-7, (dq, dv)


def test_an_initial_heading_beyond_180_degrees_is_kept(loops):
    """q0 with a yaw of 190 deg: the count starts there (not at the view's -170 deg), so a hold at 190 deg asks for
    no turn and one at -170 deg for a full turn back (-360 deg); both settle on the same heading."""
    loop = _loop(loops, "paper", "ladrc")
    gains = default_gains(loop.plant.robot, "ladrc")
    iyaw = loop.plant.layout.euler.q["psi"]
    q0 = loop.plant.layout.euler.hover_pose()
    q0[iyaw] = np.radians(190.0)
    x0 = loop.initial_state(gains, q0=q0)
    assert np.degrees(x0[loop.unwrap_index][0]) == pytest.approx(190.0, abs=1e-12)
    n = 500
    held = loop.run(x0, loop.inputs(n, reference=q0), gains)
    assert np.degrees(np.abs(held.q[:, iyaw] - q0[iyaw]).max()) < 1e-9
    back = q0.copy()
    back[iyaw] = np.radians(-170.0)
    turn = loop.run(x0, loop.inputs(4000, reference=back), gains)
    assert not turn.diverged and np.degrees(turn.q[-1, iyaw]) == pytest.approx(-170.0, abs=0.5)
    wrapped = np.degrees(_wrapped_yaw(loop, turn)[[0, -1]])
    np.testing.assert_allclose(wrapped, -170.0, atol=0.5)                             # the same heading


def test_the_run_summary_reads_the_continuous_angles(loops):
    """The Monte-Carlo summary (accumulated in C) of a run holding 180 deg: its tracking metrics, verdict and
    last state are the whole trajectory's (maxima and verdict equal, sums to 1e-9 relative)."""
    from uar_pin.scenario.health import DEFAULT_FAILURE_RULE, assess
    from uar_pin.scenario.summary import summary_loop

    loop = _loop(loops, "paper", "ladrc")
    gains = default_gains(loop.plant.robot, "ladrc")
    q0, W, _ = crossing(loop, "hold")
    x0 = loop.initial_state(gains, q0=q0)
    res = loop.run(x0, W, gains)
    summary = summary_loop(loop).run(x0[None], W[None], loop.parameters(gains)[None], [-1], [-1],
                                     [DEFAULT_FAILURE_RULE])[0]
    ref = tracked_reference(res)
    for i, c in enumerate(loop.channels):
        whole, fast = channel_metrics(res.t, res.q[:, i], ref[:, i]), summary.tracking()[c]
        assert fast["max_error"] == whole["max_error"], c
        for key in ("rmse", "itae"):
            assert fast[key] == pytest.approx(whole[key], rel=1e-9, abs=1e-300), (c, key)
    assert np.degrees(summary.tracking()["yaw"]["max_error"]) < HOLD_TOL_DEG
    assert summary.assess() == assess(res) is None
    np.testing.assert_array_equal(summary.last[0], res.q[-1])
    np.testing.assert_array_equal(summary.last[1], res.v[-1])
