"""LESO (Eqs. 25-31, 35-36), stability (Section 4.1, corrected Eq. 40), gains files."""

from __future__ import annotations

import numpy as np
import pytest

import uar_pin
from uar_pin.control import CHANNELS, GainsError, default_gains, load_gains
from uar_pin.control.cascade import CascadeOptions
from uar_pin.control.gains import PidGains
from uar_pin.control.leso import A, C, discrete_gain, discrete_model, observer_gain
from uar_pin.control.stability import continuous_poles, discrete_poles, max_stable_wo_h


def test_eq36_error_matrix_corrected(rng):
    for _ in range(20):
        wo = rng.uniform(1, 200)
        Ae = A - observer_gain(wo).reshape(3, 1) @ C
        np.testing.assert_allclose(Ae[:, 0], [-3 * wo, -3 * wo ** 2, -wo ** 3], rtol=1e-14)
        np.testing.assert_allclose(np.poly(Ae), np.poly([-wo] * 3), rtol=1e-9)   # (s + wo)^3


def test_discrete_observer_poles_at_exp_minus_wo_h(rng):
    """(I - Lc C) Phi has the triple eigenvalue exp(-wo h) for any wo h (the discrete image of -wo)."""
    for _ in range(50):
        wo, h = rng.uniform(1, 300), rng.uniform(1e-4, 2e-2)
        Phi, _ = discrete_model(1.0, h)
        E = (np.eye(3) - discrete_gain(wo, h).reshape(3, 1) @ C) @ Phi
        np.testing.assert_allclose(np.poly(E), np.poly([np.exp(-wo * h)] * 3), rtol=0, atol=1e-12)


def test_continuous_poles_are_minus_wc_double_and_minus_wo_triple(rng):
    """Corrected Eq. 40; a triple root is computed to ~eps^(1/3), hence the stated 1e-4 relative tolerance."""
    for _ in range(20):
        wc = rng.uniform(1, 30)
        wo, b0 = wc * rng.uniform(3, 20), rng.uniform(0.1, 100)
        ev = np.sort_complex(continuous_poles(wo, wc, b0))
        np.testing.assert_allclose(ev[:3].real, -wo, rtol=1e-4)
        np.testing.assert_allclose(ev[3:].real, -wc, rtol=1e-4)
        np.testing.assert_allclose(ev.imag, 0, atol=1e-4 * wo)


def test_default_gains_are_stable_at_their_rates():
    robot = uar_pin.load_robot()
    options = CascadeOptions()
    for kind in ("ladrc",):
        g = default_gains(robot, kind)
        for c in CHANNELS:
            ch = g.channels[c]
            ev = discrete_poles(ch.wo, ch.wc, ch.b0, options.period(c))
            assert np.abs(ev).max() < 1.0, (c, np.abs(ev))


def test_zoh_observer_stays_stable_where_forward_euler_fails():
    woh = 1.5
    assert np.abs(discrete_poles(woh, 0.1 * woh, 1.0, 1.0, discretization="euler")).max() > 1.0
    assert np.abs(discrete_poles(woh, 0.1 * woh, 1.0, 1.0, discretization="zoh")).max() < 1.0
    euler = max_stable_wo_h(0.1, discretization="euler")
    zoh = max_stable_wo_h(0.1, discretization="zoh")
    assert 0.8 < euler < 1.0 < 5.0 < zoh
    # model mismatch shrinks the margin but does not remove it
    assert 1.0 < max_stable_wo_h(0.1, b_ratio=2.0) < zoh


def test_pid_poles_at_minus_wc():
    """kp, ki, kd from the bandwidth place the ideal PID loop's poles of y'' = b0 u at (s + wc)^3."""
    for wc, b0 in ((3.0, 0.2), (10.0, 14.0)):
        g = PidGains.from_bandwidth(wc, b0)
        poly = [1.0, b0 * g.kd, b0 * g.kp, b0 * g.ki]
        np.testing.assert_allclose(np.roots(poly).real, -wc, rtol=1e-4)


def test_gains_file_round_trip_and_errors(tmp_path):
    robot = uar_pin.load_robot()
    for kind in ("ladrc", "pid", "geometric"):
        g = default_gains(robot, kind)
        path = tmp_path / f"{kind}.toml"
        path.write_text(g.to_toml())
        back = load_gains(path, robot)
        np.testing.assert_array_equal(back.matrix(), g.matrix())
    bad = tmp_path / "bad.toml"
    for text, message in (
        ('kind = "lqr"\n', r"kind = 'lqr': expected 'ladrc' or 'pid' or 'geometric'"),
        ('kind = "ladrc"\n[rol]\nwo = 1.0\n', r"\[rol\]: unknown channel"),
        ('kind = "ladrc"\n[roll]\nwo = -5.0\n', r"\[roll\] wo = -5.0: expected a finite number > 0"),
        ('kind = "ladrc"\n[roll]\nkp = 5.0\n', r"\[roll\] kp = 5.0: unknown key for ladrc"),
        ('kind = "pid"\n[z]\nkp = "big"\n', r"\[z\] kp = 'big': expected a finite number > 0"),
        ("kind = [", "not valid TOML"),
    ):
        bad.write_text(text)
        with pytest.raises(GainsError, match=message) as info:
            load_gains(bad, robot)
        assert str(info.value).startswith(str(bad))
    with pytest.raises(GainsError, match="cannot read the gains file"):
        load_gains(tmp_path / "missing.toml", robot)
