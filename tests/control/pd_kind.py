"""A controller kind written outside the package, as a user would add one: a PD law about the hover trim.

Not a test module: ``tests/control/test_kinds.py`` registers it and flies it.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import casadi as ca

from uar_pin.control.kinds import ControllerKind, positive_gain


@dataclass(frozen=True)
class PdGains:
    """PD gains of one channel: ``kp``, ``kd`` (channel units) and the derivative filter ``tf`` (s)."""

    kp: float
    kd: float
    tf: float

    def validated(self, where: str = "") -> "PdGains":
        return PdGains(*(positive_gain(where, f.name, getattr(self, f.name)) for f in fields(self)))

    def vector(self) -> list[float]:
        return [self.kp, 0.0, self.kd, self.tf]


def _update(s, y, applied, ref, ref_dot, ref_ddot, g, d, h, u_cmd, b0_nominal):
    trim, deriv, y_prev = s[0], s[1], s[2]
    deriv = d[0] * deriv + d[1] * (y - y_prev)
    u = trim + g[0] * (ref - y) + g[2] * (ref_dot - deriv) + ref_ddot / b0_nominal
    return ca.vertcat(trim, deriv, y), u


KIND = ControllerKind(
    name="pd",
    title="PD about the hover trim",
    gains=PdGains,
    units={"kp": "{u} per unit error", "kd": "{u} s per unit error", "tf": "s, derivative filter"},
    # critically damped on y'' = b0 u: poles at -wc (double)
    default=lambda wc, wo_ratio, b0: PdGains(kp=wc ** 2 / b0, kd=2 * wc / b0, tf=1.0 / (10 * wc)),
    derived=lambda g, h: [g[3] / (g[3] + h), 1.0 / (g[3] + h), 0.0],
    initial=lambda y0, u0, g: [u0, 0.0, y0],      # the trim: the input that holds the robot at rest
    update=_update,
    tuning_keys=("kp", "kd", "tf"),
    tuned_gains=("kp", "kd", "tf"),
    factors_to_gains=lambda d, f: PdGains(kp=f[0] * d.kp, kd=f[1] * d.kd, tf=f[2] * d.tf),
    default_factor=lambda d, key: 1.0,
    factor_bounds=lambda d, lo, hi: {k: [lo[k] * getattr(d, k), hi[k] * getattr(d, k)] for k in ("kp", "kd", "tf")},
    disturbance_state=None,
    state_doc="[trim, filtered derivative, last y] (PD)",
    gain_doc="kp, unused, kd, tf (PD)",
    gain_names_doc="kp, (unused), kd, tf",
    derived_doc="tf/(tf+h), 1/(tf+h), (unused) (derivative filter)",
)
