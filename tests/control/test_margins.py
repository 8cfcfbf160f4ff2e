"""The sampled loops of ``uar_pin.control.margins`` against independent constructions.

* poles: python-control's closed loop of the LADRC loop without lag or delay against
  ``control/stability.py``'s ``discrete_poles`` (seeded gains, plant gains off the design ``b0`` so that every
  pole is simple); with the motor lag and a delay, against a closed-loop state matrix written here by hand
  from the LESO's own equations (``leso.discrete_model`` / ``discrete_gain``) and the ZOH of the plant;
* the controller's linearisation against finite differences of the kind's update law, for every kind
  (a kind added later included);
* the margins against the loop's exact frequency response, refined here by root finding;
* the step response of the transfer-function loop against the compiled closed loop (``sim.closedloop``) on
  the channels the single-channel model describes exactly at hover (yaw, z), on the paper's robot and an
  example robot.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import brentq, minimize_scalar

import uar_pin
from conftest import REPO
from uar_pin.control import kinds
from uar_pin.control.gains import default_gains
from uar_pin.control.ladrc import LadrcGains
from uar_pin.control.leso import discrete_gain
from uar_pin.control.margins import (ChannelLoop, channel_loop, channel_margins, controller_system, plant_system,
                                     response)
from uar_pin.control.stability import discrete_poles

POLE_RTOL = 1e-9      # on |p - p_ref| / max(1, |p_ref|), simple poles
N_CASES = 20


def _loop(kind, row, h, b, lag=0.0, delay=0, b0_nominal=None):
    return ChannelLoop(channel="c", kind=kind, period=h, b=b, lag=lag, delay=delay,
                       controller=controller_system(kind, row, h, b if b0_nominal is None else b0_nominal),
                       plant=plant_system(b, h, lag, delay))


def _match(p, ref):
    """max over ``ref`` of the distance to the nearest of ``p``, relative to max(1, |ref|) (each used once)."""
    p = list(p)
    worst = 0.0
    for r in sorted(ref, key=abs):
        k = int(np.argmin([abs(x - r) for x in p]))
        worst = max(worst, abs(p.pop(k) - r) / max(1.0, abs(r)))
    return worst, np.array(p)


def _random_ladrc(rng):
    wc = rng.uniform(2.0, 20.0)
    wo = wc * rng.uniform(3.0, 15.0)
    b0 = rng.uniform(0.2, 300.0)
    b = b0 * rng.uniform(0.6, 1.6)            # b != b0: the poles split, each simple
    h = rng.choice([1e-3, 2e-3, 1e-2])
    return wo, wc, b0, b, h


def test_ladrc_poles_without_lag_equal_the_sampled_poles_of_stability():
    rng = np.random.default_rng(12)
    worst = 0.0
    for _ in range(N_CASES):
        wo, wc, b0, b, h = _random_ladrc(rng)
        loop = _loop("ladrc", LadrcGains(wo, wc, b0).vector(), h, b)
        err, extra = _match(loop.poles(), discrete_poles(wo, wc, b0, h, b=b))
        worst = max(worst, err)
        # the sixth pole is the held input's state, which repeats the command computed from the estimate: at 0
        assert extra.shape == (1,) and abs(extra[0]) < 1e-12, extra
    assert worst < POLE_RTOL, worst
    print(f"\nLADRC poles vs stability.discrete_poles: max relative error {worst:.2e} over {N_CASES} seeded cases")


def _hand_closed_loop(wo, wc, b0, b, h, lag, delay):
    """Closed-loop state matrix of plant [y, y', f_lagged] + delay line + LESO z + held input, written here."""
    Ac = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, b], [0.0, 0.0, -1.0 / lag]])
    Bc = np.array([[0.0], [0.0], [1.0 / lag]])
    big = scipy.linalg.expm(np.block([[Ac, Bc], [np.zeros((1, 4))]]) * h)
    Phi_p, Gam_p = big[:3, :3], big[:3, 3:]
    Phi = np.array([[1.0, h, h * h / 2], [0.0, 1.0, h], [0.0, 0.0, 1.0]])       # the LESO's model (Eqs. 25-29)
    Gam = b0 * np.array([[h * h / 2], [h], [0.0]])
    Lc = discrete_gain(wo, h).reshape(3, 1)
    K = -np.array([[wc ** 2, 2 * wc, 1.0]]) / b0                              # u = K z (Eqs. 32-33, r = 0)
    # state X = [x_p (3), d (delay: d_1 newest ... d_n oldest), z (3) after the last update, u_held]
    n = 3 + delay + 3 + 1
    ip, iz, iu = slice(0, 3), slice(3 + delay, 6 + delay), 6 + delay
    # at sample k: y_k = x_p[0]; z_k = (I - Lc C)(Phi z + Gam u_held) + Lc y_k; u_k = K z_k
    Cp = np.eye(1, 3)
    I_LC = np.eye(3) - Lc @ np.eye(1, 3)
    Z_from = np.zeros((3, n))
    Z_from[:, iz] = I_LC @ Phi
    Z_from[:, iu] = (I_LC @ Gam)[:, 0]
    Z_from[:, ip] += Lc @ Cp
    U_from = K @ Z_from                                                          # (1, n): u_k
    A = np.zeros((n, n))
    applied = U_from if delay == 0 else np.eye(1, n, 3 + delay - 1)              # what the plant gets over [k, k+1]
    A[ip] = np.hstack([Phi_p, np.zeros((3, n - 3))]) + Gam_p @ applied
    if delay:
        A[3] = U_from[0]
        for k in range(1, delay):
            A[3 + k, 3 + k - 1] = 1.0
    A[iz] = Z_from
    A[iu] = U_from[0]
    return A


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_ladrc_poles_with_lag_and_delay_equal_a_hand_built_closed_loop(delay):
    rng = np.random.default_rng(120 + delay)
    worst = 0.0
    for _ in range(N_CASES):
        wo, wc, b0, b, h = _random_ladrc(rng)
        lag = rng.uniform(0.005, 0.05)
        loop = _loop("ladrc", LadrcGains(wo, wc, b0).vector(), h, b, lag=lag, delay=delay)
        ref = np.linalg.eigvals(_hand_closed_loop(wo, wc, b0, b, h, lag, delay))
        err, extra = _match(loop.poles(), ref)
        worst = max(worst, err)
        assert extra.size == 0
    assert worst < POLE_RTOL, worst
    print(f"\nLADRC poles with lag and {delay} samples of delay vs the hand-built loop: max relative error {worst:.2e}")


@pytest.fixture(scope="module")
def robot():
    return uar_pin.load_robot()


@pytest.fixture(scope="module")
def quad():
    return uar_pin.load_robot(robot_file=REPO / "urdf" / "quad_arm1.toml")


@pytest.fixture
def with_pd_kind(monkeypatch):
    monkeypatch.setitem(kinds._MODULES, "pd", "pd_kind")     # tests/control/pd_kind.py, as test_kinds registers it
    return "pd"


def test_linearisation_equals_finite_differences_of_every_kind(robot, with_pd_kind):
    """The state space of every kind (shipped or added later) is the Jacobian of its own update law."""
    import casadi as ca

    rng = np.random.default_rng(5)
    worst = 0.0
    for name in kinds.kind_names():
        law = kinds.controller_kind(name)
        g = default_gains(robot, name)
        for c in ("z", "roll", robot.loops["arm"][0]):
            row, h, b0n = g.channels[c].vector(), 2e-3, robot.nominal.b0[c]
            sys = controller_system(name, row, h, b0n)
            gd = ca.DM(row)
            d = ca.vertcat(*law.derived(gd, h))

            def f(x, w):     # state [s, u_held], inputs [r, y] -> (next state, u)
                s, u = law.update(ca.DM(x[:kinds.N_OBS]), w[1], x[-1], w[0], 0.0, 0.0, gd, d, h, x[-1], b0n)
                s = np.asarray(ca.DM(s)).ravel()
                u = float(ca.DM(u))
                return np.concatenate([s, [u]]), u

            x0, w0 = np.zeros(kinds.N_OBS + 1), np.zeros(2)
            eps = 1e-6 * max(1.0, float(np.max(np.abs(row))))
            A = np.column_stack([(f(x0 + eps * e, w0)[0] - f(x0 - eps * e, w0)[0]) / (2 * eps) for e in np.eye(kinds.N_OBS + 1)])
            B = np.column_stack([(f(x0, w0 + eps * e)[0] - f(x0, w0 - eps * e)[0]) / (2 * eps) for e in np.eye(2)])
            for got, want in ((sys.A, A), (sys.B, B), (sys.C, A[-1:]), (sys.D, B[-1:])):
                scale = max(1.0, float(np.abs(want).max()))
                worst = max(worst, float(np.abs(np.asarray(got) - want).max()) / scale)
        # and a kind added later has margins with no analysis code of its own
        m = channel_margins(channel_loop(robot, g, "roll"))
        assert np.isfinite(m["phase_margin_deg"]) and m["sensitivity_peak"] >= 1.0
    assert worst < 1e-7, worst    # central differences on a (piecewise) linear law: rounding only
    print(f"\ncontroller linearisation vs finite differences: max relative error {worst:.2e}")


def _exact_margins(loop):
    """PM (deg), GM up (dB) and Ms by root finding on the exact response over a fine grid."""
    L = loop.loop_gain()
    w = np.logspace(-3, np.log10(np.pi / loop.period * (1 - 1e-9)), 100_000)
    Lw = response(L, w)
    at = lambda x: response(L, [x])[0]   # noqa: E731
    cross = [brentq(lambda x: abs(at(x)) - 1, w[i], w[i + 1], xtol=1e-14)
             for i in np.flatnonzero(np.diff(np.sign(np.abs(Lw) - 1)))]
    pm = min(np.degrees(np.angle(at(x))) % 360 - 180 for x in cross)
    im = np.flatnonzero(np.diff(np.sign(Lw.imag)) != 0)
    up = [brentq(lambda x: at(x).imag, w[i], w[i + 1], xtol=1e-14) for i in im if Lw[i].real < 0]
    gm = min(20 * np.log10(1 / abs(at(x))) for x in up if abs(at(x)) < 1)
    k = int(np.argmin(np.abs(1 + Lw)))
    ms = 1 / minimize_scalar(lambda x: abs(1 + at(x)), bracket=(w[k - 1], w[k], w[k + 1]), tol=1e-12).fun
    return pm, gm, ms


def test_margins_equal_the_exact_frequency_response(robot):
    import control

    worst = 0.0
    for kind in ("ladrc", "pid"):
        g = default_gains(robot, kind)
        for c in ("z", "yaw", "roll", "eps1"):
            loop = channel_loop(robot, g, c)
            w = np.logspace(-1, np.log10(0.99 * np.pi / loop.period), 50)
            ref = control.frequency_response(loop.loop_gain(), w).complex.ravel()
            np.testing.assert_allclose(response(loop.loop_gain(), w), ref, rtol=1e-12)
            m = channel_margins(loop)
            pm, gm, ms = _exact_margins(loop)
            for got, want in ((m["phase_margin_deg"], pm), (m["gain_margin_db"], gm), (m["sensitivity_peak"], ms)):
                worst = max(worst, abs(got - want) / abs(want))
            assert m["stable"] and m["delay_margin_s"] > 0
    assert worst < 1e-6, worst    # python-control's FRD spline over 1000 log-spaced points
    print(f"\nmargins (PM, GM, Ms) vs the exact frequency response: max relative error {worst:.2e}")


STEP = 1e-3            # rad or m: small, so that saturation and the nonlinear terms stay out
STEP_RTOL = 1e-8       # of the step, sample by sample


@pytest.mark.parametrize("which", ["paper", "quad_arm1"])
def test_step_response_equals_the_compiled_closed_loop(which, robot, quad):
    """A small yaw or z step through the compiled closed loop equals the transfer-function loop's step.

    At hover yaw and altitude are decoupled from the rest of the robot and linear in the plant (the rotors'
    lag acts on their thrust, the yaw torque is linear in it), so the single-channel loop is the compiled
    loop there exactly: the difference is rounding (measured ~1e-10 of the step). On the tilting and arm
    channels the model leaves out the coupling to the hub's translation (the difference is a few per cent).
    """
    import control

    from uar_pin.sim.closedloop import ClosedLoop

    r = robot if which == "paper" else quad
    worst = 0.0
    for kind in ("ladrc", "pid"):
        cl = ClosedLoop(r, kind)
        g = default_gains(r, kind)
        for c in ("yaw", "z"):
            loop = channel_loop(r, g, c)
            div = int(round(loop.period / cl.dt))
            n_s = int(round(1.0 / loop.period))
            i = r.channels.index(c)
            x0 = cl.initial_state(g)
            q0 = x0[:len(r.channels)]
            ref = np.tile(q0, (n_s * div, 1))
            ref[:, i] += STEP
            res = cl.run(x0, cl.inputs(n_s * div, reference=ref, horizontal=0.0), g)
            assert not res.diverged
            y_sim = res.q[::div, i] - q0[i]
            y_lin = control.forced_response(loop.closed_loop(), T=np.arange(n_s + 1) * loop.period,
                                            U=np.full(n_s + 1, STEP)).outputs[0]
            assert np.abs(y_lin).max() > 0.5 * STEP        # the step was followed
            worst = max(worst, float(np.abs(y_sim - y_lin).max()) / STEP)
    assert worst < STEP_RTOL, worst
    print(f"\n{which}: step of the transfer-function loop vs the compiled closed loop (yaw, z; LADRC, PID): "
          f"max error {worst:.2e} of the step")
