"""The cascade in the closed loop: Python and C agree, multi-rate holds, observers see what was applied."""

from __future__ import annotations

import numpy as np
import pytest

import uar_pin
from uar_pin.sim.closedloop import ClosedLoop, W_INDEX
from uar_pin.control import CHANNELS, default_gains
from uar_pin.sim.plant import NX

from conftest import assert_rel

ERRORS: dict[str, float] = {}


@pytest.fixture(scope="module", params=["ladrc", "pid"])
def loop(request):
    return ClosedLoop(uar_pin.load_robot(), request.param)


def _busy_inputs(loop, n, rng):
    t = np.arange(n) * loop.dt
    ref = np.tile([0, 0, 1.0, 0, 0, 0, 0, 0], (n, 1))
    ref[t >= 0.1, 0] = 0.3
    ref[t >= 0.2, 6] = -0.4
    ref[t >= 0.3, 7] = 0.3
    rate = np.zeros((n, 8))
    rate[:, 2] = 0.2 * np.cos(3 * t)                      # a feed-forward that is not zero
    tau = np.zeros((n, 8))
    tau[(t >= 0.15) & (t < 0.4), 5] = 0.3
    return loop.inputs(n, reference=ref, reference_rate=rate, tau_D=tau, input_noise=rng.normal(0, 0.05, (n, 6)),
                       measurement_noise=rng.normal(0, 1e-3, (n, 8)), payload_mass=np.where(t > 0.25, 0.3, 0.0))


def test_python_and_c_controllers_agree_on_a_recorded_trace(loop, rng):
    """The C closed loop's controller states vs the same CasADi controller evaluated in Python, relative 1e-12."""
    g = default_gains(loop.plant.robot, loop.kind)
    n = 600
    W = _busy_inputs(loop, n, rng)
    res = loop.run(loop.initial_state(g), W, g)
    assert not res.diverged
    p = loop.parameters(g)
    nc = loop.cascade.n_state
    xc = res.xc[0]
    worst = 0.0
    for k in range(n):
        y = res.q[k] + W[k, W_INDEX["measurement_noise"]]
        r = np.concatenate([W[k, W_INDEX[name]] for name in ("reference", "reference_rate", "reference_accel")])
        xc_next, f, tau, _ = loop.cascade.step(xc, y, r, W[k, W_INDEX["horizontal"]], p)
        xc = np.asarray(xc_next).ravel()
        worst = max(worst, assert_rel(xc, res.x[k + 1, NX:NX + nc], rtol=1e-12, what=f"step {k}"))
        assert_rel(np.asarray(f).ravel(), res.thrust_cmd[k + 1], rtol=1e-12, what="thrust")
    ERRORS[f"cascade {loop.kind}: Python vs C controller"] = worst


def test_hover_is_held_exactly(loop):
    g = default_gains(loop.plant.robot, loop.kind)
    res = loop.run(loop.initial_state(g), loop.inputs(3000, reference=[0, 0, 1.0, 0, 0, 0, 0, 0]), g)
    np.testing.assert_allclose(res.q[-1], [0, 0, 1, 0, 0, 0, 0, 0], atol=1e-9)


def test_loops_run_at_their_rates(loop, rng):
    g = default_gains(loop.plant.robot, loop.kind)
    n = 400
    res = loop.run(loop.initial_state(g), _busy_inputs(loop, n, rng), g)
    opts = loop.cascade.options
    changed_thrust = np.flatnonzero(np.any(np.diff(res.thrust_cmd, axis=0) != 0, axis=1))
    changed_att = np.flatnonzero(np.any(np.diff(res.attitude_reference, axis=0) != 0, axis=1))
    assert changed_thrust.size > 50 and np.all(changed_thrust % opts.attitude_divider == 0)    # 500 Hz
    assert changed_att.size > 5 and np.all(changed_att % opts.position_divider == 0)           # 100 Hz


def test_observer_is_fed_the_saturated_input(loop):
    """A 4 m climb saturates the thrust: the z channel's applied input is the thrust the rotors make."""
    g = default_gains(loop.plant.robot, loop.kind)
    n = 1500
    res = loop.run(loop.initial_state(g), loop.inputs(n, reference=[0, 0, 5.0, 0, 0, 0, 0, 0]), g)
    idx = loop.cascade.index
    iz = CHANNELS.index("z")
    u_cmd = res.xc[:, idx["u_cmd"]][:, iz]
    u_app = res.xc[:, idx["u_app"]][:, iz]
    made = res.thrust_cmd.sum(axis=1)
    at_update = np.arange(len(res.t)) % 2 == 1           # states right after an attitude update
    np.testing.assert_allclose(u_app[at_update], made[at_update], rtol=1e-12)
    assert np.any(u_cmd > u_app + 1.0)                   # it saturated
    assert res.saturation_fraction > 0.05
    # no wind-up: the saturated climb overshoots (in %) little more than a small, unsaturated step does
    small = loop.run(loop.initial_state(g), loop.inputs(n, reference=[0, 0, 1.1, 0, 0, 0, 0, 0]), g)
    overshoot_small = (small.q[:, 2].max() - 1.1) / 0.1
    overshoot_big = (res.q[:, 2].max() - 5.0) / 4.0
    assert overshoot_big < overshoot_small + 0.10, (overshoot_big, overshoot_small)


def test_z3_estimates_the_lumped_disturbance():
    """Under a 0.5 N m roll torque, the roll observer's z3 settles near b0 * 0.5 (rad/s^2)."""
    robot = uar_pin.load_robot()
    loop = ClosedLoop(robot, "ladrc")
    g = default_gains(robot, "ladrc")
    n = 2000
    t = np.arange(n) * loop.dt
    tau = np.zeros((n, 8))
    tau[t >= 0.5, 5] = 0.5
    res = loop.run(loop.initial_state(g), loop.inputs(n, reference=[0, 0, 1.0, 0, 0, 0, 0, 0], tau_D=tau,
                                                      horizontal=0.0), g)
    z3 = res.observer[-1, CHANNELS.index("roll"), 2]
    b0 = g.channels["roll"].b0
    assert z3 == pytest.approx(b0 * 0.5, rel=0.05)
    assert abs(res.q[-1, 5]) < 1e-3                      # and the roll error is rejected
