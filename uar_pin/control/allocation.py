"""Rotor allocation: the inverse of the mixer (Eq. 20), with saturation.

The mixer (``robot.rotors.mixer``, :mod:`uar_pin.robot.rotors`) maps the rotor thrusts ``f`` (N) to the wrench the controller
commands, ``[F, tau_phi, tau_theta, tau_psi] = B f`` (N, N m, body axes): total
thrust along body z and the body torques about x (roll), y (pitch) and z
(yaw). It is built from the rotor frames of the URDF (positions ``r_i``,
thrust axes ``a_i``) and the drag-to-thrust ratio ``c = k_m/k_f`` (m), each
rotor contributing the body wrench

    force  f_i a_i,    torque  r_i x (f_i a_i) + s_i c f_i a_i

with ``s_i`` its spin sign; for the packaged robot ``B`` equals Eq. 20 exactly
(tested).

The inverse takes the minimum-norm solution ``f = B^+ w`` and, when it does
not fit in ``[f_min, f_max]``, saturates as a flight stack does, in order of
priority:

1. **roll and pitch** are kept: their differential thrusts are scaled down
   only when their spread alone exceeds ``f_max - f_min``;
2. **thrust** comes next: the collective is shifted (up or down) by the least
   amount that brings every rotor inside the limits with the roll/pitch part;
3. **yaw** is sacrificed first: its differential is scaled by the largest
   factor in [0, 1] that keeps every rotor inside the limits.

Any layout (:mod:`uar_pin.robot.rotors`): tilted thrust axes, coaxial pairs,
per-rotor limits (then the collective is shifted until every rotor is inside
its own limits, and the roll/pitch spread is scaled to the tightest rotor's
range). Only ``[F, tau]`` is commanded: the lateral force tilted rotors make
(their wrench's x and y rows) is not allocated -- at hover it cancels on a
symmetric tilted layout, and what is left is a force on the hub that the
position loop's observers estimate as a disturbance. A layout whose mixer
cannot make all four components is refused when the robot is loaded.

Every step is a CasADi expression, so the same allocation runs in Python, in
the generated C of the plant and controller, and in the embedded build.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..robot.model import Robot
from ..core.ops import clip, maximum, minimum, vmax, vmin

__all__ = ["Allocator", "allocator"]


@dataclass(frozen=True)
class Allocator:
    """Wrench -> rotor thrusts with the flight-stack saturation rule (module docstring).

    Attributes
    ----------
    B : ndarray (4, n)
        Mixer (Eq. 20 for the paper's robot): ``robot.rotors.mixer``.
    f_min, f_max : float or ndarray (n,)
        Per-rotor thrust limits, N: one value for every rotor, or one each.
    """

    B: np.ndarray
    f_min: float | np.ndarray
    f_max: float | np.ndarray

    @property
    def B_pinv(self) -> np.ndarray:
        """Minimum-norm inverse of the mixer, n x 4."""
        return np.linalg.pinv(self.B)

    def expression(self, w):
        """Thrusts (n) and a saturation flag (1 when any limit acted) for a wrench ``w`` (4), as CasADi expressions."""
        P = self.B_pinv
        w = ca.vertcat(*[w[k] for k in range(4)])
        f_T = ca.mtimes(ca.DM(P[:, [0]]), w[0])
        f_rp = ca.mtimes(ca.DM(P[:, [1, 2]]), w[1:3])
        f_y = ca.mtimes(ca.DM(P[:, [3]]), w[3])
        n = self.B.shape[1]
        uniform = np.ndim(self.f_min) == 0 and np.ndim(self.f_max) == 0
        lo = [float(v) for v in np.broadcast_to(self.f_min, (n,))]
        hi = [float(v) for v in np.broadcast_to(self.f_max, (n,))]
        span = self.f_max - self.f_min if uniform else float(np.min(np.subtract(hi, lo)))   # the tightest rotor's
        spread = vmax(f_rp) - vmin(f_rp)
        scale_rp = ca.if_else(spread > span, span / maximum(spread, 1e-300), 1.0)
        u = f_T + scale_rp * f_rp
        if uniform:
            lower = self.f_min - vmin(u)
            upper = self.f_max - vmax(u)
        else:       # the least shift that brings every rotor inside its own limits
            lower = vmax(ca.vertcat(*[lo[i] - u[i] for i in range(n)]))
            upper = vmin(ca.vertcat(*[hi[i] - u[i] for i in range(n)]))
        shift = maximum(lower, minimum(0.0, upper))
        u = u + shift
        room = [ca.if_else(f_y[i] > 1e-12, (hi[i] - u[i]) / f_y[i],
                           ca.if_else(f_y[i] < -1e-12, (lo[i] - u[i]) / f_y[i], 1.0)) for i in range(n)]
        scale_y = clip(vmin(ca.vertcat(*room)), 0.0, 1.0)
        f = clip(u + scale_y * f_y, self.f_min, self.f_max) if uniform else \
            ca.vertcat(*[clip(u[i] + scale_y * f_y[i], lo[i], hi[i]) for i in range(n)])
        saturated = ca.logic_or(ca.logic_or(scale_rp < 1.0, ca.fabs(shift) > 1e-12), scale_y < 1.0)
        return f, ca.if_else(saturated, 1.0, 0.0)

    @functools.cached_property
    def function(self) -> ca.Function:
        """``allocate(w[4]) -> (f[n] N, saturated)`` as a ``casadi.Function``."""
        w = ca.SX.sym("w", 4)
        f, sat = self.expression(w)
        return ca.Function("allocate", [w], [f, sat], ["wrench"], ["thrust", "saturated"])

    def __call__(self, w) -> tuple[np.ndarray, bool]:
        """Numeric allocation of one wrench ``[F, tau_phi, tau_theta, tau_psi]``; returns (thrusts, saturated)."""
        f, sat = self.function(np.asarray(w, dtype=float))
        return np.asarray(f).ravel(), bool(float(sat))


def allocator(robot: Robot) -> Allocator:
    """The allocator of ``robot``: its mixer and per-rotor thrust limits (``robot.rotors``)."""
    f_min, f_max = robot.rotors.limits()
    return Allocator(B=robot.rotors.mixer, f_min=f_min, f_max=f_max)
