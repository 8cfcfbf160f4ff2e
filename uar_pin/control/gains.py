"""Controller gains: validated per-channel LADRC, PID and geometric SE(3) gains, defaults, TOML files.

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

**Defaults, for any robot** (:func:`default_gains`; the rule, and its numbers, are written here once).

* ``b0`` from the nominal model at hover (``robot.nominal.b0``): ``1/M_jj``, the
  acceleration a unit input on coordinate ``j`` makes with the other coordinates
  held -- on the attitude and arm channels exact by construction, since the
  cascade decouples them through the nominal inertia: the hub's through its
  rotational inertia, the arm's through the arm's inertia at the measured joint
  angles (:mod:`uar_pin.control.cascade`). The diagonal of ``M^-1`` (the other
  coordinates free) is the other bound (1.37x away on the paper's robot, which
  the observers absorb). A job that grasps a payload (a scenario or mission with
  a ``[payload]`` grasp) takes, on each arm joint, ``b0 = sqrt(b_empty b_loaded)``
  (:func:`payload_b0`), ``b_loaded`` what the joint's channel sees with the payload
  held at the grasp pose: the ratio of true to nominal gain then stays within
  ``[1/sqrt(r), sqrt(r)]`` over the flight (``r`` the loaded/empty ratio: 4 and
  6.5 on the CAD-style example's shoulder and elbow, whose arm oscillates after
  grasping the 0.3 kg bottle with the empty ``b0`` and flies the mission with
  this one). The hub's channels keep the empty robot's ``b0``, the largest gain
  they see: they act through the lagging rotors, where a nominal gain below the
  true one eats the lag margin (measured on the same robot: its roll loop stops
  settling when ``b0`` is 1.43x below the true gain, while the arm's joints
  tolerate 2.5x either way).
* ``wc`` per channel: the paper robot's choice per loop (position 2.5, altitude 3,
  yaw 5, roll/pitch 10, arm 15 rad/s: each loop at least ~4x slower than the one
  it commands), then, for another robot:

  - **slower motors, slower hub**: every hub channel's (not the arm's) is scaled
    by ``min(1, 0.03 s / tau)``, ``tau`` the slowest rotor's time constant and
    0.03 s the paper's (:data:`PAPER_MOTOR_TIME_CONSTANT`) -- the loop bandwidth
    times the motor lag stays at most the paper's 0.3, at which the attitude
    observer already rings (the 50 ms motors of the X8 example make its roll
    loop diverge at the paper's 10 rad/s);
  - **authority**: a reference step of :data:`DEFAULT_STEP` (0.5 m, 0.2 rad,
    0.3 rad) asks a PD loop of bandwidth ``wc`` for an acceleration
    ``wc^2 x step`` at its start, which must not exceed what the actuators give
    from hover -- ``g tan(max_tilt)`` sideways, ``(F_max - weight)/m`` up, the
    torque the rotors have left around their hover thrusts times ``b0`` on each
    attitude axis, ``(effort - |gravity torque|) b0`` on each joint -- so
    ``wc = min(that, sqrt(a_max / step))``;
  - **separation**: x and y at most pitch's and roll's over
    :data:`POSITION_SEPARATION` (4, the paper's 10/2.5), since they command the tilt.

  The paper's robot keeps every one of its bandwidths (its authority is 1.3-3x
  what they need, its motors are the reference).
* ``wo = 10 wc`` for attitude and arm, ``wo = 5 wc`` for position.
The ratio is a trade-off, measured (``notebooks/03_ladrc_vs_pid``,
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
derivative filter at ``10 wc`` -- a fair, not a detuned, baseline. The geometric SE(3) kind
(:mod:`uar_pin.control.geometric`) has the PID's gain fields and defaults: its law is the PID's, channel by
channel, near hover.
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
           "load_gains", "nominal_b0", "payload_b0", "default_bandwidths", "DEFAULT_WC", "DEFAULT_WO_RATIO", "DEFAULT_STEP"]

# the paper robot's bandwidths (rad/s): hub channels by name, every arm joint the same; capped per robot by authority
DEFAULT_WC = {"x": 2.5, "y": 2.5, "z": 3.0, "yaw": 5.0, "pitch": 10.0, "roll": 10.0, "arm": 15.0}
DEFAULT_STEP = {"position": 0.5, "attitude": 0.2, "arm": 0.3}   # m, rad, rad: the step a default loop must not saturate on
DEFAULT_WO_RATIO = {"position": 5.0, "attitude": 10.0, "arm": 10.0}
PAPER_MOTOR_TIME_CONSTANT = 0.03   # s: the paper robot's motor lag, at which DEFAULT_WC was chosen
POSITION_SEPARATION = 4.0          # x, y at least this many times slower than pitch and roll (the paper's 10/2.5)
@dataclass(frozen=True)
class CascadeGains:
    """Gains of the whole cascade: a controller ``kind`` (:mod:`uar_pin.control.kinds`) and one gain set per
    channel."""

    kind: str
    channels: dict

    def __post_init__(self):
        controller_kind(self.kind)

    def matrix(self, channels=None) -> np.ndarray:
        """Gains as a (channels, N_GAIN) array in the order of ``channels`` (a robot's ``robot.channels``;
        default: the gains' own order). LADRC rows: wo, wc, b0, 0; PID: kp, ki, kd, tf."""
        channels = tuple(self.channels) if channels is None else tuple(channels)
        missing = [c for c in channels if c not in self.channels]
        if missing:
            raise GainsError(f"channels {missing} have no gains: expected all of {list(channels)}")
        extra = [c for c in self.channels if c not in channels]
        if extra:
            raise GainsError(f"gains for {extra}, which this robot does not have: expected only {list(channels)}")
        return np.array([self.channels[c].vector() for c in channels])

    def to_toml(self) -> str:
        """The gains as a TOML file (readable by :func:`load_gains`)."""
        kind = controller_kind(self.kind)
        lines = [f'kind = "{self.kind}"', ""]
        for c, g in self.channels.items():
            unit = "N" if c in LOOPS["position"] else "N m"         # the channel's input: a force or a torque
            lines.append(f"[{c}]")
            lines += [f"{name} = {float(getattr(g, name))!r}  # {kind.units[name].format(c=c, u=unit)}"
                      for name in kind.gain_fields()]
            lines.append("")
        return "\n".join(lines)

    def with_channels(self, **changes) -> "CascadeGains":
        return CascadeGains(self.kind, {**self.channels, **changes})


def nominal_b0(robot) -> dict[str, float]:
    """``b0`` per channel from the nominal model at hover (``robot.nominal.b0``, module docstring)."""
    return dict(robot.nominal.b0)


def _authority(robot, b0: dict, max_tilt: float) -> dict[str, float]:
    """The acceleration (m/s^2 or rad/s^2) each channel's actuators give from hover (module docstring)."""
    r, nom = robot.rotors, robot.nominal
    mass = robot.total_mass - robot.payload_mass
    lateral = robot.gravity * np.tan(max_tilt)
    out = {"x": lateral, "y": lateral, "z": (r.total_thrust_max - nom.weight) / mass}
    room = np.minimum(r.thrust_max - nom.hover_thrust, nom.hover_thrust - r.thrust_min)   # each rotor, either way
    # half the torque all rotors' room makes (they share it with the collective thrust and the other axes)
    for row, c in ((3, "yaw"), (2, "pitch"), (1, "roll")):
        out[c] = 0.5 * float(np.abs(r.mixer[row]) @ room) * b0[c]
    for k, c in enumerate(robot.loops["arm"]):
        i = robot.channels.index(c)
        out[c] = max(0.0, float(robot.joints.effort[k]) - abs(float(nom.gravity_torque[i]))) * b0[c]
    return out


def default_bandwidths(robot, max_tilt: float = 0.5) -> dict[str, float]:
    """``wc`` per channel (rad/s): the paper's per loop, capped by the robot's authority (module docstring).

    ``max_tilt``: the position loop's limit on the pitch and roll references, rad (``CascadeOptions.max_tilt``).
    """
    b0 = nominal_b0(robot)
    a_max = _authority(robot, b0, max_tilt)
    loop_of = {c: loop for loop, chans in robot.loops.items() for c in chans}
    # the hub's loops act through the rotors: slower motors, proportionally slower loops
    lag = min(1.0, PAPER_MOTOR_TIME_CONSTANT / float(np.max(robot.rotors.motor_time_constant)))
    out = {}
    for c in robot.channels:
        paper = DEFAULT_WC[c] if c in DEFAULT_WC else DEFAULT_WC[loop_of[c]]
        if loop_of[c] != "arm":
            paper = paper * lag
        out[c] = float(min(paper, np.sqrt(a_max[c] / DEFAULT_STEP[loop_of[c]])))
    # x and y command the tilt: at least POSITION_SEPARATION times slower than the pitch and roll loops
    tilt = min(out[c] for c in robot.loops["attitude"][1:])
    for c in robot.loops["position"][:2]:
        out[c] = min(out[c], tilt / POSITION_SEPARATION)
    for c in robot.channels:
        if not out[c] > 0.0:
            raise GainsError(f"{robot.spec.source}: channel {c} has no control authority at hover "
                             f"({a_max[c]:.3g} per unit input): expected actuators that can move it")
    return out


def payload_b0(robot, mass: float, joints) -> dict[str, float]:
    """``b0`` per channel for a job that flies ``robot`` both empty and holding ``mass`` kg at its payload frame
    with the arm at ``joints`` (rad) (module docstring): on the arm's joints the geometric mean
    ``sqrt(b_empty b_loaded)`` of what the joint's channel sees empty and with the payload held (the cascade
    already follows the arm's own inertia as it moves, :mod:`uar_pin.control.cascade`, so ``b_loaded`` is the
    hover ``b0`` scaled by how much the payload adds to the joint's inertia at that pose); on the hub's
    channels the empty robot's ``b0``, the largest they see."""
    out = nominal_b0(robot)
    loaded = robot.nominal.mass_matrix(joints, mass, robot.payload_frame)
    unloaded = robot.nominal.mass_matrix(joints)
    for c in robot.loops["arm"]:
        i = robot.channels.index(c)
        out[c] = float(out[c] * np.sqrt(unloaded[i, i] / loaded[i, i]))
    return out


def default_gains(robot, kind: str = "ladrc", wo_ratio: float | dict | None = None,
                  payload: tuple | None = None) -> CascadeGains:
    """The built-in gains (module docstring) for ``robot`` and a controller ``kind`` (LADRC, the
    bandwidth-matched PID, or any registered kind: its ``default(wc, wo_ratio, b0)``).

    ``wo_ratio``: ``wo / wc``, one number for every loop or a dict by loop
    (``"position"``, ``"attitude"``, ``"arm"``); :data:`DEFAULT_WO_RATIO` by default.
    ``payload``: ``(mass kg, arm joints rad)`` of a payload the job grasps: ``b0`` then spans the empty and the
    loaded robot (:func:`payload_b0`); the bandwidths stay the empty robot's.
    """
    b0 = nominal_b0(robot) if payload is None or not payload[0] > 0.0 else payload_b0(robot, *payload)
    wc = default_bandwidths(robot)
    ratios = dict(DEFAULT_WO_RATIO)
    if isinstance(wo_ratio, dict):
        ratios.update(wo_ratio)
    elif wo_ratio is not None:
        ratios = {loop: float(wo_ratio) for loop in DEFAULT_WO_RATIO}
    loop_of = {c: loop for loop, chans in robot.loops.items() for c in chans}
    law = controller_kind(kind)
    return CascadeGains(kind, {c: law.default(wc[c], ratios[loop_of[c]], b0[c]) for c in robot.channels})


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
    names = robot.channels if robot is not None else CHANNELS      # the paper's channels without a robot
    base = default_gains(robot, kind).channels if robot is not None else {}
    chk.keys(table, names, section="channel")
    given_gains = {}
    for channel, values in table.items():
        where = f"[{channel}]"
        chk.keys(chk.table(channel, values), keys, where, unknown=f"key for {kind}")
        merged = {**(vars(base[channel]) if channel in base else {}), **values}
        given_gains[channel] = cls(**{k: chk.number(chk.name(where, k), chk.present(merged, k, where, f"all of {keys}"),
                                                 lo=0.0, lo_open=True, expected=POSITIVE_GAIN) for k in keys})
    channels = {c: given_gains[c] if c in given_gains else base[c] for c in names if c in given_gains or c in base}
    missing = [c for c in names if c not in channels]
    if missing:
        chk.error_at(f"no gains for channels {missing}: expected all of {list(names)}")
    return CascadeGains(kind, channels)
