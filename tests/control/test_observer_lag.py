"""Observers that know the actuator (CascadeOptions.observer_lag): the sampled analysis with the motor lag, the
controller's rotor model against the plant's rotors, and the ringing it removes."""

from __future__ import annotations

import numpy as np
import pytest

import uar_pin
from uar_pin.control.cascade import Cascade, CascadeOptions
from uar_pin.control.gains import default_gains
from uar_pin.control.stability import discrete_matrix, lag_discrete_matrix, lag_discrete_poles, oscillatory_modes
from uar_pin.sim.closedloop import ClosedLoop
from uar_pin.sim.plant import PlantOptions

TAU = 0.03     # s, the paper's motor lag
H = 0.002      # s, the attitude loop's period


@pytest.fixture(scope="module")
def paper():
    return uar_pin.load_robot()


def test_without_lag_the_lag_analysis_is_todays(rng):
    for _ in range(5):
        wo, wc, b0 = rng.uniform(30, 200), rng.uniform(2, 20), rng.uniform(1, 100)
        b = b0 * rng.uniform(0.5, 2.0)
        # same characteristic polynomial, times z^2 for the two states that do nothing without a lag
        lag = np.poly(lag_discrete_matrix(wo, wc, b0, H, 0.0, b=b))
        today = np.polymul(np.poly(discrete_matrix(wo, wc, b0, H, b=b)), [1.0, 0.0, 0.0])
        np.testing.assert_allclose(lag, today, rtol=0, atol=1e-12)


def test_the_lag_makes_a_lightly_damped_5_hz_mode_that_the_lag_aware_observer_removes(paper):
    g = default_gains(paper).channels["roll"]
    unaware = oscillatory_modes(lag_discrete_poles(g.wo, g.wc, g.b0, H, TAU), H)
    aware = oscillatory_modes(lag_discrete_poles(g.wo, g.wc, g.b0, H, TAU, observer_tau=TAU), H)
    assert any(5.0 < f < 5.6 and zeta < 0.1 for f, zeta in unaware), unaware
    assert all(zeta > 0.5 for _, zeta in aware), aware
    assert np.abs(lag_discrete_poles(g.wo, g.wc, g.b0, H, TAU, observer_tau=TAU)).max() < 1.0


def test_the_option_changes_nothing_when_off(paper):
    off = Cascade.build(paper, CascadeOptions())
    on = Cascade.build(paper, CascadeOptions(observer_lag=True))
    assert off.index["rotor_model"] == slice(off.index["hold"].stop, off.index["hold"].stop)   # empty
    assert on.n_state == off.n_state + paper.rotors.count + len(paper.channels)   # rotor model, observer inputs
    assert off.index["u_obs"].stop == off.index["u_obs"].start


def _torque_step(robot, observer_lag, n=5000):
    loop = ClosedLoop(robot, "ladrc", PlantOptions(dt=1e-3), CascadeOptions(observer_lag=observer_lag))
    g = default_gains(robot)
    t = np.arange(n) * loop.dt
    x0 = loop.initial_state(g)
    roll = robot.channels.index("roll")
    tau_d = np.zeros((n, len(robot.channels)))
    tau_d[(t >= 1.0) & (t < 2.0), roll] = 0.5                           # N m on roll, Fig. 8
    ref = np.tile(x0[:len(robot.channels)], (n, 1))
    return loop, loop.run(x0, loop.inputs(n, reference=ref, tau_D=tau_d, horizontal=0.0), g), roll


def test_the_rotor_model_follows_the_plants_rotors(paper):
    loop, res, _ = _torque_step(paper, True, n=3000)
    model = res.xc[:, loop.cascade.index["rotor_model"]]
    # after an attitude update at step k (row k + 1) the model holds the thrust the rotors will have at the next
    # one (step k + 2, row k + 2): the plant integrates the same first-order lag with RK4 at 1 ms
    k = np.arange(0, 2990, loop.cascade.options.attitude_divider)
    np.testing.assert_allclose(model[k + 1], res.thrust[k + 2], rtol=1e-8, atol=1e-9)


def _dominant_hz(res, roll):
    w = (res.t > 1.25) & (res.t < 2.0)
    e = res.q[w, roll] - res.q[w, roll].mean()
    n = 16384                                           # zero-padded: the peak's frequency to ~0.06 Hz
    spec = np.abs(np.fft.rfft(e * np.hanning(e.size), n))
    return np.fft.rfftfreq(n, res.t[1] - res.t[0])[1 + np.argmax(spec[1:])]


def test_the_ringing_under_a_torque_step_goes(paper):
    _, before, roll = _torque_step(paper, False)
    _, after, _ = _torque_step(paper, True)
    g = default_gains(paper).channels["roll"]
    predicted = [f for f, z in oscillatory_modes(lag_discrete_poles(g.wo, g.wc, g.b0, H, TAU), H) if z < 0.1]
    f_before, f_after = _dominant_hz(before, roll), _dominant_hz(after, roll)
    assert abs(f_before - predicted[0]) < 0.3          # the simulated ringing is the analysis' mode
    assert f_after < 2.0                               # what is left is the slow recovery, as without any lag


def test_the_margin_analysis_of_the_lag_aware_loop_has_the_stability_analysis_poles(paper):
    from uar_pin.control.margins import channel_loop, channel_margins

    g = default_gains(paper)
    aware = channel_loop(paper, g, "roll", CascadeOptions(observer_lag=True), delay=0)
    r = g.channels["roll"]
    expected = lag_discrete_poles(r.wo, r.wc, r.b0, H, TAU, b=aware.b, observer_tau=TAU)
    got = aware.poles()
    # the same closed loop: every pole of the hand-built 7-state map (two of them at 0) among python-control's
    for p in expected[np.abs(expected) > 1e-9]:
        assert np.min(np.abs(got - p)) < 1e-7 * max(1.0, abs(p)), (p, got)
    unaware = channel_margins(channel_loop(paper, g, "roll", CascadeOptions(), delay=0))
    better = channel_margins(aware)
    assert better["phase_margin_deg"] > 3 * unaware["phase_margin_deg"]     # measured: 3.9 deg without
