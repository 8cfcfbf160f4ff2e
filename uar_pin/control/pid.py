"""PID channels: the bandwidth-matched baseline (a controller kind).

Per channel, on the error ``e = r - y``::

    u = kp e + ki int e dt + kd (r' - dy/dt_filtered) + r'' / b0_nominal

with the derivative taken on the measurement through a first-order filter
(time constant ``tf``, backward Euler) and clamping anti-windup: the
integrator freezes while a limit cut the command and the error pushes further
into it (the dead band is relative, 1e-6 of the input, so rounding -- even in
float -- never trips it). The defaults place the three closed-loop poles of
the nominal channel ``y'' = b0 u`` at ``-wc`` -- the same bandwidth as
LADRC's: ``kp = 3 wc^2/b0``, ``ki = wc^3/b0``, ``kd = 3 wc/b0``, and the
derivative filter at ``10 wc``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import casadi as ca

from ..core.ops import maximum
from .kinds import ControllerKind, positive_gain

__all__ = ["PidGains", "KIND", "PID_FILTER_RATIO", "filtered_rate", "integrated"]

PID_FILTER_RATIO = 10.0  # derivative filter pole at this multiple of wc


@dataclass(frozen=True)
class PidGains:
    """PID gains of one channel: ``kp``, ``ki``, ``kd`` (channel units) and the derivative filter ``tf`` (s)."""

    kp: float
    ki: float
    kd: float
    tf: float

    def validated(self, where: str = "") -> "PidGains":
        return PidGains(*(positive_gain(where, f.name, getattr(self, f.name)) for f in fields(self)))

    @staticmethod
    def from_bandwidth(wc: float, b0: float) -> "PidGains":
        """Three closed-loop poles at ``-wc`` on ``y'' = b0 u``: ``(s + wc)^3``."""
        return PidGains(kp=3 * wc ** 2 / b0, ki=wc ** 3 / b0, kd=3 * wc / b0, tf=1.0 / (PID_FILTER_RATIO * wc))

    def vector(self) -> list[float]:
        return [self.kp, self.ki, self.kd, self.tf]


def filtered_rate(s, y, d):
    """The filtered ``dy/dt`` (backward Euler of ``s / (tf s + 1)``) from the states ``s`` = [integral,
    filtered derivative, last y], the new measurement ``y`` and the derived constants ``d`` of the gain row."""
    return d[0] * s[1] + d[1] * (y - s[2])


def integrated(integral, e, u_cmd, applied, h):
    """``integral + h e`` unless clamped: frozen while a limit cut the last command (``u_cmd`` against the
    ``applied`` input, a relative dead band of 1e-6) and the error ``e`` pushes further into it."""
    excess = u_cmd - applied
    band = 1e-6 * maximum(1.0, ca.fabs(applied))
    frozen = ca.logic_or(ca.logic_and(excess > band, e > 0), ca.logic_and(excess < -band, e < 0))
    return ca.if_else(frozen, integral, integral + h * e)


def _update(s, y, applied, ref, ref_dot, ref_ddot, g, d, h, u_cmd, b0_nominal):
    kp, ki, kd = g[0], g[1], g[2]
    e = ref - y
    deriv = filtered_rate(s, y, d)                                     # filtered dy/dt (backward Euler)
    integral = integrated(s[0], e, u_cmd, applied, h)
    u = kp * e + ki * integral + kd * (ref_dot - deriv) + ref_ddot / b0_nominal
    return ca.vertcat(integral, deriv, y), u


KIND = ControllerKind(
    name="pid",
    title="PID",
    gains=PidGains,
    units={"kp": "{u} per unit error", "ki": "{u} per unit error s", "kd": "{u} s per unit error",
           "tf": "s, derivative filter"},
    default=lambda wc, wo_ratio, b0: PidGains.from_bandwidth(wc, b0),
    derived=lambda g, h: [g[3] / (g[3] + h), 1.0 / (g[3] + h), 0.0],           # derivative filter
    initial=lambda y0, u0, g: [u0 / g[1], 0.0, y0],                            # the integral that holds u0
    update=_update,
    tuning_keys=("kp", "ki", "kd"),
    tuned_gains=("kp", "ki", "kd"),
    factors_to_gains=lambda d, f: PidGains(kp=f[0] * d.kp, ki=f[1] * d.ki, kd=f[2] * d.kd, tf=d.tf),
    default_factor=lambda d, key: 1.0,
    factor_bounds=lambda d, lo, hi: {**{k: [lo[k] * getattr(d, k), hi[k] * getattr(d, k)] for k in ("kp", "ki", "kd")},
                                     "tf": [d.tf, d.tf]},
    disturbance_state=None,
    state_doc="[integral, filtered derivative, last y] (PID)",
    gain_doc="kp, ki, kd, tf (PID)",
    gain_names_doc="kp, ki, kd, tf",
    derived_doc="tf/(tf+h), 1/(tf+h), (unused) (derivative filter)",
)
