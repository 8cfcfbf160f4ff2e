"""Compiled rollouts: equal to the NumPy/Pinocchio reference, conservative, guarded, cached, batched."""

from __future__ import annotations

import subprocess

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import uar_pin
from uar_pin.sim import compile as uc
from uar_pin.sim.plant import PlantOptions
from uar_pin.sim.reference_plant import ReferencePlant
from uar_pin.sim.rollout import CompiledRollout, DivergenceError, Simulator, payload_schedule

from conftest import assert_rel

ERRORS: dict[str, float] = {}


def _excited_inputs(sim, n, rng):
    """Thrusts around hover with a roll/pitch wobble, arm torques, tau_D, wind and a grasp/release."""
    t = sim.times(n)
    hover = sim.plant.hover_thrust(0.3)
    thrust = hover + 0.4 * np.sin(2 * np.pi * np.outer(t, rng.uniform(0.5, 2.0, 6)))
    return sim.inputs(
        n, thrust_cmd=thrust, arm_torque=0.05 * np.sin(2 * np.pi * np.outer(t, [0.7, 1.3])),
        tau_D=np.broadcast_to(rng.normal(0, 0.02, 8), (n, 8)), wind=[0.3, -0.2, 0.0],
        payload_mass=payload_schedule(t, 0.3, grasp_time=0.3 * n * sim.dt, release_time=0.7 * n * sim.dt),
        mass_scale=1.1, inertia_scale=0.8)


@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit_euler"])
def test_generated_c_matches_pinocchio_reference(simulator, integrator, rng):
    """Same steps, same inputs: generated C vs a Python loop over pin.aba, relative 1e-9."""
    sim = simulator if integrator == "rk4" else Simulator(uar_pin.load_robot(), PlantOptions(integrator=integrator))
    ref = ReferencePlant(sim.plant.robot, sim.options)
    n = 1500
    U = _excited_inputs(sim, n, rng)
    x0 = sim.plant.hover_state(1.0)
    x0[6:8] = [-0.4, 0.3]
    res = sim.rollout(x0, U)
    assert not res.diverged and len(res.t) == n + 1
    X_ref = ref.rollout(x0, U)
    assert np.abs(res.q[-1] - x0[:8]).max() > 0.01  # it moved
    ERRORS[f"rollout {integrator}: C vs Pinocchio reference"] = assert_rel(res.x, X_ref, what=integrator)


def test_energy_and_momentum_are_conserved():
    """No gravity, no inputs, no joint limits: a tumbling, arm-swinging robot over 10 s at 1 ms."""
    robot = uar_pin.load_robot()
    sim = Simulator(robot, PlantOptions(gravity=False, joint_limits=False))
    n = 10_000
    x0 = np.zeros(22)
    x0[3:8] = [0.2, 0.1, 0.2, -0.5, 0.6]
    # m/s and rad/s: rolling over and over (about 5 turns in 10 s; ZYX keeps pitch below 30 deg) with the arm swinging
    x0[8:16] = [0.5, -0.3, 0.2, 0.0, 0.0, 3.0, 2.0, 2.0]
    res = sim.rollout(x0, sim.inputs(n, payload_mass=0.3))
    assert not res.diverged
    model = uar_pin.load_robot(payload_mass=0.3).model
    data = model.createData()
    samples = range(0, n + 1, 100)
    energy, momentum = [], []
    for k in samples:
        q, v = res.q[k], res.v[k]
        energy.append(pin.computeKineticEnergy(model, data, q, v))
        momentum.append(pin.computeCentroidalMomentum(model, data, q, v).vector.copy())
    energy, momentum = np.array(energy), np.array(momentum)
    assert abs(res.q[-1, 5] - x0[5]) > 4 * np.pi and np.ptp(res.q[:, 6]) > 1.0  # it tumbled and swung
    drift_e = np.abs(energy - energy[0]).max() / energy[0]
    drift_h = np.abs(momentum - momentum[0]).max() / np.abs(momentum[0]).max()
    ERRORS["rollout rk4 10 s: energy drift (relative)"] = drift_e
    ERRORS["rollout rk4 10 s: momentum drift (relative)"] = drift_h
    assert drift_e < 1e-6 and drift_h < 1e-6


def test_nan_input_stops_the_rollout(simulator):
    n = 2000
    U = simulator.inputs(n, thrust_cmd=simulator.plant.hover_thrust())
    U[1200, 8] = np.nan
    res = simulator.rollout(simulator.plant.hover_state(1.0), U)
    assert res.diverged
    assert res.divergence_time == pytest.approx(1.201, abs=1e-12)
    assert len(res.t) == 1201 and np.all(np.isfinite(res.x))        # what was computed is kept
    assert np.isnan(res.divergence_state).any()
    X, bad = simulator.engine.run(simulator.plant.hover_state(1.0), U)        # the rows after the failed state: NaN
    assert bad == 1201 and np.isfinite(X[:bad]).all() and np.isnan(X[bad + 1:]).all()
    with pytest.raises(DivergenceError, match=r"diverged at t = 1\.2010 s") as info:
        res.raise_if_diverged()
    assert info.value.result is res


def test_leaving_physical_bounds_stops_the_rollout(simulator):
    n = 4000
    U = simulator.inputs(n, thrust_cmd=[15.0, 0.0, 0.0, 15.0, 15.0, 15.0])   # pitches over
    res = simulator.rollout(simulator.plant.hover_state(1.0), U)
    assert res.diverged and res.divergence_time < 4.0
    tilt = np.radians(simulator.options.max_pitch_deg)
    bad = res.divergence_state
    assert abs(bad[4]) >= tilt or np.abs(bad[11:16]).max() >= simulator.options.max_rate
    assert np.abs(res.q[:, 4]).max() < tilt


def test_batch_equals_single_runs(simulator, rng):
    n, b = 700, 6
    X0 = np.tile(simulator.plant.hover_state(1.0), (b, 1))
    X0[:, 6] = rng.uniform(-0.8, 0.0, b)
    U = np.stack([_excited_inputs(simulator, n, rng) for _ in range(b)])
    U[3, 100, 9] = np.inf                                   # one of them diverges
    batch = simulator.rollout_batch(X0, U)
    for i in range(b):
        single = simulator.rollout(X0[i], U[i])
        np.testing.assert_array_equal(batch[i].x, single.x)
        assert batch[i].diverged == single.diverged == (i == 3)


def _cased_step():
    """A step of three cases picked by a counter x[1] (0, 1, 2, then 3 and more: out of range, the last), the
    first two MX-only (a linear solve, which has no SX form), the last SX; and its NumPy reference."""
    x, w, p = ca.MX.sym("x", 2), ca.MX.sym("w", 1), ca.MX.sym("p", 1)
    A = ca.vertcat(ca.horzcat(2.0, 0.5), ca.horzcat(0.25, 4.0))
    cases = [ca.Function("c0", [x, w, p], [ca.vertcat(ca.solve(A, ca.vertcat(x[0] + w, p), "qr")[0], x[1] + 1)]),
             ca.Function("c1", [x, w, p], [ca.vertcat(x[0] * p + w, x[1] + 1)])]
    xs, ws, ps = ca.SX.sym("x", 2), ca.SX.sym("w", 1), ca.SX.sym("p", 1)
    cases.append(ca.Function("c2", [xs, ws, ps], [ca.vertcat(ca.sin(xs[0]) - ws, xs[1] + 1)]))
    case_of = ca.Function("case_of", [x], [x[1]])
    switch = ca.Function.conditional("switch", cases[:2], cases[2])
    step = ca.Function("step", [x, w, p], [switch(x[1], x, w, p)])
    bounds = ca.Function("ok", [x], [ca.if_else(ca.fabs(x[0]) < 1e3, 1.0, 0.0)])

    def reference(x0, W, p0):
        X = [np.array(x0, dtype=float)]
        for wk in W[:, 0]:
            a, k = X[-1]
            if k == 0:
                a = np.linalg.solve(np.array([[2.0, 0.5], [0.25, 4.0]]), [a + wk, p0])[0]
            elif k == 1:
                a = a * p0 + wk
            else:
                a = np.sin(a) - wk
            X.append(np.array([a, k + 1]))
        return np.array(X)
    return step, cases, case_of, bounds, reference


def test_scalar_driver_runs_the_case_the_selector_picks():
    """The C driver calls ``case_of`` and the case it names (out of range: the last), each case compiled as SX or,
    when it has no SX form, as MX: the states of the step's CasADi switch evaluated by CasADi, and of NumPy, to
    rounding (1e-14 relative: the compiled sine is trig.h.in's, within 2 ulp of the C library's)."""
    step, cases, case_of, bounds, reference = _cased_step()
    engine = CompiledRollout(step, bounds, "uar_test_scalar_cases", cases=cases, case_of=case_of, lanes=False)
    W = np.linspace(-0.3, 0.4, 6)[:, None]
    for x0 in ([0.7, 0.0], [0.7, 1.0], [0.7, 2.0], [0.7, 5.0]):
        X, bad = engine.run(np.array(x0), W, np.array([1.5]))
        assert bad == -1
        np.testing.assert_allclose(X, reference(x0, W, 1.5), rtol=1e-14, atol=1e-15)
        via_casadi = [np.array(x0)]
        for wk in W:
            via_casadi.append(np.array(step(via_casadi[-1], wk, 1.5)).ravel())
        np.testing.assert_allclose(X, np.array(via_casadi), rtol=1e-14, atol=1e-15)


def test_second_build_does_not_recompile(simulator, monkeypatch):
    """The cache is keyed by the functions: building the same plant again never runs the compiler."""
    def no_compiler(*args, **kwargs):
        raise AssertionError(f"the compiler ran again: {args}")
    real_run = subprocess.run
    monkeypatch.setattr(uc.subprocess, "run", lambda cmd, *a, **k: (
        real_run(cmd, *a, **k) if "--version" in cmd else no_compiler(cmd)))
    again = Simulator(uar_pin.load_robot())
    assert again.engine.library == simulator.engine.library


def test_missing_compiler_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("UAR_PIN_CACHE", str(tmp_path))
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    with pytest.raises(uc.CompileError, match="no C compiler found .*apt-get install gcc"):
        Simulator(uar_pin.load_robot(), PlantOptions(dt=0.002))


def test_payload_schedule_and_inputs(simulator):
    t = np.arange(0, 40, 0.5)
    m = payload_schedule(t, 0.3, grasp_time=20, release_time=35)
    assert m[(t >= 20) & (t < 35)].tolist() == [0.3] * 30 and m[(t < 20) | (t >= 35)].max() == 0
    with pytest.raises(ValueError, match="release_time=10"):
        payload_schedule(t, 0.3, grasp_time=20, release_time=10)
    with pytest.raises(ValueError, match="input 'thrust': expected one of"):
        simulator.inputs(10, thrust=1.0)
    with pytest.raises(ValueError, match=r"input 'wind' has shape \(2,\)"):
        simulator.inputs(10, wind=[1.0, 2.0])
    with pytest.raises(ValueError, match="initial state holds NaN"):
        simulator.rollout(np.full(22, np.nan), simulator.inputs(10))
