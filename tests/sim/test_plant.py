"""The plant's generalized forces, joint limits, payload and options."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

import uar_pin
from uar_pin.sim.plant import INPUT_DEFAULTS, INPUT_INDEX, NU, Plant, PlantError, PlantOptions, paper_generalized_force
from uar_pin.control.allocation import allocator


@pytest.fixture(scope="module")
def plant():
    return Plant.build(uar_pin.load_robot())


def _u(**kw):
    u = np.zeros(NU)
    for k, v in INPUT_DEFAULTS.items():
        u[INPUT_INDEX[k]] = v
    for k, v in kw.items():
        u[INPUT_INDEX[k]] = v
    return u


def test_hover_is_an_equilibrium(plant):
    for mp in (0.0, 0.3):
        x = plant.hover_state(1.0, payload_mass=mp)
        xdot = np.asarray(plant.ode(x, _u(thrust_cmd=plant.hover_thrust(mp), payload_mass=mp))).ravel()
        np.testing.assert_allclose(xdot, 0.0, rtol=0, atol=1e-12)


def test_exact_actuation_agrees_with_eqs_21_22_to_first_order(plant, rng):
    """tau_exact - tau_Eq21 is O(angle^2): halving the tilt quarters the difference."""
    alloc = allocator(plant.robot)
    hover = plant.robot.total_mass * 9.81
    for _ in range(20):
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        w = np.array([hover, *rng.uniform(-0.5, 0.5, 3)])
        f, _ = alloc(w)
        arm = rng.uniform(-0.2, 0.2, 2)
        arm_angles = rng.uniform(-1.0, 0.1, 2)  # the arm's pose does not enter either map
        errors = []
        for eps in (0.02, 0.01, 0.005):
            q = np.zeros(8)
            q[3:6] = eps * direction   # yaw, pitch, roll of size eps
            q[6:8] = arm_angles
            x = np.concatenate([q, np.zeros(8), f])
            exact = np.asarray(plant.generalized_force(x, _u(thrust_cmd=f, arm_torque=arm))).ravel()
            approx = np.asarray(paper_generalized_force(q, w, arm)).ravel()
            errors.append(np.abs(exact - approx).max())
        assert errors[0] < 0.02 ** 2 * hover          # second-order small
        assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.05)
        assert errors[1] / errors[2] == pytest.approx(4.0, rel=0.05)


def test_inputs_enter_where_documented(plant):
    x = plant.hover_state(1.0)
    x[16:22] = 0.0
    tau = lambda **kw: np.asarray(plant.generalized_force(x, _u(**kw))).ravel()  # noqa: E731
    np.testing.assert_allclose(tau(wind=[1.0, -2.0, 0.5]), [1.0, -2.0, 0.5, 0, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(tau(tau_D=np.arange(8.0)), np.arange(8.0), atol=1e-15)
    np.testing.assert_allclose(tau(arm_torque=[0.3, -0.2]), [0, 0, 0, 0, 0, 0, 0.3, -0.2], atol=1e-15)


def test_joint_limits_push_back(plant):
    arm = plant.robot.params.arm
    x = plant.hover_state(1.0)
    x[16:22] = 0.0
    x[6] = arm.link1.upper + 0.1
    x[14] = 0.4
    tau = np.asarray(plant.generalized_force(x, _u())).ravel()
    assert tau[6] == pytest.approx(-arm.limit_stiffness * 0.1 - arm.limit_damping * 0.4, abs=1e-12)
    x[6], x[7] = arm.link1.lower - 0.2, arm.link2.lower + 0.1
    tau = np.asarray(plant.generalized_force(x, _u())).ravel()
    assert tau[6] == pytest.approx(arm.limit_stiffness * 0.2 - arm.limit_damping * 0.4, abs=1e-12)
    assert tau[7] == 0.0


def test_thrust_commands_are_clipped_and_lagged(plant):
    r = plant.robot.params.rotors
    x = plant.hover_state(1.0)
    xdot = np.asarray(plant.ode(x, _u(thrust_cmd=[100, -5, 7, 7, 7, 7]))).ravel()
    expected = (np.array([r.thrust_max, r.thrust_min, 7, 7, 7, 7]) - x[16:22]) / r.motor_time_constant
    np.testing.assert_allclose(xdot[16:22], expected, rtol=1e-14)


def test_bad_options_and_roots():
    with pytest.raises(PlantError, match="integrator='euler': expected one of"):
        PlantOptions(integrator="euler")
    with pytest.raises(PlantError, match="dt=0: expected a finite number > 0"):
        PlantOptions(dt=0)
    with pytest.raises(PlantError, match="max_pitch_deg=95"):
        PlantOptions(max_pitch_deg=95)
    # the free-flyer root is a plant now (tests/sim/test_freeflyer.py); a root it does not know is refused
    with pytest.raises(PlantError, match="root='quaternion': expected one of"):
        Plant.build(dataclasses.replace(uar_pin.load_robot(), root="quaternion"))


def test_plant_step_is_symbolic(plant):
    """The step is one CasADi definition: it differentiates (linearisation for analysis)."""
    x, u = ca.SX.sym("x", 22), ca.SX.sym("u", NU)
    A = ca.Function("A", [x, u], [ca.jacobian(plant.step(x, u), x)])
    x0 = plant.hover_state(1.0)
    Ak = np.asarray(A(x0, _u(thrust_cmd=plant.hover_thrust())))
    assert Ak.shape == (22, 22) and np.all(np.isfinite(Ak))
    np.testing.assert_allclose(Ak[0:8, 8:16], np.eye(8) * plant.options.dt, atol=1e-5)
