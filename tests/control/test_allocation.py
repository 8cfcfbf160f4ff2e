"""Mixer (Eq. 20) from the URDF's rotor frames, its inverse, and the saturation rule."""

from __future__ import annotations

import numpy as np
import pytest

import uar_pin
from uar_pin.control.allocation import allocator
from uar_pin.robot.rotors import eq20_mixer


@pytest.fixture(scope="module")
def alloc():
    return allocator(uar_pin.load_robot())


def test_mixer_from_rotor_frames_is_eq20(alloc):
    p = uar_pin.default_params().rotors
    np.testing.assert_allclose(alloc.B, eq20_mixer(p.arm_length, p.drag_to_thrust), rtol=0, atol=1e-15)


def test_feasible_wrench_is_met_exactly(alloc, rng):
    hover = uar_pin.load_robot().total_mass * 9.81
    for _ in range(200):
        w = np.array([hover * rng.uniform(0.6, 1.4), *rng.uniform(-1.0, 1.0, 2), rng.uniform(-0.2, 0.2)])
        f, saturated = alloc(w)
        assert not saturated
        np.testing.assert_allclose(alloc.B @ f, w, rtol=0, atol=1e-12)
        assert np.all(f >= alloc.f_min) and np.all(f <= alloc.f_max)


def test_yaw_is_sacrificed_first(alloc):
    hover = uar_pin.load_robot().total_mass * 9.81
    w = np.array([hover, 0.8, -0.5, 3.0])           # 3 N m of yaw cannot be had at hover thrust
    f, saturated = alloc(w)
    achieved = alloc.B @ f
    assert saturated
    np.testing.assert_allclose(achieved[:3], w[:3], rtol=0, atol=1e-12)   # thrust, roll, pitch kept
    assert 0.0 < achieved[3] < w[3]                                        # yaw reduced, same sign
    assert np.any(np.isclose(f, alloc.f_min)) or np.any(np.isclose(f, alloc.f_max))


def test_thrust_gives_way_to_roll_and_pitch(alloc):
    w = np.array([6 * 14.0, 2.5, 0.0, 0.0])         # near full thrust plus a large roll torque
    f, saturated = alloc(w)
    achieved = alloc.B @ f
    assert saturated
    np.testing.assert_allclose(achieved[1:3], w[1:3], rtol=0, atol=1e-12)  # roll and pitch kept
    assert achieved[0] < w[0]                                              # thrust lowered
    assert f.max() == pytest.approx(alloc.f_max, abs=1e-12)


def test_roll_pitch_scaled_only_when_impossible(alloc):
    w = np.array([6 * 7.0, 20.0, 10.0, 0.0])        # far more roll/pitch than the rotors can make
    f, saturated = alloc(w)
    achieved = alloc.B @ f
    assert saturated
    ratio = achieved[1:3] / w[1:3]
    assert ratio[0] == pytest.approx(ratio[1], rel=1e-12) and 0 < ratio[0] < 1   # direction kept
    assert f.min() == pytest.approx(alloc.f_min, abs=1e-12) and f.max() == pytest.approx(alloc.f_max, abs=1e-12)


def test_limits_always_hold(alloc, rng):
    F = alloc.function.map(2000)
    W = np.vstack([rng.uniform(-20, 120, 2000), rng.uniform(-8, 8, (2, 2000)), rng.uniform(-4, 4, 2000)])
    f, sat = (np.asarray(x) for x in F(W))
    assert np.all(f >= alloc.f_min - 1e-12) and np.all(f <= alloc.f_max + 1e-12)
    assert np.all(np.isfinite(f))
    assert 0 < sat.mean() < 1
