"""Compiled rollouts: equal to the NumPy/Pinocchio reference, conservative, guarded, cached, batched."""

from __future__ import annotations

import subprocess

import numpy as np
import pinocchio as pin
import pytest

import uar_pin
from uar_pin.sim import compile as uc
from uar_pin.sim.plant import PlantOptions
from uar_pin.sim.reference_plant import ReferencePlant
from uar_pin.sim.rollout import DivergenceError, Simulator, payload_schedule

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
