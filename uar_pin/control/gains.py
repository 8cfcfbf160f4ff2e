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

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from ..core.config import Checker, read_toml
from ..core.errors import UarError
__all__ = ["CHANNELS", "LOOPS", "GainsError", "LadrcGains", "PidGains", "CascadeGains", "default_gains",
           "load_gains", "nominal_b0", "DEFAULT_WC", "DEFAULT_WO_RATIO"]

CHANNELS = ("x", "y", "z", "yaw", "pitch", "roll", "eps1", "eps2")
LOOPS = {"position": ("x", "y", "z"), "attitude": ("yaw", "pitch", "roll"), "arm": ("eps1", "eps2")}
DEFAULT_WC = {"x": 2.5, "y": 2.5, "z": 3.0, "yaw": 5.0, "pitch": 10.0, "roll": 10.0, "eps1": 15.0, "eps2": 15.0}
DEFAULT_WO_RATIO = {"position": 5.0, "attitude": 10.0, "arm": 10.0}
PID_FILTER_RATIO = 10.0  # derivative filter pole at this multiple of wc


class GainsError(UarError):
    """An invalid gain value or gains file; the message names file, key, value and expectation."""


_POSITIVE = "a finite number > 0"    # every gain


def _check_positive(where: str, name: str, value) -> float:
    return Checker(GainsError, "").number(f"{where}{name}", value, lo=0.0, lo_open=True, expected=_POSITIVE)


@dataclass(frozen=True)
class LadrcGains:
    """LADRC gains of one channel: ``wo``, ``wc`` (rad/s) and ``b0`` (channel units)."""

    wo: float
    wc: float
    b0: float

    def validated(self, where: str = "") -> "LadrcGains":
        return LadrcGains(*(_check_positive(where, f.name, getattr(self, f.name)) for f in fields(self)))

    def vector(self) -> list[float]:
        return [self.wo, self.wc, self.b0, 0.0]


@dataclass(frozen=True)
class PidGains:
    """PID gains of one channel: ``kp``, ``ki``, ``kd`` (channel units) and the derivative filter ``tf`` (s)."""

    kp: float
    ki: float
    kd: float
    tf: float

    def validated(self, where: str = "") -> "PidGains":
        return PidGains(*(_check_positive(where, f.name, getattr(self, f.name)) for f in fields(self)))

    @staticmethod
    def from_bandwidth(wc: float, b0: float) -> "PidGains":
        """Three closed-loop poles at ``-wc`` on ``y'' = b0 u``: ``(s + wc)^3``."""
        return PidGains(kp=3 * wc ** 2 / b0, ki=wc ** 3 / b0, kd=3 * wc / b0, tf=1.0 / (PID_FILTER_RATIO * wc))

    def vector(self) -> list[float]:
        return [self.kp, self.ki, self.kd, self.tf]


@dataclass(frozen=True)
class CascadeGains:
    """Gains of the whole cascade: ``kind`` ("ladrc" or "pid") and one gain set per channel."""

    kind: str
    channels: dict

    def __post_init__(self):
        if self.kind not in ("ladrc", "pid"):
            raise GainsError(f"kind = {self.kind!r}: expected 'ladrc' or 'pid'")
        missing = [c for c in CHANNELS if c not in self.channels]
        if missing:
            raise GainsError(f"channels {missing} have no gains: expected all of {CHANNELS}")

    def matrix(self) -> np.ndarray:
        """Gains as an (8, 4) array in channel order (LADRC: wo, wc, b0, 0; PID: kp, ki, kd, tf)."""
        return np.array([self.channels[c].vector() for c in CHANNELS])

    def to_toml(self) -> str:
        """The gains as a TOML file (readable by :func:`load_gains`)."""
        units = {"x": "N", "y": "N", "z": "N"}
        lines = [f'kind = "{self.kind}"', ""]
        for c in CHANNELS:
            g = self.channels[c]
            unit = units.get(c, "N m")
            lines.append(f"[{c}]")
            if self.kind == "ladrc":
                lines += [f"wo = {float(g.wo)!r}  # rad/s, observer bandwidth", f"wc = {float(g.wc)!r}  # rad/s, controller bandwidth",
                          f"b0 = {float(g.b0)!r}  # ({c}'' per {unit})"]
            else:
                lines += [f"kp = {float(g.kp)!r}  # {unit} per unit error", f"ki = {float(g.ki)!r}  # {unit} per unit error s",
                          f"kd = {float(g.kd)!r}  # {unit} s per unit error", f"tf = {float(g.tf)!r}  # s, derivative filter"]
            lines.append("")
        return "\n".join(lines)

    def with_channels(self, **changes) -> "CascadeGains":
        return CascadeGains(self.kind, {**self.channels, **changes})


def nominal_b0(robot) -> dict[str, float]:
    """``b0`` per channel from the nominal model at hover (arm at zero): the inverse diagonal of M."""
    import pinocchio as pin

    model = robot.model
    M = pin.crba(model, model.createData(), pin.neutral(model))
    M = np.triu(M) + np.triu(M, 1).T
    return {c: float(1.0 / M[i, i]) for i, c in enumerate(CHANNELS)}


def default_gains(robot, kind: str = "ladrc", wo_ratio: float | dict | None = None) -> CascadeGains:
    """The built-in gains (module docstring) for ``robot``: LADRC, or the bandwidth-matched PID.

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
    if kind == "ladrc":
        return CascadeGains("ladrc", {c: LadrcGains(ratios[loop_of[c]] * DEFAULT_WC[c], DEFAULT_WC[c], b0[c])
                                      for c in CHANNELS})
    if kind == "pid":
        return CascadeGains("pid", {c: PidGains.from_bandwidth(DEFAULT_WC[c], b0[c]) for c in CHANNELS})
    raise GainsError(f"kind = {kind!r}: expected 'ladrc' or 'pid'")


def load_gains(path: str | Path, robot=None) -> CascadeGains:
    """Read and validate a gains TOML file (as written by :meth:`CascadeGains.to_toml`).

    Channels left out of the file take the defaults for ``robot`` (when given).
    """
    name = str(path)
    chk = Checker(GainsError, name)
    table = read_toml(path, "gains file", GainsError)
    kind = chk.choice("kind", table.pop("kind", None), ("ladrc", "pid"), "'ladrc' or 'pid'")
    cls = LadrcGains if kind == "ladrc" else PidGains
    keys = [f.name for f in fields(cls)]
    base = default_gains(robot, kind).channels if robot is not None else {}
    channels = dict(base)
    chk.keys(table, CHANNELS, section="channel")
    for channel, values in table.items():
        where = f"[{channel}]"
        chk.keys(chk.table(channel, values), keys, where, unknown=f"key for {kind}")
        merged = {**(vars(base[channel]) if channel in base else {}), **values}
        channels[channel] = cls(**{k: chk.number(chk.name(where, k), chk.present(merged, k, where, f"all of {keys}"),
                                                 lo=0.0, lo_open=True, expected=_POSITIVE) for k in keys})
    missing = [c for c in CHANNELS if c not in channels]
    if missing:
        chk.error_at(f"no gains for channels {missing}: expected all of {CHANNELS}")
    return CascadeGains(kind, channels)
