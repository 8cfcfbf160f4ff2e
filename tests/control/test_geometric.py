"""The geometric SE(3) kind (uar_pin.control.geometric): Lee's errors and law against an independent NumPy
transcription, its hover linearisation against the per-channel law, the lanes against the scalar loop, and a
recovery from a large roll on the free-flyer root.

Tolerances (seeded generators):

* CasADi against NumPy (e_R, e_Omega, the moment, the whole attitude update): 1e-12 relative (rounding of a few
  dozen operations on O(1) numbers);
* Jacobians of the geometric cascade against the channels cascade with the kind's per-channel law, at hover:
  1e-9 relative to the largest entry (both are exact derivatives of expressions that agree to first order);
* lanes against the scalar loop: bitwise (as for the other kinds, ``tests/sim/test_lanes.py``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import uar_pin
from uar_pin.control.cascade import Cascade, CascadeOptions
from uar_pin.control.gains import default_gains
from uar_pin.control.geometric import GeometricHub, attitude_errors, lee_moment
from uar_pin.control.kinds import N_DER, N_GAIN, N_OBS, HubModel
from uar_pin.control.pid import KIND as PID
from uar_pin.sim.closedloop import ClosedLoop
from uar_pin.sim.plant import PlantOptions

from conftest import REPO

ERRORS: dict[str, float] = {}
LAW_RTOL = 1e-12
JACOBIAN_RTOL = 1e-9


# ---- an independent NumPy transcription of Lee, Leok & McClamroch (2010), Eqs. 10-11 and the moment ----------

def rot_zyx(psi, theta, phi):
    cz, sz, cy, sy, cx, sx = np.cos(psi), np.sin(psi), np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    return Rz @ Ry @ Rx


def euler_to_body_rates(psi, theta, phi):
    """omega_body = E @ [dpsi, dtheta, dphi] for ZYX angles (the textbook form, written out)."""
    return np.array([[-np.sin(theta), 0.0, 1.0],
                     [np.cos(theta) * np.sin(phi), np.cos(phi), 0.0],
                     [np.cos(theta) * np.cos(phi), -np.sin(phi), 0.0]])


def vee(S):
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


def skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def lee_errors_np(R, Rd, W, Wd):
    return 0.5 * vee(Rd.T @ R - R.T @ Rd), W - R.T @ Rd @ Wd


def lee_moment_np(R, Rd, W, Wd, dWd, accel, J):
    return J @ accel + np.cross(W, J @ W) - J @ (skew(W) @ R.T @ Rd @ Wd - R.T @ Rd @ dWd)


def random_rotation(rng, large=True):
    """ZYX angles: yaw anywhere, pitch within +-85 deg (ZYX is singular at 90), roll anywhere -- or small."""
    if large:
        return rng.uniform(-np.pi, np.pi), rng.uniform(-1.48, 1.48), rng.uniform(-np.pi, np.pi)
    return tuple(rng.uniform(-0.05, 0.05, 3))


def _rel(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) / max(1.0, float(np.max(np.abs(b))))


def test_errors_and_moment_equal_lees_equations(rng):
    """e_R, e_Omega and the moment on random rotations, half of them large (where Euler-angle errors differ)."""
    from uar_pin.dynamics.kinematics import rotation_zyx

    worst, euler_gap = 0.0, 0.0
    J = np.array([[0.08, 0.002, -0.003], [0.002, 0.09, 0.001], [-0.003, 0.001, 0.015]])
    for k in range(200):
        a, b = random_rotation(rng, k % 2 == 0), random_rotation(rng, k % 2 == 0)
        W, Wd, dWd, acc = (rng.normal(0, 2.0, 3) for _ in range(4))
        R, Rd = rot_zyx(*a), rot_zyx(*b)
        np.testing.assert_allclose(np.asarray(rotation_zyx(*a)), R, rtol=0, atol=1e-15)
        eR, eW = attitude_errors(ca.DM(R), ca.DM(Rd), ca.DM(W), ca.DM(Wd))
        M = lee_moment(ca.DM(R), ca.DM(Rd), ca.DM(W), ca.DM(Wd), ca.DM(dWd), ca.DM(acc), J)
        eR_np, eW_np = lee_errors_np(R, Rd, W, Wd)
        for got, want in ((eR, eR_np), (eW, eW_np), (M, lee_moment_np(R, Rd, W, Wd, dWd, acc, J))):
            worst = max(worst, _rel(np.asarray(got).ravel(), want))
        # e_R is a property of the rotation: the same for R and -R's other Euler angles; it is sin-like, bounded
        assert np.linalg.norm(eR_np) <= 1.0 + 1e-12
        if k % 2 == 0:
            euler_gap = max(euler_gap, float(np.max(np.abs(eR_np - (np.array(a)[::-1] - np.array(b)[::-1])))))
    assert worst < LAW_RTOL, worst
    assert euler_gap > 0.5     # at large angles Lee's error is not the Euler-angle difference
    ERRORS["geometric: e_R, e_Omega, M vs NumPy (relative)"] = worst
    print(f"\nLee's errors and moment vs NumPy: max relative error {worst:.2e}; "
          f"largest gap to the Euler-angle error {euler_gap:.2f} rad")


@pytest.fixture(scope="module")
def robot():
    return uar_pin.load_robot()


def _attitude_np(m: HubModel, S, y, r, r_dot, r_ddot, G, Dd, F, horizontal):
    """The attitude update written out in NumPy from the module docstring (no anti-windup cut: u_cmd = u_in)."""
    iyaw, ipitch, iroll = m.att
    psi_d = r[iyaw]
    a = F[0] * horizontal * np.cos(psi_d) + F[1] * horizontal * np.sin(psi_d)
    b = -F[0] * horizontal * np.sin(psi_d) + F[1] * horizontal * np.cos(psi_d)
    fz = np.clip(F[2], 0.1 * m.weight, m.f_total_max)
    theta_p = np.clip(np.arctan2(a, fz), -m.max_tilt, m.max_tilt) * horizontal
    phi_p = np.clip(np.arctan2(-b, np.hypot(a, fz)), -m.max_tilt, m.max_tilt) * horizontal
    ed = np.array([psi_d, theta_p + r[ipitch], phi_p + r[iroll]])
    e = np.array([y[i] for i in m.att])
    R, Rd = rot_zyx(*e), rot_zyx(*ed)
    Fv = np.array([F[0] * horizontal, F[1] * horizontal, F[2]])
    thrust = Fv @ R[:, 2]
    rates = np.array([Dd[0, i] * S[1, i] + Dd[1, i] * (y[i] - S[2, i]) for i in m.att])
    W = euler_to_body_rates(*e) @ rates
    Ed = euler_to_body_rates(*ed)
    Wd, dWd = Ed @ np.array([r_dot[i] for i in m.att]), Ed @ np.array([r_ddot[i] for i in m.att])
    eR, eW = lee_errors_np(R, Rd, W, Wd)
    # body x, y, z <- roll, pitch, yaw
    body = [m.att[2], m.att[1], m.att[0]]
    upset = eR @ eR >= np.sin(m.max_tilt) ** 2
    integ = np.array([S[0, i] if upset else S[0, i] - m.h_attitude * eR[k] for k, i in enumerate(body)])
    b0 = {m.att[0]: m.b0_attitude[0], m.att[1]: m.b0_attitude[1], m.att[2]: m.b0_attitude[2]}
    acc = np.array([b0[i] * (-G[0, i] * eR[k] - G[2, i] * eW[k] + G[1, i] * integ[k]) for k, i in enumerate(body)])
    M = lee_moment_np(R, Rd, W, Wd, dWd, acc, m.inertia)
    ch = np.linalg.solve(euler_to_body_rates(*e), np.linalg.solve(m.inertia, M)) / m.b0_attitude
    return thrust, M, np.array([theta_p, phi_p]), ch, integ, rates


def test_the_attitude_update_is_lees_law(robot, rng):
    """The hub's whole attitude update (desired attitude from F_des, thrust, errors, integrals, moment, the channels'
    inputs) against the NumPy transcription, at random large attitudes, references, rates and forces."""
    m = Cascade.build(robot, CascadeOptions(kind="geometric")).hub_model
    NC = len(robot.channels)
    S, G, Dd = ca.SX.sym("s", N_OBS, NC), ca.SX.sym("g", N_GAIN, NC), ca.SX.sym("d", N_DER, NC)
    y, r, rd, rdd = (ca.SX.sym(n, NC) for n in ("y", "r", "rd", "rdd"))
    uc, F, hz = ca.SX.sym("u", NC), ca.SX.sym("F", 3), ca.SX.sym("horizontal")
    e = [y[i] for i in m.att]
    from uar_pin.dynamics.kinematics import body_rate_matrix_inverse

    def to_channels(tau):
        return ca.mtimes(body_rate_matrix_inverse(*e), ca.mtimes(ca.DM(np.linalg.inv(m.inertia)), tau)) / ca.DM(m.b0_attitude)

    states, commands, thrust, tau, ref_att = GeometricHub.attitude(m, S, y, r, rd, rdd, G, Dd, uc, uc, F, hz, to_channels)
    f = ca.Function("att", [S, G, Dd, y, r, rd, rdd, uc, F, hz],
                    [thrust, tau, ref_att, ca.vertcat(*(commands[i] for i in m.att)),
                     ca.vertcat(*(states[i][0] for i in m.att)), ca.vertcat(*(states[i][1] for i in m.att))])
    gains = default_gains(robot, "geometric").matrix(robot.channels).T
    worst, upsets = 0.0, 0
    for k in range(100):
        large = k % 2 == 0
        yv = rng.normal(0, 0.3, NC)
        yv[list(m.att)] = random_rotation(rng, large)
        rv, rdv, rddv = rng.normal(0, 0.3, NC), rng.normal(0, 1.0, NC), rng.normal(0, 2.0, NC)
        Sv = rng.normal(0, 0.2, (N_OBS, NC))
        Gv = gains * rng.uniform(0.5, 2.0, gains.shape)
        Dv = np.array([PID.derived(Gv[:, i], m.h_attitude) for i in range(NC)], dtype=float).T
        Fv = np.array([*rng.normal(0, 15.0, 2), m.weight * rng.uniform(0.5, 1.5)])
        hv = float(rng.integers(0, 2))
        # the last command equals the applied input (no limit cut: the clamp does not act), any value
        got = f(Sv, Gv, Dv, yv, rv, rdv, rddv, rng.normal(0, 1, NC), Fv, hv)
        thrust_np, M_np, ref_np, ch_np, integ_np, rates_np = _attitude_np(m, Sv, yv, rv, rdv, rddv, Gv, Dv, Fv, hv)
        body_to_att = [2, 1, 0]      # attitude channel k (yaw, pitch, roll) is body axis 2 - k
        for g_, w_ in zip(got, (thrust_np, M_np, ref_np, ch_np, integ_np[body_to_att], rates_np)):
            worst = max(worst, _rel(np.asarray(g_).ravel(), np.atleast_1d(w_)))
        upsets += int(np.sum(np.asarray(got[4]).ravel() == Sv[0, list(m.att)]) == 3)
    assert worst < LAW_RTOL, worst
    assert 10 < upsets < 90         # both sides of the conditional integration were exercised
    ERRORS["geometric: attitude update vs NumPy (relative)"] = worst
    print(f"\nthe geometric attitude update vs NumPy: max relative error {worst:.2e} ({upsets} of 100 frozen)")


def _cascade_jacobians(robot, kind, case):
    """d(next state, thrusts, joint torques)/d(state, y, r) of one cascade case at hover, and the state layout."""
    cas = Cascade.build(robot, CascadeOptions(kind=kind))
    g = default_gains(robot, kind)
    p = cas.parameters(g)
    y0 = np.zeros(len(robot.channels))
    y0[robot.channels.index("z")] = 1.0
    x0 = cas.initial_state(y0, g)
    r0 = np.concatenate([y0, np.zeros(2 * len(y0))])
    f = cas.cases[case]
    xs, ys, rs = (ca.SX.sym(n, f.size1_in(i)) for i, n in enumerate(("x", "y", "r")))
    out = f(xs, ys, rs, 1.0, p)
    J = ca.Function("J", [xs, ys, rs], [ca.jacobian(ca.vertcat(out[0], out[1], out[2]), ca.vertcat(xs, ys, rs))])
    return np.asarray(J(x0, y0, r0)), cas


def _common(cas, geo):
    """Indices of the state entries the two layouts share (every slice but the geometric kind's ``hub``)."""
    names = [n for n in ("obs", "u_cmd", "u_app", "ref_att", "hold", "counter")]
    return [i for n in names for i in range(cas.index[n].start, cas.index[n].stop)], \
           [i for n in names for i in range(geo.index[n].start, geo.index[n].stop)]


@pytest.mark.parametrize("which", ["paper", "quad_arm1"])
def test_hover_linearisation_is_the_per_channel_law(which, robot, rng):
    """At hover the geometric hub law equals, to first order, the channels cascade running the kind's own
    per-channel law (the PID's, with the geometric kind's gains): the Jacobians of both cascades' position and
    attitude updates with respect to the controller state, the measurement and the references, and their
    products with seeded random directions."""
    r = robot if which == "paper" else uar_pin.load_robot(robot_file=REPO / "urdf" / "quad_arm1.toml")
    worst = 0.0
    for case in (0, 1):
        Jg, geo = _cascade_jacobians(r, "geometric", case)
        Jp, pid = _cascade_jacobians(r, "pid", case)
        ip, ig = _common(pid, geo)
        nxp, nxg = pid.n_state, geo.n_state
        rows_p = ip + list(range(nxp, Jp.shape[0]))
        rows_g = ig + list(range(nxg, Jg.shape[0]))
        # the channels cascade holds its position loop's tilt in ref_att and the thrust in u_cmd[z] between
        # position updates, the geometric one F_des: at an attitude-only update compare the measurement and
        # reference columns (and the channels' own states)
        obs_p, obs_g = list(range(pid.index["obs"].stop)), list(range(geo.index["obs"].stop))
        cols_p = (ip if case == 0 else obs_p) + list(range(nxp, Jp.shape[1]))
        cols_g = (ig if case == 0 else obs_g) + list(range(nxg, Jg.shape[1]))
        if case == 1:      # u_cmd[z]: the held thrust command (channels) vs f = F_des . R e3 recomputed (geometric)
            z = pid.index["u_cmd"].start + r.channels.index("z")
            keep = [k for k, row in enumerate(rows_p) if row != z]
            rows_p, rows_g = [rows_p[k] for k in keep], [rows_g[k] for k in keep]
        A, B = Jg[np.ix_(rows_g, cols_g)], Jp[np.ix_(rows_p, cols_p)]
        scale = max(1.0, float(np.abs(B).max()))
        worst = max(worst, float(np.abs(A - B).max()) / scale)
        for _ in range(8):        # seeded random small perturbations: the first-order responses agree
            v = rng.normal(0, 1e-3, len(cols_p))
            worst = max(worst, float(np.abs(A @ v - B @ v).max()) / max(1e-3 * scale, float(np.abs(B @ v).max())))
    assert worst < JACOBIAN_RTOL, worst
    ERRORS[f"geometric: hover Jacobians vs the per-channel law, {which}"] = worst
    print(f"\n{which}: the geometric cascade's hover Jacobians vs the per-channel law: max relative {worst:.2e}")


@pytest.fixture(scope="module")
def ff_loop():
    return ClosedLoop(uar_pin.load_robot(root="freeflyer"), "geometric", PlantOptions(dt=1e-3))


def test_lanes_bitwise_equal_the_scalar_loop(ff_loop, rng):
    """A batch of 6 geometric closed loops on the free-flyer root (perturbed gains, noise, steps; lanes started in
    all three controller cases): lanes and scalar rollouts bitwise equal."""
    loop = ff_loop
    L = loop.plant.layout
    gains = default_gains(loop.plant.robot, "geometric")
    n, b = 600, 6
    t = np.arange(n) * loop.dt
    W = []
    for _ in range(b):
        ref = np.tile(L.euler.hover_pose(), (n, 1))
        ref[t >= 0.06, 0] += rng.uniform(-0.5, 0.5)
        ref[t >= 0.18, 2] += rng.uniform(-0.3, 0.3)
        ref[t >= 0.3, 3] += rng.uniform(-0.3, 0.3)
        W.append(loop.inputs(n, reference=ref, measurement_noise=rng.normal(0, 1e-3, (n, len(L.euler.hover_pose())))))
    X0 = np.stack([loop.initial_state(gains)] * b)
    X0[:, L.nx + loop.cascade.index["counter"].start] = np.arange(b) % loop.cascade.options.position_divider
    assert len({int(loop.case_of(x)) for x in X0}) == 3
    P = np.stack([loop.parameters(gains)] * b) * rng.uniform(0.8, 1.2, (b, loop.cascade.n_param))
    W = np.stack(W)
    Xs, bs = loop.engine.run_batch(X0, W, P, keep="all", lanes=False)
    Xl, bl = loop.engine.run_batch(X0, W, P, keep="all", lanes=True)
    assert loop.engine.lane_engine() is not None, loop.engine.lane_error
    np.testing.assert_array_equal(bl, bs)
    assert (bs == -1).all() and np.ptp(Xs[:, -1, 0]) > 0
    assert np.array_equal(Xl, Xs, equal_nan=True), f"lanes differ by {np.nanmax(np.abs(Xl - Xs)):.3e}"
    ERRORS["geometric: lanes vs scalar, free-flyer closed loop"] = 0.0


UPSETS_DEG = (60.0, 90.0, 120.0, 150.0)      # roll at rest, 1 m up, level otherwise


def recovery(loop, roll_deg, seconds=5.0):
    """From rest at ``roll_deg`` of roll, hold the hover pose with ``loop``'s default gains: the numbers of the
    README's upset table -- first time the tilt (the angle between the body's and the world's z axes) is under
    10 deg, time from which it stays within 5 deg (inf: not within ``seconds``), altitude lost, largest sideways
    excursion and the position error at the end (s, s, m, m, m)."""
    g = default_gains(loop.plant.robot, loop.kind)
    n = int(round(seconds / loop.dt))
    hover = loop.plant.layout.euler.hover_pose()
    q0 = hover.copy()
    q0[5] = np.radians(roll_deg)
    res = loop.run(loop.initial_state(g, q0=q0), loop.inputs(n, reference=np.tile(hover, (n, 1))), g)
    assert not res.diverged, res.message()
    q = loop.plant.euler_states(res.x[:, :loop.plant.layout.nx])[0]
    tilt = np.degrees(np.arccos(np.clip(np.cos(q[:, 4]) * np.cos(q[:, 5]), -1.0, 1.0)))
    t = res.t
    out = np.flatnonzero(tilt > 5.0)
    settled = np.inf if out.size and out[-1] == len(t) - 1 else (t[out[-1] + 1] if out.size else 0.0)
    return {"first_under_10deg_s": float(t[np.argmax(tilt < 10.0)]), "within_5deg_s": float(settled),
            "altitude_lost_m": float(hover[2] - q[:, 2].min()), "sideways_m": float(np.abs(q[:, 1]).max()),
            "final_error_m": float(np.linalg.norm(q[-1, :3] - hover[:3]))}


def test_recovers_from_large_roll_upsets_on_the_free_flyer(ff_loop):
    """Where the geometric law shines: from 60-150 deg of roll at rest the geometric kind rights itself and comes
    back to its hover point (tilt within 5 deg for good by 5 s, within 3 cm), while the Euler-angle PID of the
    same gains (the geometric kind's hover linearisation) does not from 90 deg on (Eq. 22's small-angle inversion
    pushes an inverted robot down and sideways). LADRC beside them for the README's table
    (``pytest tests/control/test_geometric.py -k upsets -s`` prints it)."""
    ff = ff_loop.plant.robot
    loops = {"geometric": ff_loop, "pid": ClosedLoop(ff, "pid", PlantOptions(dt=1e-3)),
             "ladrc": ClosedLoop(ff, "ladrc", PlantOptions(dt=1e-3))}
    rows = {(kind, deg): recovery(loop, deg) for deg in UPSETS_DEG for kind, loop in loops.items()}
    print("\nroll upset | kind | first under 10 deg (s) | within 5 deg for good (s) | altitude lost (cm) | "
          "sideways (cm) | error at 5 s (cm)")
    for (kind, deg), m in rows.items():
        print(f"{deg:5.0f} | {kind:9s} | {m['first_under_10deg_s']:.2f} | {m['within_5deg_s']:.2f} | "
              f"{100 * m['altitude_lost_m']:.0f} | {100 * m['sideways_m']:.0f} | {100 * m['final_error_m']:.1f}")
    for deg in UPSETS_DEG:
        g, p = rows[("geometric", deg)], rows[("pid", deg)]
        ERRORS[f"geometric: {deg:.0f} deg roll upset, within 5 deg from (s)"] = g["within_5deg_s"]
        assert g["first_under_10deg_s"] < 0.4 and g["within_5deg_s"] < 5.0 and g["final_error_m"] < 0.03, (deg, g)
        if deg >= 90.0:
            assert p["within_5deg_s"] == np.inf, (deg, p)
