"""LADRC channels: the discrete LESO plus the PD law of Eqs. 32-33 (a controller kind).

Each channel is the second-order plant ``y'' = f + b0 u`` (Eq. 24). The
observer (:mod:`uar_pin.control.leso`) estimates ``z = [y, y', f]``; the
control law cancels the estimated disturbance and closes a PD loop on the
estimates, with the reference's rate and acceleration fed forward (zero for
steps, where it is Eq. 33 exactly)::

    u0 = wc^2 (r - z1) + 2 wc (r' - z2) + r''        (Eq. 33, lambda1 = wc^2, lambda2 = 2 wc)
    u  = (u0 - z3) / b0                              (Eq. 32)

Gains per channel: ``wo`` (observer bandwidth, rad/s), ``wc`` (controller
bandwidth, rad/s), ``b0`` (1/kg or 1/(kg m^2): acceleration per unit input).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from .kinds import ControllerKind, positive_gain
from .leso import discrete_gain, leso_update

__all__ = ["LadrcGains", "KIND"]


@dataclass(frozen=True)
class LadrcGains:
    """LADRC gains of one channel: ``wo``, ``wc`` (rad/s) and ``b0`` (channel units)."""

    wo: float
    wc: float
    b0: float

    def validated(self, where: str = "") -> "LadrcGains":
        return LadrcGains(*(positive_gain(where, f.name, getattr(self, f.name)) for f in fields(self)))

    def vector(self) -> list[float]:
        return [self.wo, self.wc, self.b0, 0.0]


def _update(s, y, applied, ref, ref_dot, ref_ddot, g, d, h, u_cmd, b0_nominal):
    wc, b0 = g[1], g[2]
    z = leso_update(s, y, applied, d, b0, h)
    u0 = wc ** 2 * (ref - z[0]) + 2 * wc * (ref_dot - z[1]) + ref_ddot      # Eq. 33 with feed-forward
    return z, (u0 - z[2]) / b0                                               # Eq. 32


def _bounds(d: LadrcGains, lo: dict, hi: dict) -> dict:
    return {"wc": [lo["wc"] * d.wc, hi["wc"] * d.wc],
            "wo": [lo["wo_ratio"] * lo["wc"] * d.wc, hi["wo_ratio"] * hi["wc"] * d.wc],
            "b0": [lo["b0"] * d.b0, hi["b0"] * d.b0]}


def _from_factors(d: LadrcGains, f) -> LadrcGains:
    wc = f[0] * d.wc
    return LadrcGains(wo=f[1] * wc, wc=wc, b0=f[2] * d.b0)


KIND = ControllerKind(
    name="ladrc",
    title="LADRC",
    gains=LadrcGains,
    units={"wo": "rad/s, observer bandwidth", "wc": "rad/s, controller bandwidth", "b0": "({c}'' per {u})"},
    default=lambda wc, wo_ratio, b0: LadrcGains(wo_ratio * wc, wc, b0),
    derived=lambda g, h: [discrete_gain(g[0], h)[k] for k in range(3)],           # Lc from wo
    # at rest the observer's disturbance cancels the held input: f = -b0 u (-g on z, gravity on the arm)
    initial=lambda y0, u0, g: [y0, 0.0, -g[2] * u0],
    update=_update,
    tuning_keys=("wc", "wo_ratio", "b0"),
    tuned_gains=("wo", "wc", "b0"),
    factors_to_gains=_from_factors,
    default_factor=lambda d, key: d.wo / d.wc if key == "wo_ratio" else 1.0,
    factor_bounds=_bounds,
    disturbance_state=2,
    state_doc="[z1, z2, z3] = [y, dy/dt, f] (LADRC)",
    gain_doc="wo, wc (rad/s), b0, unused (LADRC)",
    gain_names_doc="wo, wc, b0, (unused)",
    derived_doc="Lc1, Lc2, Lc3 (discrete observer gain for the loop's period)",
)
