"""Dryden turbulence (MIL-F-8785C, low altitude): gust velocities as seeded input series for the closed loop.

The Dryden model gives the three gust components -- ``u`` along the mean wind, ``v`` across it (horizontal),
``w`` vertical -- as white noise through shaping filters whose one-sided power spectral densities (in the
temporal frequency ``omega``, rad/s, at airspeed ``V``) are (MIL-F-8785C, 3.7.2.2; MIL-HDBK-1797 writes the
same spectra with ``L_v`` and ``L_w`` halved)::

    Phi_u(omega) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u omega / V)^2)
    Phi_v(omega) = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v omega / V)^2) / (1 + (L_v omega / V)^2)^2

and ``Phi_w`` as ``Phi_v`` with ``sigma_w``, ``L_w``; each integrates to ``sigma^2`` over ``0 < omega < inf``.
Low altitude (10 ft < h < 1000 ft, ``h`` in feet), from the wind speed ``W20`` at 20 ft (6.1 m)::

    L_w = h,  L_u = L_v = h / (0.177 + 0.000823 h)^1.2            (ft)
    sigma_w = 0.1 W20,  sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4

with ``W20`` = 15 kt (light), 30 kt (moderate), 45 kt (severe) (MIL-F-8785C Fig. 10) and the mean wind at the
height ``h`` from the logarithmic profile ``W(h) = W20 ln(h / z0) / ln(20 / z0)``, ``z0 = 0.15`` ft
(MIL-F-8785C 3.7.2.1, "Category C" terminal flight). A hovering vehicle's airspeed is the mean wind:
``V = W(h)``; Taylor's frozen-turbulence hypothesis then turns the spatial scales into time constants
``tau = L / V``.

The shaping filters, driven by unit-intensity white noise, are ``G_u(s) = sigma_u sqrt(2 tau_u) /
(1 + tau_u s)`` and ``G_v(s) = sigma_v sqrt(tau_v) (1 + sqrt(3) tau_v s) / (1 + tau_v s)^2`` (so that
``Phi = |G|^2 / pi``). They are discretised **exactly** at the step ``dt``: the state ``x`` of
``dx/dt = A x + B eta`` sampled at ``t_k`` obeys ``x_{k+1} = e^{A dt} x_k + e_k`` with ``e_k`` Gaussian of
covariance ``Q = int_0^dt e^{A s} B B^T e^{A^T s} ds`` (Van Loan 1978), and ``y_k = C x_k``; the series start
from the stationary distribution, so their variance is ``sigma^2`` from the first sample on. The recursions
run as IIR filters (``scipy.signal.lfilter``), not a Python loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["INTENSITIES", "KNOT", "FT", "DrydenScales", "dryden_scales", "dryden_psd", "dryden_series"]

KNOT = 0.514444          # m/s per knot
FT = 0.3048              # m per foot
INTENSITIES = {"light": 15.0 * KNOT, "moderate": 30.0 * KNOT, "severe": 45.0 * KNOT}   # W20, m/s (MIL-F-8785C)
Z0_FT = 0.15             # ft, surface roughness of the mean-wind profile (MIL-F-8785C, Category C)
H_MIN_FT, H_MAX_FT = 10.0, 1000.0   # ft, where the low-altitude forms hold


@dataclass(frozen=True)
class DrydenScales:
    """Intensities (m/s), scale lengths (m) and the airspeed (m/s) of the low-altitude Dryden model."""

    sigma: tuple          # (sigma_u, sigma_v, sigma_w), m/s
    length: tuple         # (L_u, L_v, L_w), m
    airspeed: float       # V, m/s: the mean wind at the height

    @property
    def tau(self) -> tuple:
        """``L / V`` per component, s."""
        return tuple(L / self.airspeed for L in self.length)


def dryden_scales(w20: float, height: float) -> DrydenScales:
    """The low-altitude Dryden scales for the wind ``w20`` (m/s) at 20 ft and the height ``height`` (m).

    ``height`` must lie in the forms' range, 10 to 1000 ft (3.048 to 304.8 m); ``w20`` > 0.
    """
    h = height / FT
    if not (H_MIN_FT - 1e-9 <= h <= H_MAX_FT + 1e-9):
        raise ValueError(f"height = {height!r} m: expected {H_MIN_FT * FT:.4g} to {H_MAX_FT * FT:.4g} m "
                         "(the low-altitude Dryden forms)")
    if not w20 > 0:
        raise ValueError(f"w20 = {w20!r} m/s: expected > 0")
    a = 0.177 + 0.000823 * h
    sigma_w = 0.1 * w20
    sigma_uv = sigma_w / a ** 0.4
    L_uv = h / a ** 1.2 * FT
    airspeed = w20 * math.log(h / Z0_FT) / math.log(20.0 / Z0_FT)
    return DrydenScales((sigma_uv, sigma_uv, sigma_w), (L_uv, L_uv, h * FT), airspeed)


def dryden_psd(omega, sigma: float, length: float, airspeed: float, component: str) -> np.ndarray:
    """The one-sided PSD ``Phi(omega)`` ((m/s)^2 / (rad/s)) of component ``"u"``, ``"v"`` or ``"w"``."""
    omega = np.asarray(omega, dtype=float)
    r = (length * omega / airspeed) ** 2
    if component == "u":
        return sigma ** 2 * 2 * length / (math.pi * airspeed) / (1 + r)
    return sigma ** 2 * length / (math.pi * airspeed) * (1 + 3 * r) / (1 + r) ** 2


def _shaping(sigma: float, tau: float, component: str):
    """``(A, B, C)`` of the shaping filter of one component (module docstring)."""
    if component == "u":
        return np.array([[-1.0 / tau]]), np.array([[1.0]]), np.array([[sigma * math.sqrt(2 * tau) / tau]])
    k = sigma * math.sqrt(tau)
    A = np.array([[0.0, 1.0], [-1.0 / tau ** 2, -2.0 / tau]])
    return A, np.array([[0.0], [1.0]]), np.array([[k / tau ** 2, k * math.sqrt(3.0) / tau]])


def _exact_discrete(A, B, dt: float):
    """``(Phi, Q)``: ``e^{A dt}`` and the covariance of the noise a unit-intensity input adds over ``dt``."""
    from scipy.linalg import expm

    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = -A, B @ B.T, A.T
    E = expm(M * dt)
    Phi = E[n:, n:].T
    return Phi, Phi @ E[:n, n:]


def _stationary(A, B):
    """Stationary state covariance ``P``: ``A P + P A^T + B B^T = 0``."""
    from scipy.linalg import solve_continuous_lyapunov

    return solve_continuous_lyapunov(A, -B @ B.T)


def _root(S):
    """``L`` with ``L L^T = S`` for a symmetric positive semi-definite ``S`` (eigen-decomposition: robust where
    ``S`` is nearly singular, as ``Q`` of a second-order filter is at small ``dt``)."""
    lam, V = np.linalg.eigh(0.5 * (S + S.T))
    return V * np.sqrt(np.clip(lam, 0.0, None))


def _component(n: int, dt: float, sigma: float, tau: float, component: str, rng) -> np.ndarray:
    from scipy.signal import lfilter

    A, B, C = _shaping(sigma, tau, component)
    Phi, Q = _exact_discrete(A, B, dt)
    P = _stationary(A, B)
    m = A.shape[0]
    Lq, Lp = _root(Q), _root(P)
    x0 = Lp @ rng.standard_normal(m)
    e = rng.standard_normal((n, m)) @ Lq.T                 # e_k, k = 0 .. n-1 (e_k drives x_{k+1})
    # x_k = Phi^k x0 + sum_{j<k} Phi^(k-1-j) e_j: per state coordinate an IIR filter of the driving terms
    X = np.empty((n, m))
    X[0] = x0
    drive = np.vstack([x0[None, :], e[:-1]])               # x_k = Phi x_{k-1} + drive_k, drive_0 = x0
    if m == 1:
        X[:, 0] = lfilter([1.0], [1.0, -Phi[0, 0]], drive[:, 0])
    else:
        # 2 x 2: x_k = Phi x_{k-1} + d_k  <=>  (I - Phi z^-1) x = d; x = adj(I - Phi z^-1) d / det(I - Phi z^-1)
        det = [1.0, -np.trace(Phi), np.linalg.det(Phi)]
        a, b, c, d = Phi[0, 0], Phi[0, 1], Phi[1, 0], Phi[1, 1]
        X[:, 0] = lfilter([1.0, -d], det, drive[:, 0]) + lfilter([0.0, b], det, drive[:, 1])
        X[:, 1] = lfilter([0.0, c], det, drive[:, 0]) + lfilter([1.0, -a], det, drive[:, 1])
    return X @ C[0]


def dryden_series(n: int, dt: float, scales: DrydenScales, rng: np.random.Generator) -> np.ndarray:
    """Gust velocities ``(n, 3)`` (m/s): ``u`` (along the mean wind), ``v`` (across), ``w`` (vertical) at
    ``t = k dt``, stationary from the first sample, drawn from ``rng``."""
    return np.column_stack([_component(n, dt, s, t, c, rng)
                            for s, t, c in zip(scales.sigma, scales.tau, ("u", "v", "w"))])
