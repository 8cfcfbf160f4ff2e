"""The free-flyer plant: the quaternion root against Pinocchio, against the Euler root, at any attitude.

Tolerances (each test states its own; seeded with the ``rng`` fixture):

* generated C vs the ``pin.aba`` + ``pin.integrate`` reference loop: relative 1e-9 (``conftest.RTOL``);
* Euler trajectory of the closed loop on both roots, 5 s at 1 ms: 1e-9 m / rad on q, 1e-8 on its rates
  (measured ~1e-11 and ~4e-10: two 4th-order integrators of the same ODE); a roll flip in open loop on
  both roots (ZYX is not singular in roll): 1e-8 m / rad (measured ~1e-9, spinning at ~9 rad/s);
* RK4 order: error ratio per halving of h in [13, 19] (16 for 4th order); without RKMK4's commutators [3.5, 4.5];
* energy and momentum drift over 10 s with gravity and inputs off: 1e-6 relative, as the Euler plant's.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import uar_pin
from uar_pin.control import default_gains
from uar_pin.sim.closedloop import ClosedLoop
from uar_pin.sim.plant import PAPER_LAYOUT, INPUT_DEFAULTS, Plant, PlantError, PlantLayout, PlantOptions, manifold_step
from uar_pin.sim.reference_plant import ReferencePlant
from uar_pin.sim.rollout import Simulator, payload_schedule

from conftest import assert_rel

ERRORS: dict[str, float] = {}


@pytest.fixture(scope="module")
def ff_robot():
    return uar_pin.load_robot(root="freeflyer")


@pytest.fixture(scope="module")
def ff_sim(ff_robot):
    return Simulator(ff_robot)


@pytest.fixture(scope="module")
def loops(ff_robot):
    return {"euler": ClosedLoop(uar_pin.load_robot(), "ladrc"), "freeflyer": ClosedLoop(ff_robot, "ladrc")}


def _u(layout, **kw):
    u = np.zeros(layout.nu)
    for k, v in {**INPUT_DEFAULTS, **kw}.items():
        u[layout.input[k]] = v
    return u


def _rotation(q_native):
    """Body-to-world rotation matrices (n, 3, 3) of free-flyer configurations (n, nq)."""
    return np.array([pin.Quaternion(q[6], *q[3:6]).toRotationMatrix() for q in q_native])


def test_layout_knows_its_root(ff_robot):
    L = PlantLayout.of(ff_robot)
    assert (L.root, L.nq, L.nv, L.nx, L.nu, L.ndx) == ("freeflyer", 9, 8, 23, 22, 22)
    assert L.q == {"position": slice(0, 3), "quaternion": slice(3, 7), "joints": slice(7, 9)}
    assert L.v == {"linear": slice(0, 3), "angular": slice(3, 6), "joints": slice(6, 8)}
    assert L.input["tau_D"] == slice(8, 16)                                   # nv coordinates
    np.testing.assert_array_equal(L.hover_pose(), [0, 0, 1, 0, 0, 0, 1, 0, 0])
    assert L.euler == PAPER_LAYOUT and PAPER_LAYOUT.euler is PAPER_LAYOUT
    # the Euler root's names are unchanged
    assert (PAPER_LAYOUT.root, PAPER_LAYOUT.nq, PAPER_LAYOUT.nv, PAPER_LAYOUT.nx, PAPER_LAYOUT.nu) == ("euler", 8, 8, 22, 22)
    assert PAPER_LAYOUT.q["tilt"] == slice(4, 6) and PAPER_LAYOUT.v["attitude"] == slice(3, 6)
    with pytest.raises(PlantError, match="root='quaternion': expected one of"):
        PlantLayout.sized(6, 2, "quaternion")


def test_hover_is_an_equilibrium(ff_sim):
    plant = ff_sim.plant
    for mp in (0.0, 0.3):
        x = plant.hover_state(1.0, payload_mass=mp)
        dx = np.asarray(plant.ode(x, _u(plant.layout, thrust_cmd=plant.hover_thrust(mp), payload_mass=mp))).ravel()
        np.testing.assert_allclose(dx, 0.0, rtol=0, atol=1e-12)


def test_euler_state_round_trip(ff_sim, rng):
    """plant.state(q_euler, v_euler) and its Euler view are inverse, away from pitch +-90 deg: atol 1e-12."""
    plant = ff_sim.plant
    for _ in range(20):
        qe = np.concatenate([rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 1), rng.uniform(-1.4, 1.4, 1),
                             rng.uniform(-3, 3, 1), rng.uniform(-1, 1, 2)])
        ve = rng.normal(size=8)
        x = plant.state(qe, ve)
        assert abs(np.linalg.norm(x[3:7]) - 1.0) < 1e-15
        q2, v2 = plant.euler_states(x)
        np.testing.assert_allclose(q2[0], qe, rtol=0, atol=1e-12)
        np.testing.assert_allclose(v2[0], ve, rtol=0, atol=1e-12)
    with pytest.raises(PlantError, match=r"q_euler has shape \(9,\): expected \(8,\)"):
        plant.state(np.zeros(9))


def test_rk4_is_fourth_order_with_its_commutators(ff_robot):
    """Tumbling with the arm swinging (omega_B turns): the error over 0.4 s falls 16x per halving of h;
    without RKMK4's commutators only 4x (2nd order) -- they are needed."""
    plant = Plant.build(ff_robot, PlantOptions(gravity=False, joint_limits=False))
    L, model = plant.layout, ff_robot.model
    u = _u(L, payload_mass=0.3)
    x0 = plant.state([0.1, -0.2, 1.0, 0.2, 0.1, 0.2, -0.5, 0.6], np.zeros(8), thrust=np.zeros(6))
    x0[L.state["v"]] = [0.5, -0.3, 0.2, 3.0, 2.0, -1.5, 2.0, 2.0]
    xs, us = ca.SX.sym("x", L.nx), ca.SX.sym("u", L.nu)
    T = 0.4

    def run(h, commutators):
        step = ca.Function("step", [xs, us], [manifold_step(plant.ode, xs, us, h, L, model, "rk4", commutators)])
        x = x0.copy()
        for _ in range(int(round(T / h))):
            x = np.asarray(step(x, u)).ravel()
        return x

    def error(a, b):
        dq = pin.difference(model, b[L.state["q"]], a[L.state["q"]])
        return max(np.abs(dq).max(), np.abs(a[L.state["v"]] - b[L.state["v"]]).max())

    reference = run(T / 1280, True)
    for commutators, (lo, hi) in ((True, (13.0, 19.0)), (False, (3.5, 4.5))):
        errors = [error(run(h, commutators), reference) for h in (0.02, 0.01, 0.005)]
        ratios = [errors[0] / errors[1], errors[1] / errors[2]]
        ERRORS[f"freeflyer rk4 error ratio per halving ({'RKMK4' if commutators else 'no commutators'})"] = ratios[1]
        assert all(lo <= r <= hi for r in ratios), (commutators, errors, ratios)


def _excited_inputs(sim, n, rng):
    """Thrusts around hover with a roll pulse big enough to turn it over, arm torques, tau_D, wind, a grasp."""
    t = sim.times(n)
    mixer_inv = np.linalg.pinv(sim.plant.robot.rotors.mixer)
    torque = np.zeros((n, 4))
    torque[t < 0.2, 1] = 4.0                     # N m about body x: spins up to ~9 rad/s
    thrust = sim.plant.hover_thrust(0.3) + torque @ mixer_inv.T \
        + 0.4 * np.sin(2 * np.pi * np.outer(t, rng.uniform(0.5, 2.0, 6)))
    return sim.inputs(
        n, thrust_cmd=thrust, arm_torque=0.05 * np.sin(2 * np.pi * np.outer(t, [0.7, 1.3])),
        tau_D=np.broadcast_to(rng.normal(0, 0.02, 8), (n, 8)), wind=[0.3, -0.2, 0.0],
        payload_mass=payload_schedule(t, 0.3, grasp_time=0.3 * n * sim.dt, release_time=0.7 * n * sim.dt),
        mass_scale=1.1, inertia_scale=0.8)


@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit_euler"])
def test_generated_c_matches_pinocchio_reference(ff_sim, ff_robot, integrator, rng):
    """Step for step, through a roll past 180 deg: the generated C vs pin.aba + pin.integrate in Python, relative 1e-9."""
    sim = ff_sim if integrator == "rk4" else Simulator(ff_robot, PlantOptions(integrator=integrator))
    ref = ReferencePlant(ff_robot, sim.options)
    n = 1200
    U = _excited_inputs(sim, n, rng)
    x0 = sim.plant.state([0.0, 0.0, 1.0, 0.1, -0.2, 0.3, -0.4, 0.3], [0.1, 0.0, -0.1, 0.2, 0.1, 0.0, 0.5, -0.5])
    res = sim.rollout(x0, U)
    assert not res.diverged and len(res.t) == n + 1
    X_ref = ref.rollout(x0, U)
    assert _rotation(res.q_native).min(axis=0)[2, 2] < -0.9                  # it turned upside down
    ERRORS[f"freeflyer rollout {integrator}: C vs Pinocchio reference"] = assert_rel(res.x, X_ref, what=integrator)


def test_energy_and_momentum_are_conserved(ff_robot):
    """No gravity, no inputs, no joint limits: tumbling through every attitude, the arm swinging, 10 s at 1 ms;
    the same motion on the Euler root (which must keep pitch below 90 deg) drifts as little."""
    drifts = {}
    x_e0 = np.zeros(22)
    x_e0[3:8] = [0.2, 0.1, 0.2, -0.5, 0.6]
    x_e0[8:16] = [0.5, -0.3, 0.2, 0.0, 0.0, 3.0, 2.0, 2.0]   # the Euler plant's test: a roll, pitch below 30 deg
    for root, omega in (("euler", None), ("freeflyer", None), ("freeflyer", [2.0, 2.5, -1.5])):
        robot = uar_pin.load_robot(root=root)
        sim = Simulator(robot, PlantOptions(gravity=False, joint_limits=False))
        x0 = sim.plant.state(x_e0[0:8], x_e0[8:16], thrust=np.zeros(6))
        if omega is not None:                                   # a tumble about all three axes
            x0[sim.plant.layout.state["v"]][3:6] = omega
        n = 10_000
        res = sim.rollout(x0, sim.inputs(n, payload_mass=0.3))
        assert not res.diverged
        model = uar_pin.load_robot(root=root, payload_mass=0.3).model
        data = model.createData()
        energy, momentum = [], []
        for k in range(0, n + 1, 100):
            q, v = res.q_native[k], res.v_native[k]
            energy.append(pin.computeKineticEnergy(model, data, q, v))
            momentum.append(pin.computeCentroidalMomentum(model, data, q, v).vector.copy())
        energy, momentum = np.array(energy), np.array(momentum)
        if omega is not None:
            assert np.abs(res.q[:, 4]).max() > np.radians(80)      # it went through (near) pitch +-90 deg
        name = f"{root}{'' if omega is None else ' tumbling'}"
        drifts[name] = (np.abs(energy - energy[0]).max() / energy[0],
                        np.abs(momentum - momentum[0]).max() / np.abs(momentum[0]).max())
        ERRORS[f"{name} rk4 10 s: energy drift (relative)"] = drifts[name][0]
        ERRORS[f"{name} rk4 10 s: momentum drift (relative)"] = drifts[name][1]
    for name, (drift_e, drift_h) in drifts.items():
        assert drift_e < 1e-6 and drift_h < 1e-6, (name, drift_e, drift_h)


def _busy_reference(loop, n):
    """Steps on x, z, yaw, both joints and y, a joint disturbance, wind and a grasp: the arm moving, a payload."""
    t = np.arange(n) * loop.dt
    ref = np.tile([0, 0, 1.0, 0, 0, 0, 0, 0], (n, 1))
    ref[t >= 0.5, 0] = 0.5
    ref[t >= 1.0, 2] = 1.5
    ref[t >= 1.5, 3] = 0.4
    ref[t >= 2.0, 6] = -0.6
    ref[t >= 2.5, 7] = 0.5
    ref[t >= 3.0, 1] = -0.4
    tau = np.zeros((n, 8))
    tau[(t >= 1.2) & (t < 2.2), 6:8] = [0.05, -0.03]   # on the joints: the same coordinates on both roots
    return loop.inputs(n, reference=ref, tau_D=tau, wind=[0.4, -0.3, 0.1], payload_mass=np.where(t > 2.8, 0.3, 0.0))


def test_closed_loop_gives_the_same_euler_trajectory_on_both_roots(loops):
    """5 s at 1 ms, away from the singularity: Euler view of the free-flyer vs the Euler root, 1e-9 on q."""
    n = 5000
    res = {}
    for root, loop in loops.items():
        g = default_gains(loop.plant.robot, "ladrc")
        x0 = loop.initial_state(g, q0=[0.1, -0.1, 1.0, 0.05, 0.02, -0.03, -0.2, 0.1])
        res[root] = loop.run(x0, _busy_reference(loops["euler"], n), g)
        assert not res[root].diverged
    a, b = res["euler"], res["freeflyer"]
    assert b.q.shape == a.q.shape == (n + 1, 8) and b.q_native.shape == (n + 1, 9)
    np.testing.assert_allclose(np.linalg.norm(b.q_native[:, 3:7], axis=1), 1.0, rtol=0, atol=1e-14)
    assert np.ptp(a.q, axis=0).min() > 0.2                             # every coordinate moved
    dq, dv = np.abs(a.q - b.q).max(), np.abs(a.v - b.v).max()
    ERRORS["closed loop 5 s: Euler root vs free-flyer, q (m, rad)"] = dq
    ERRORS["closed loop 5 s: Euler root vs free-flyer, dq/dt"] = dv
    assert dq < 1e-9 and dv < 1e-8, (dq, dv)
    np.testing.assert_allclose(b.thrust_cmd, a.thrust_cmd, rtol=0, atol=1e-6)   # N


def test_a_60_degree_bank_is_held(loops):
    """A smooth ramp to 60 deg of roll, held 2.5 s (attitude references, no position hold)."""
    loop = loops["freeflyer"]
    g = default_gains(loop.plant.robot, "ladrc")
    n = 4000
    t = np.arange(n) * loop.dt
    ramp = np.clip(t - 0.5, 0.0, 1.0)
    ref = np.tile([0, 0, 1.0, 0, 0, 0, 0, 0], (n, 1))
    ref[:, 5] = np.radians(60) * (ramp - np.sin(2 * np.pi * ramp) / (2 * np.pi))
    res = loop.run(loop.initial_state(g), loop.inputs(n, reference=ref, horizontal=0.0), g)
    assert not res.diverged
    roll = np.degrees(res.q[-1000:, 5])
    assert np.abs(roll - 60.0).max() < 0.01                             # deg, over the last second
    assert abs(res.q[-1, 2] - 1.0) < 0.05                               # m: the height held
    R = _rotation(res.q_native[-1:])[0]
    assert R[2, 2] == pytest.approx(0.5, abs=1e-3)                      # the body z axis at 60 deg from vertical


@pytest.mark.parametrize("axis, torque", [(1, 4.0), (2, 3.4)], ids=["roll", "pitch"])
def test_a_flip_in_open_loop(ff_sim, axis, torque):
    """A torque pulse turns the robot over by ~2 pi about a body axis and a second one stops it: the free-flyer
    runs through; the Euler root's guard stops a pitch flip at its 85 deg limit (a roll flip is not singular
    in ZYX, and there the two roots agree)."""
    n = 1500
    t = ff_sim.times(n)
    mixer_inv = np.linalg.pinv(ff_sim.plant.robot.rotors.mixer)
    pulse = np.zeros((n, 4))
    pulse[t < 0.2, axis] = torque                                       # N m about body x (roll) or y (pitch)
    pulse[(t >= 0.7) & (t < 0.9), axis] = -torque
    thrust = ff_sim.plant.hover_thrust() + pulse @ mixer_inv.T
    assert thrust.min() > 0.0 and thrust.max() < 15.0                   # within the rotors' limits
    res = ff_sim.rollout(ff_sim.plant.hover_state(5.0), ff_sim.inputs(n, thrust_cmd=thrust))
    assert not res.diverged
    turned = np.degrees(np.sum(res.v_native[:-1, 2 + axis]) * ff_sim.dt)
    assert 330.0 < turned < 400.0                                       # deg about the body axis
    assert _rotation(res.q_native).min(axis=0)[2, 2] < -0.999           # upside down on the way
    np.testing.assert_allclose(np.linalg.norm(res.q_native[:, 3:7], axis=1), 1.0, rtol=0, atol=1e-14)

    euler = Simulator(uar_pin.load_robot())
    res_e = euler.rollout(euler.plant.hover_state(5.0), euler.inputs(n, thrust_cmd=thrust))
    if axis == 2:
        assert res_e.diverged and abs(np.degrees(res_e.divergence_state[4])) >= euler.options.max_pitch_deg
        assert np.degrees(np.abs(res.q[:, 4]).max()) > 89.0             # the free-flyer went through 90 deg
    else:
        assert not res_e.diverged
        # spinning at ~9 rad/s (omega h ~ 0.01) the two integrators part by more than in the closed loop: 1e-8
        dp = np.abs(res.q[:, 0:3] - res_e.q[:, 0:3]).max()                                          # m
        droll = np.abs(np.unwrap(res.q[:, 5]) - res_e.q[:, 5]).max()                                 # rad
        ERRORS["roll flip 1.5 s: Euler root vs free-flyer, position (m)"] = dp
        ERRORS["roll flip 1.5 s: Euler root vs free-flyer, roll (rad)"] = droll
        assert dp < 1e-8 and droll < 1e-8, (dp, droll)
