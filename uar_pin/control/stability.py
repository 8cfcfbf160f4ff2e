"""Stability of one LADRC channel (Section 4.1): continuous and sampled closed-loop poles.

The channel is the double integrator ``y'' = b u`` controlled through the LESO
and the law of Eqs. 32-33 designed for ``b0``. With ``b = b0`` the
separation principle gives the corrected Eq. 40: the poles are the roots of
``s^2 + lambda2 s + lambda1 = (s + wc)^2`` and of ``(s + wo)^3`` (the paper
prints ``s^2 + lambda1 s + lambda2`` and a garbled cubic).

Sampled at period ``h`` with the ZOH plant and the current-estimator LESO of
:mod:`uar_pin.control.leso`, the observer poles sit at ``exp(-wo h)`` for any
``wo h``; the loop's limit is then the controller's sampling (``wc h`` of
order 1). The forward-Euler observer ``z+ = z + h (A z + B u + L (y - z1))``
loses the loop already at ``wo h`` = 0.93, 0.84, 0.66 for ``wc/wo`` = 0.1,
0.2, 0.5, against 10, 5 and 2 for the ZOH current estimator
(:func:`max_stable_wo_h`, measured; tested).

**With the motor lag** (:func:`lag_discrete_matrix`): the input reaches the
channel through a first-order lag ``w' = (u - w)/tau``, discretised exactly
(ZOH, matrix exponential). The paper's observer is told ``u``; with
``CascadeOptions.observer_lag`` it is told the period average of a model of
the lag, ``u + (w_hat - u)(tau/h)(1 - a)`` with ``w_hat+ = a w_hat + (1 - a) u``,
``a = exp(-h/tau)`` -- the same update the cascade runs per rotor. On the
paper's roll channel (wo 100, wc 10 rad/s, h 2 ms, tau 30 ms) the unaware
loop has a pole pair at 5.3 Hz with damping 0.04 -- the frequency the
simulated loop rings at under a torque step; the lag-aware loop's pairs sit at
3.5 Hz (damping 0.59) and 15 Hz (0.99) (tested).
"""

from __future__ import annotations

import numpy as np

from scipy.linalg import expm

from .leso import A, B, C, discrete_gain, observer_gain

__all__ = ["continuous_matrix", "continuous_poles", "discrete_matrix", "discrete_poles", "max_stable_wo_h",
           "lag_discrete_matrix", "lag_discrete_poles", "lag_model", "oscillatory_modes"]


def continuous_matrix(wo: float, wc: float, b0: float, b: float | None = None) -> np.ndarray:
    """5x5 closed loop of plant ``[y, y']`` and observer ``z`` (Eq. 39 without the exogenous ``f``)."""
    b = b0 if b is None else b
    K = -np.array([wc ** 2, 2 * wc, 1.0]) / b0          # u = K z (r = 0), Eqs. 32-33 / 37-38
    L = observer_gain(wo).reshape(3, 1)
    top = np.hstack([np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [b]]) @ K[None, :]])
    Cp = np.array([[1.0, 0.0]])
    bottom = np.hstack([L @ Cp, A - L @ C + B(b0) @ K[None, :]])
    return np.vstack([top, bottom])


def continuous_poles(wo: float, wc: float, b0: float, b: float | None = None) -> np.ndarray:
    """Closed-loop eigenvalues (5,), sorted by real part; ``-wc`` (double) and ``-wo`` (triple) when ``b = b0``."""
    ev = np.linalg.eigvals(continuous_matrix(wo, wc, b0, b))
    return ev[np.argsort(ev.real)]


def discrete_matrix(wo: float, wc: float, b0: float, h: float, b: float | None = None,
                    discretization: str = "zoh") -> np.ndarray:
    """5x5 map of ``[y, y', z]`` over one sample of ``h`` (s).

    ``discretization``: ``"zoh"`` (this project's current estimator) or
    ``"euler"`` (the forward-Euler observer, for comparison).
    """
    b = b0 if b is None else b
    K = -np.array([wc ** 2, 2 * wc, 1.0]) / b0
    Phi_p = np.array([[1.0, h], [0.0, 1.0]])
    Gam_p = b * np.array([[h * h / 2], [h]])
    Cp = np.array([[1.0, 0.0]])
    Phi = np.array([[1.0, h, h * h / 2], [0.0, 1.0, h], [0.0, 0.0, 1.0]])
    Gam = b0 * np.array([[h * h / 2], [h], [0.0]])
    # plant: x+ = Phi_p x + Gam_p K z
    top = np.hstack([Phi_p, Gam_p @ K[None, :]])
    if discretization == "zoh":
        Lc = discrete_gain(wo, h).reshape(3, 1)
        # z+ = (I - Lc C)(Phi z + Gam K z) + Lc Cp x+
        pred = Phi + Gam @ K[None, :]
        bottom = np.hstack([Lc @ Cp @ Phi_p, (np.eye(3) - Lc @ C) @ pred + Lc @ Cp @ Gam_p @ K[None, :]])
    elif discretization == "euler":
        L = observer_gain(wo).reshape(3, 1)
        # z+ = z + h (A z + B0 K z + L (Cp x - C z))
        bottom = np.hstack([h * L @ Cp, np.eye(3) + h * (A + B(b0) @ K[None, :] - L @ C)])
    else:
        raise ValueError(f"discretization={discretization!r}: expected 'zoh' or 'euler'")
    return np.vstack([top, bottom])


def discrete_poles(wo: float, wc: float, b0: float, h: float, b: float | None = None,
                   discretization: str = "zoh") -> np.ndarray:
    """Eigenvalues (5,) of :func:`discrete_matrix`, sorted by modulus (stable when all are inside the unit circle)."""
    ev = np.linalg.eigvals(discrete_matrix(wo, wc, b0, h, b, discretization))
    return ev[np.argsort(np.abs(ev))]


def max_stable_wo_h(wc_over_wo: float, b_ratio: float = 1.0, discretization: str = "zoh",
                    limit: float = 20.0, resolution: float = 1e-4) -> float:
    """Largest ``wo h`` up to ``limit`` for which the sampled loop is stable.

    Parameters
    ----------
    wc_over_wo : float
        ``wc / wo`` held fixed while ``wo h`` grows.
    b_ratio : float
        True ``b`` over the design ``b0`` (1: nominal plant).
    discretization : {"zoh", "euler"}
    limit : float
        Returned when the loop is stable all the way up to it.
    resolution : float
        Bisection tolerance on ``wo h``.
    """
    def stable(woh: float) -> bool:
        ev = discrete_poles(woh, wc_over_wo * woh, 1.0, 1.0, b=b_ratio, discretization=discretization)
        return bool(np.all(np.abs(ev) < 1.0 - 1e-12))

    grid = np.linspace(limit / 2000, limit, 2000)
    bad = [g for g in grid if not stable(g)]
    if not bad:
        return float(limit)
    hi = bad[0]
    lo = max([g for g in grid if g < hi], default=0.0)
    if lo == 0.0 and not stable(hi / 2):
        return 0.0
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return float(lo)


def lag_model(tau: float, h: float) -> tuple[float, float]:
    """``(a, c)`` of a first-order lag of time constant ``tau`` (s) over a period ``h`` with its input held:
    the output goes from ``w`` to ``a w + (1 - a) u`` (``a = exp(-h/tau)``) and averages ``u + (w - u) c``
    (``c = (tau/h)(1 - a)``); ``tau = 0``: (0, 0), no lag."""
    if tau <= 0.0:
        return 0.0, 0.0
    a = float(np.exp(-h / tau))
    return a, tau / h * (1.0 - a)


def lag_discrete_matrix(wo: float, wc: float, b0: float, h: float, tau: float, b: float | None = None,
                        observer_tau: float | None = None) -> np.ndarray:
    """Map over one sample of ``h`` (s) of ``[y, y', w, z1, z2, z3, w_hat]``: the channel ``y'' = b w`` behind the
    lag ``w' = (u - w)/tau`` (s), exact ZOH, under the LESO + PD law with the ZOH current estimator.

    ``observer_tau``: None for the paper's observer (fed ``u``, and ``w_hat`` is an unused state kept at 0), else
    the lag the observer's model assumes (module docstring). The loop is stable when every eigenvalue is inside
    the unit circle.
    """
    b = b0 if b is None else b
    K = -np.array([wc ** 2, 2 * wc, 1.0]) / b0
    Ac = np.zeros((4, 4))                       # [y, y', w | u] continuous, u held
    Ac[0, 1], Ac[1, 2] = 1.0, b
    if tau > 0.0:
        Ac[2, 2], Ac[2, 3] = -1.0 / tau, 1.0 / tau
        E = expm(Ac * h)
        Phi_p, Gam_p = E[:3, :3], E[:3, 3:]
    else:                                       # no lag: w follows u at once (the plain ZOH double integrator)
        Phi_p = np.array([[1.0, h, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
        Gam_p = np.array([[b * h * h / 2], [b * h], [1.0]])
    Cp = np.array([[1.0, 0.0, 0.0]])
    Phi = np.array([[1.0, h, h * h / 2], [0.0, 1.0, h], [0.0, 0.0, 1.0]])
    Gam = b0 * np.array([[h * h / 2], [h], [0.0]])
    Lc = discrete_gain(wo, h).reshape(3, 1)
    n = 7
    Sx, Sz, Sw = np.eye(n)[0:3], np.eye(n)[3:6], np.eye(n)[6:7]   # selections of x, z, w_hat
    U = K[None, :] @ Sz                                              # u = K z
    if observer_tau is None:
        U_obs, W_next = U, np.zeros((1, n))
    else:
        a, c = lag_model(observer_tau, h)
        U_obs = (1.0 - c) * U + c * Sw
        W_next = a * Sw + (1.0 - a) * U
    X_next = Phi_p @ Sx + Gam_p @ U
    Z_next = (np.eye(3) - Lc @ C) @ (Phi @ Sz + Gam @ U_obs) + Lc @ Cp @ X_next
    return np.vstack([X_next, Z_next, W_next])


def lag_discrete_poles(wo: float, wc: float, b0: float, h: float, tau: float, b: float | None = None,
                       observer_tau: float | None = None) -> np.ndarray:
    """Eigenvalues (7,) of :func:`lag_discrete_matrix`, sorted by modulus."""
    ev = np.linalg.eigvals(lag_discrete_matrix(wo, wc, b0, h, tau, b, observer_tau))
    return ev[np.argsort(np.abs(ev))]


def oscillatory_modes(poles: np.ndarray, h: float) -> list[tuple[float, float]]:
    """``(frequency Hz, damping ratio)`` of each complex pole pair (upper half) of a sampled loop of period ``h``,
    through ``s = log(z)/h``; sorted by frequency."""
    out = []
    for z in poles:
        if z.imag > 1e-12 and abs(z) > 0.0:
            s = np.log(complex(z)) / h
            out.append((abs(s) / (2 * np.pi), -s.real / abs(s)))
    return sorted(out)
