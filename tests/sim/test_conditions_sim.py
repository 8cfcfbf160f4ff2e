"""Flight conditions inside the plant and the closed loop: each term against its model (uar_pin.sim.plant,
uar_pin.sim.sensing, uar_pin.sim.turbulence).

Tolerances: the plant's terms against their formulas to 1e-12 relative (the same arithmetic in another order);
the sensors bit for bit (they copy numbers); the Dryden series' variance within 5 % and its spectrum within
5 % (mean over 0.02-2 Hz) and 12 % (each of 6 log-spaced bands) over a seeded run of 2^20 samples at 25 Hz
(11.7 h: about 6,000 correlation times of the slowest component).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import uar_pin
from uar_pin.control.gains import default_gains
from uar_pin.scenario.conditions import load_conditions
from uar_pin.scenario.run import closed_loop
from uar_pin.sim.plant import Plant, PlantLayout, PlantOptions, ground_effect_ratio
from uar_pin.sim.sensing import Sensing, group_slices
from uar_pin.sim.turbulence import INTENSITIES, dryden_psd, dryden_scales, dryden_series

DT = 0.001


@pytest.fixture(scope="module")
def robot():
    return uar_pin.load_robot()


def _u(plant, **blocks):
    L = plant.layout
    u = np.zeros(L.nu)
    u[L.input["mass_scale"]] = u[L.input["inertia_scale"]] = 1.0
    if "thrust_scale" in L.input:
        u[L.input["thrust_scale"]] = 1.0
    for k, v in blocks.items():
        u[L.input[k]] = v
    return u


def _tau(plant, x, u):
    return np.asarray(plant.generalized_force(x, u)).ravel()


def test_ideal_options_leave_the_layout_and_the_plant_as_they_were(robot):
    plain, again = Plant.build(robot), Plant.build(robot, PlantOptions(air_density=1.0))
    assert plain.layout.nu == PlantLayout.of(robot).nu == again.layout.nu
    assert "thrust_scale" not in plain.layout.input and not PlantOptions().conditions
    assert plain.step.serialize() == again.step.serialize()        # no condition term without its switch


def test_ground_effect_is_cheeseman_bennett_at_each_height(robot):
    plain, ge = Plant.build(robot), Plant.build(robot, PlantOptions(ground_effect=True))
    R = robot.spec.rotor_radius
    lever = robot.rotors.geometry.positions[:, 2]                     # rotor heights above the hub, level
    f = robot.hover_thrust()
    for z in (0.3, 0.5, 1.0, 3.0, 0.6 * R):
        x = plain.hover_state(z=z)
        x_ge = ge.hover_state(z=z)
        tz, tz_ge = _tau(plain, x, _u(plain))[2], _tau(ge, x_ge, _u(ge))[2]
        # independent: the ratio per rotor at its height from the formula, the thrust summed along z
        h = np.maximum(z + lever, R / 2)
        expected = np.sum(f / (1 - (R / (4 * h)) ** 2) * robot.rotors.geometry.axes[:, 2])
        weightless = tz - np.sum(f * robot.rotors.geometry.axes[:, 2])          # gravity and the rest
        assert abs((tz_ge - weightless) - expected) <= 1e-12 * abs(expected), z
    assert ground_effect_ratio(0.0, R) == pytest.approx(4.0 / 3.0, rel=1e-15)     # clipped at R / 2
    assert ground_effect_ratio(100.0, R) == pytest.approx(1.0, abs=1e-6)
    print(f"\nground effect at the mission's ground (hub 0.3 m, R = {R} m): T/T_inf = "
          f"{ground_effect_ratio(0.3, R):.4f}")


def test_hub_drag_is_quadratic_in_the_air_relative_velocity(robot):
    plain, drag = Plant.build(robot), Plant.build(robot, PlantOptions(hub_drag=True, air_density=1.2))
    rng = np.random.default_rng(3)
    L = plain.layout
    for _ in range(5):
        x = plain.hover_state()
        x[L.state["v"]][0:3] = rng.normal(0, 2, 3)
        wind = rng.normal(0, 4, 3)
        d = _tau(drag, x, _u(drag, wind_velocity=wind)) - _tau(plain, x, _u(plain))
        va = wind - x[L.state["v"]][0:3]
        F = 0.5 * 1.2 * robot.spec.drag_area * np.linalg.norm(va) * va
        np.testing.assert_allclose(d[0:3], F, rtol=1e-12, atol=0)
        np.testing.assert_allclose(d[3:], 0.0, atol=1e-12 * np.abs(F).max())   # at the hub's origin: no moment


def test_thrust_scale_scales_each_rotor(robot):
    plain, scaled = Plant.build(robot), Plant.build(robot, PlantOptions(rotor_scale=True))
    s = np.random.default_rng(4).uniform(0.9, 1.1, robot.rotors.count)
    x = plain.hover_state()
    x2 = x.copy()
    x2[plain.layout.state["thrust"]] *= s
    np.testing.assert_allclose(_tau(scaled, x, _u(scaled, thrust_scale=s)), _tau(plain, x2, _u(plain)), rtol=1e-12)


@pytest.fixture(scope="module")
def lab_flight(robot):
    """A 1 s hover of the lab loop (the lab profile's sensors: position every 5 steps 8 late, attitude every 2
    steps 2 late, joints every 2 steps 1 late) with seeded measurement noise."""
    c = load_conditions("lab", dt=DT)
    loop = closed_loop(robot, "ladrc", DT, c)
    g = default_gains(robot, "ladrc")
    x0 = loop.initial_state(g)
    n = 1000
    noise = np.random.default_rng(5).normal(0.0, 1e-3, (n, len(robot.channels)))
    W = loop.inputs(n, reference=x0[:len(robot.channels)], measurement_noise=noise)
    return loop, loop.run(x0, W, g), noise


def test_latency_and_rate_of_each_sensor_group_are_exact(lab_flight):
    loop, res, noise = lab_flight
    s = loop.sensing
    assert (s.period, s.delay) == ({"position": 5, "attitude": 2, "joints": 2},
                                   {"position": 8, "attitude": 2, "joints": 1})
    y = res.q[:-1] + noise                    # what the sensors measure at step k
    y0 = res.q[0]                             # before the first measurement: the initial one (at rest)
    seen = res.measured
    for g, sl in group_slices(len(loop.channels)).items():
        N, D = s.period[g], s.delay[g]
        for k in range(len(noise)):
            m = (k // N) * N - D              # the sample read at step k was measured at step m
            expected = y[m, sl] if m >= 0 else y0[sl]
            assert np.array_equal(seen[k + 1, sl], expected), (g, k)


def test_a_latency_of_L_seconds_delays_by_round_L_over_dt_steps(robot):
    s = Sensing.of(len(robot.channels), DT, {"position": None, "attitude": None, "joints": None},
                   {"position": 0.0123, "attitude": 0.0, "joints": 0.0004})
    assert s.delay == {"position": 12, "attitude": 0, "joints": 0}
    # the delay line alone, as CasADi: feed a ramp, read it 12 steps later
    x = ca.MX.sym("s", s.n_state)
    yy = ca.MX.sym("y", len(robot.channels))
    step = ca.Function("sensors", [x, yy], list(s.step(x, yy)))
    state = s.initial_state(np.zeros(len(robot.channels)))
    out = []
    for k in range(40):
        state, read = step(state, np.full(len(robot.channels), float(k + 1)))
        out.append(float(read[0]))
    assert out == [0.0] * 12 + [float(k + 1) for k in range(28)]


@pytest.mark.parametrize("period, delay", [(1, 12), (2, 2), (5, 8), (3, 7), (4, 0), (100, 50), (10, 35)])
def test_sample_and_hold_after_a_delay_reads_the_measurement_of_m_minus_delay(robot, period, delay):
    """The sensor step alone (CasADi, no compile): at step k the group reads y(m - delay), m the last multiple
    of ``period`` <= k, and its line holds ceil(delay / period) measurements."""
    nc = len(robot.channels)
    s = Sensing(nc, {"position": period, "attitude": 1, "joints": 1}, {"position": delay, "attitude": 0, "joints": 0})
    assert s.layout[0].get("line_position", slice(0, 0)).stop - s.layout[0].get("line_position", slice(0, 0)).start \
        == 3 * -(-delay // period)
    x, yy = ca.MX.sym("s", s.n_state), ca.MX.sym("y", nc)
    step = ca.Function("sensors", [x, yy], list(s.step(x, yy)))
    y = np.random.default_rng(period * 100 + delay).normal(size=(3 * period + delay + 20, nc))
    y0 = np.zeros(nc)
    state = s.initial_state(y0)
    for k in range(len(y)):
        state, read = step(state, y[k])
        m = (k // period) * period - delay
        assert np.array_equal(np.asarray(read).ravel()[0:3], y[m, 0:3] if m >= 0 else y0[0:3]), k
        assert np.array_equal(np.asarray(read).ravel()[3:], y[k, 3:]), k


def test_the_lab_flight_holds_the_hover(lab_flight):
    _, res, _ = lab_flight
    assert not res.diverged and np.abs(res.q[:, 0:3] - res.q[0, 0:3]).max() < 0.02


@pytest.mark.parametrize("intensity", ["light", "moderate"])
def test_dryden_variance_and_spectrum_match_the_analytic_psd(intensity):
    from scipy.signal import welch

    sc = dryden_scales(INTENSITIES[intensity], 3.048)
    dt, n = 0.04, 2 ** 20
    gust = dryden_series(n, dt, sc, np.random.default_rng(11))
    np.testing.assert_allclose(gust.std(axis=0), sc.sigma, rtol=0.05)
    for i, comp in enumerate("uvw"):
        f, P = welch(gust[:, i], fs=1 / dt, nperseg=2 ** 14)
        keep = (f >= 0.02) & (f <= 2.0)
        ratio = P[keep] / (2 * np.pi) / dryden_psd(2 * np.pi * f[keep], sc.sigma[i], sc.length[i], sc.airspeed, comp)
        assert abs(ratio.mean() - 1) < 0.05, (comp, ratio.mean())
        edges = np.geomspace(0.02, 2.0, 7)
        for a, b in zip(edges[:-1], edges[1:]):
            band = (f[keep] >= a) & (f[keep] < b)
            assert abs(ratio[band].mean() - 1) < 0.12, (comp, a, ratio[band].mean())


def test_dryden_scales_are_mil_f_8785c_at_10_ft():
    sc = dryden_scales(15 * 0.514444, 3.048)          # light: W20 = 15 kt
    assert sc.sigma[2] == pytest.approx(0.1 * 15 * 0.514444, rel=1e-12)
    assert sc.sigma[0] / sc.sigma[2] == pytest.approx(1 / (0.177 + 0.00823) ** 0.4, rel=1e-12)
    assert sc.length[2] == pytest.approx(3.048, rel=1e-12)
    assert sc.length[0] == pytest.approx(10 / (0.177 + 0.00823) ** 1.2 * 0.3048, rel=1e-12)
    with pytest.raises(ValueError, match="low-altitude"):
        dryden_scales(7.7, 1.0)


def test_motor_lag_and_command_rate_of_a_profile(robot):
    import dataclasses

    from uar_pin.scenario.conditions import IDEAL, ConditionsError

    c = dataclasses.replace(IDEAL, motor_time_constant=0.06, command_rate_hz=1000.0)
    true = c.plant_robot(robot)
    assert np.all(true.rotors.motor_time_constant == 0.06) and np.all(robot.rotors.motor_time_constant != 0.06)
    assert IDEAL.plant_robot(robot) is None and IDEAL.attitude_divider(DT) is None
    assert c.attitude_divider(DT) == 1
    plant = Plant.build(true)
    x = plant.hover_state()
    f = x[plant.layout.state["thrust"]]
    u = _u(plant, thrust_cmd=f + 1.0)
    df = np.asarray(plant.ode(x, u)).ravel()[plant.layout.nv * 2:]
    np.testing.assert_allclose(df, 1.0 / 0.06, rtol=1e-12)                     # (f_cmd - f) / tau
    with pytest.raises(ConditionsError, match="command_rate_hz = 250"):
        dataclasses.replace(IDEAL, command_rate_hz=250.0).check(DT)


def test_free_flyer_drag_and_ground_effect_agree_with_the_euler_root():
    """The same pose and world velocity on both roots: the same drag force (world) and rotor heights."""
    from uar_pin.sim.plant import ground_effect_ratio, hub_drag, world_rotation

    euler, free = uar_pin.load_robot(), uar_pin.load_robot(root="freeflyer")
    opts = PlantOptions(hub_drag=True, ground_effect=True)
    pe = Plant.build(euler, opts)
    pf = Plant.build(free, opts)
    rng = np.random.default_rng(8)
    for _ in range(3):
        q_e = np.concatenate([[0.1, -0.2, 0.8], rng.uniform(-0.4, 0.4, 3), [0.0, -0.3]])
        v_e = np.concatenate([rng.normal(0, 1, 3), np.zeros(5)])
        wind = rng.normal(0, 3, 3)
        x_f = pf.state(q_e, v_e)
        Le, Lf = pe.layout, pf.layout
        ue, uf = _u(pe, wind_velocity=wind), _u(pf, wind_velocity=wind)
        fe = ca.Function("fe", [], [hub_drag(euler, opts, Le, ca.DM(q_e), ca.DM(v_e), ca.DM(ue))])()["o0"]
        qf, vf = x_f[Lf.state["q"]], x_f[Lf.state["v"]]
        ff = ca.Function("ff", [], [hub_drag(free, opts, Lf, ca.DM(qf), ca.DM(vf), ca.DM(uf))])()["o0"]
        np.testing.assert_allclose(np.asarray(ff).ravel(), np.asarray(fe).ravel(), rtol=1e-12)
        Re = np.asarray(ca.Function("r", [], [world_rotation(Le, ca.DM(q_e))])()["o0"])
        Rf = np.asarray(ca.Function("r", [], [world_rotation(Lf, ca.DM(qf))])()["o0"])
        np.testing.assert_allclose(Rf, Re, atol=1e-12)
    assert ground_effect_ratio(np.array([0.3, 1.0]), 0.127).shape == (2,)
