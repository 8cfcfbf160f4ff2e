"""Controller gains: validated per-channel LADRC and PID gains, defaults, TOML files.

Channels, in the order of q (Eq. 1): ``x y z yaw pitch roll eps1 eps2``.
Each channel is the second-order plant ``y'' = f + b0 u`` (Eq. 24) whose
input ``u`` is, by loop:

* position ``x, y, z``: the force on that coordinate, N (``b0`` in 1/kg);
* attitude ``yaw, pitch, roll``: the generalized torque on that Euler angle,
  N m (``b0`` in 1/(kg m^2));
* arm ``eps1, eps2``: the joint torque, N m (``b0`` in 1/(kg m^2)).

LADRC gains per channel: ``wo`` (observer bandwidth, rad/s), ``wc``
(controller bandwidth, rad/s), ``b0``; ``lambda1 = wc^2``, ``lambda2 = 2 wc``
(Eq. 33). PID gains per channel: ``kp``, ``ki``, ``kd`` in the channel's
units and the derivative filter time constant ``tf`` (s).

**Defaults.** ``b0`` comes from the nominal model (``1/m_total``,
``1/M_jj`` at hover with the arm at zero); ``wc`` per loop (position 2.5,
altitude 3, yaw 5, roll/pitch 10, arm 15 rad/s: each loop at least ~4x slower
than the one it commands); ``wo = 10 wc`` for attitude and arm, ``wo = 5 wc``
for position. The ratio is a trade-off, measured (``notebooks/03_ladrc_vs_pid``,
``tests/test_paper.py``): under a 0.5 N m roll torque step the roll error's peak
is 1.26, 0.88, 0.61, 0.42 times the bandwidth-matched PID's at
``wo/wc`` = 5, 7, 10, 15, while white measurement noise (1 mm, 1 mrad at
1 kHz) shakes pitch and roll by 0.13, 0.17, 0.28, 0.56 deg rms with every loop
at that ratio (mean of 8 seeds; PID: 0.33 deg) -- almost all of it through the
position loop, whose observer sees position noise: with position at 5, the
attitude ratio barely matters (0.13 deg at 5, 0.11 at 10). Hence 10 where
disturbances enter (attitude, arm: peak error 0.61 x PID's) and 5 on position
(0.11 deg of jitter at the defaults). The PID baseline gets the *same*
bandwidth: its three closed-loop poles on the nominal channel are placed at
``-wc`` (``kp = 3 wc^2/b0``, ``ki = wc^3/b0``, ``kd = 3 wc/b0``), with a
derivative filter at ``10 wc`` -- a fair, not a detuned, baseline.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.config import Checker, read_toml
from ..robot.model import CHANNELS, LOOPS
from .kinds import POSITIVE_GAIN, GainsError, controller_kind
from .ladrc import LadrcGains
from .pid import PID_FILTER_RATIO, PidGains

__all__ = ["CHANNELS", "LOOPS", "GainsError", "LadrcGains", "PidGains", "CascadeGains", "default_gains",
           "load_gains", "nominal_b0", "DEFAULT_WC", "DEFAULT_WO_RATIO"]

DEFAULT_WC = {"x": 2.5, "y": 2.5, "z": 3.0, "yaw": 5.0, "pitch": 10.0, "roll": 10.0, "eps1": 15.0, "eps2": 15.0}
DEFAULT_WO_RATIO = {"position": 5.0, "attitude": 10.0, "arm": 10.0}
@dataclass(frozen=True)
class CascadeGains:
    """Gains of the whole cascade: a controller ``kind`` (:mod:`uar_pin.control.kinds`) and one gain set per
    channel."""

    kind: str
    channels: dict

    def __post_init__(self):
        controller_kind(self.kind)
        missing = [c for c in CHANNELS if c not in self.channels]
        if missing:
            raise GainsError(f"channels {missing} have no gains: expected all of {CHANNELS}")

    def matrix(self) -> np.ndarray:
        """Gains as a (channels, N_GAIN) array in channel order (LADRC: wo, wc, b0, 0; PID: kp, ki, kd, tf)."""
        return np.array([self.channels[c].vector() for c in CHANNELS])

    def to_toml(self) -> str:
        """The gains as a TOML file (readable by :func:`load_gains`)."""
        kind = controller_kind(self.kind)
        lines = [f'kind = "{self.kind}"', ""]
        for c in CHANNELS:
            g = self.channels[c]
            unit = "N" if c in LOOPS["position"] else "N m"         # the channel's input: a force or a torque
            lines.append(f"[{c}]")
            lines += [f"{name} = {float(getattr(g, name))!r}  # {kind.units[name].format(c=c, u=unit)}"
                      for name in kind.gain_fields()]
            lines.append("")
        return "\n".join(lines)

    def with_channels(self, **changes) -> "CascadeGains":
        return CascadeGains(self.kind, {**self.channels, **changes})


def nominal_b0(robot) -> dict[str, float]:
    """``b0`` per channel from the nominal model at hover (arm at zero): ``robot.nominal.b0``, the inverse
    diagonal of M (:mod:`uar_pin.robot.nominal`)."""
    return dict(robot.nominal.b0)


def default_gains(robot, kind: str = "ladrc", wo_ratio: float | dict | None = None) -> CascadeGains:
    """The built-in gains (module docstring) for ``robot`` and a controller ``kind`` (LADRC, the
    bandwidth-matched PID, or any registered kind: its ``default(wc, wo_ratio, b0)``).

    ``wo_ratio``: ``wo / wc``, one number for every loop or a dict by loop
    (``"position"``, ``"attitude"``, ``"arm"``); :data:`DEFAULT_WO_RATIO` by default.
    """
    b0 = nominal_b0(robot)
    ratios = dict(DEFAULT_WO_RATIO)
    if isinstance(wo_ratio, dict):
        ratios.update(wo_ratio)
    elif wo_ratio is not None:
        ratios = {loop: float(wo_ratio) for loop in LOOPS}
    loop_of = {c: loop for loop, chans in LOOPS.items() for c in chans}
    law = controller_kind(kind)
    return CascadeGains(kind, {c: law.default(DEFAULT_WC[c], ratios[loop_of[c]], b0[c]) for c in CHANNELS})


def load_gains(path: str | Path, robot=None) -> CascadeGains:
    """Read and validate a gains TOML file (as written by :meth:`CascadeGains.to_toml`).

    Channels left out of the file take the defaults for ``robot`` (when given).
    """
    name = str(path)
    chk = Checker(GainsError, name)
    table = read_toml(path, "gains file", GainsError)
    kind = table.pop("kind", None)
    law = controller_kind(kind, f"{name}: ")
    cls, keys = law.gains, list(law.gain_fields())
    base = default_gains(robot, kind).channels if robot is not None else {}
    channels = dict(base)
    chk.keys(table, CHANNELS, section="channel")
    for channel, values in table.items():
        where = f"[{channel}]"
        chk.keys(chk.table(channel, values), keys, where, unknown=f"key for {kind}")
        merged = {**(vars(base[channel]) if channel in base else {}), **values}
        channels[channel] = cls(**{k: chk.number(chk.name(where, k), chk.present(merged, k, where, f"all of {keys}"),
                                                 lo=0.0, lo_open=True, expected=POSITIVE_GAIN) for k in keys})
    missing = [c for c in CHANNELS if c not in channels]
    if missing:
        chk.error_at(f"no gains for channels {missing}: expected all of {CHANNELS}")
    return CascadeGains(kind, channels)
