"""Lost control: when a closed-loop run has failed, although its states stayed finite and in bounds.

A run **fails** at the first time one of these holds (the reason in quotes):

* ``"diverged"`` -- a state was non-finite or outside the plant's physical
  bounds (:meth:`uar_pin.sim.plant.Plant.in_bounds`: 1 km, 100 m/s, ...); the
  rollout stopped there;
* ``"tracking"`` -- on some channel, at some time ``t``,
  ``|e(t)| > floor + tracking_factor * range(t)``: ``e = r - y`` is the
  tracking error against the reference the channel tracked
  (:func:`~uar_pin.scenario.metrics.tracked_reference`; for pitch and roll the
  position loop's commands included) and ``range(t)`` is the peak-to-peak
  range of that reference over ``[0, t]`` (m or rad); ``floor`` is
  ``position_floor`` (m) on the position loop's channels (x, y, z),
  ``attitude_floor`` (rad) on the attitude loop's (yaw, pitch, roll) and
  ``joint_floor`` (rad; m for a prismatic joint) on the arm's;
* ``"saturation"`` -- more than ``saturation_limit`` of the attitude updates
  in a window of ``saturation_window`` s (sliding by one update; only whole
  windows count) had an input cut by an actuator limit: the allocation (rotor
  thrust limits), the total thrust or a joint's effort
  (:func:`limited_inputs`). The time is the end of the first such window; the
  channel is the input that caused most of its cuts (:func:`saturation_causes`:
  the allocation's priority decides between roll/pitch, the thrust and yaw).

When several hold, the earliest is reported (at one time: diverged, then
tracking, then saturation). The cascade's own ``saturated`` flag (and
``saturation_fraction``) also counts the updates at which the position loop's
tilt reference sat at ``max_tilt``; the rule does not: that limit shapes a long
move, it is not an actuator giving out (LADRC flies a 6 m step on x at the tilt
limit for 2.1 s, and well). :func:`limited_inputs` with ``tilt=True``
reproduces the flag update for update (tested), from the commanded and applied
inputs the controller state keeps at every step, so nothing was added to the
rollout.

**Why these numbers** (the defaults, :data:`FAILURE_CONFIG`; every one can be
set in a scenario or mission file's ``[failure]`` section). Measured on the
paper's robot with its default gains:

* ``range(t)`` makes the bound follow the reference: right after a step the
  error *is* the step, and a response that stays between the references it
  was given never exceeds ``range``; ``tracking_factor = 1.5`` leaves half the
  range again for overshoot and lag beyond that span. Hover, a step on every
  channel (1 m on x, y, z; 0.5 rad on yaw and the joints; 0.2 rad on pitch and
  roll) and the mission stay below 0.46 (LADRC) and 0.63 (PID) of their bound
  on every channel; the mission's largest errors are 0.03 m and 0.13 rad.
* The floors are what no reference motion may push a channel to. 1 m on
  position: a 0.35 rad pitch offset under position hold pushes x 0.56 m off
  before the position loop wins (a 0.5 rad offset, at the tilt limit, loses:
  x runs away, and fails at 1.6 s). 0.35 rad (20 deg) on the angles and the
  joints: a 0.5 N m roll disturbance moves roll 0.02 rad; the PID's yaw, which
  the allocation gives up first, drifts 0.22 rad during a saturating y step.
  A vehicle that cannot hold its weight (masses x 2.5) is 1 m low at 0.84 s.
* Saturation: the PID saturates for at most 0.29 s in a row, 67 % of its
  worst 1 s window, during the steps above (LADRC: never); a pinned controller
  is saturated at 93-100 % of the updates (b0 x 0.05 on z or roll, weight
  above the rotors' thrust). ``saturation_limit = 0.9`` of one second
  separates the two.

:func:`assess` applies the rule to a :class:`~uar_pin.sim.closedloop.ClosedLoopResult`;
:func:`uar_pin.scenario.metrics.scenario_metrics` reports its answer in
``metrics.json`` (``failed``, ``failure``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.config import Checker, parse_toml
from ..core.errors import UarError
from ..control.schedule import LoopSchedule

__all__ = ["FailureRule", "FAILURE_CONFIG", "FAILURE_KEYS", "DEFAULT_FAILURE_RULE", "REASONS", "parse_failure_rule",
           "assess", "tracking_bounds", "update_rows", "limited_inputs", "saturation_windows", "saturation_causes",
           "CUT_RELATIVE", "CUT_ABSOLUTE", "cut_channels", "tracking_failure", "saturation_failure", "first_failure",
           "divergence"]

REASONS = ("diverged", "tracking", "saturation")   # in the order used when two happen at one time

# the [failure] section of scenario and mission files, with its defaults (printed by `uar simulate --print-config`)
FAILURE_CONFIG = '''\
[failure]                # when a run has lost control, besides diverging (uar_pin/scenario/health.py)
tracking_factor = 1.5    # a channel fails when |error| > floor + this x its reference's peak-to-peak range so far
position_floor = 1.0     # m, the floor on x, y, z
attitude_floor = 0.35    # rad, the floor on yaw, pitch, roll
joint_floor = 0.35       # rad, the floor on the arm's joints
saturation_window = 1.0  # s, a window of attitude updates ...
saturation_limit = 0.9   # ... fails when more than this fraction of them hit a limit
'''

# key -> (Checker.number keyword arguments): the values each key accepts
FAILURE_KEYS = {
    "tracking_factor": {"lo": 0.0},
    "position_floor": {"lo": 0.0, "lo_open": True},
    "attitude_floor": {"lo": 0.0, "lo_open": True},
    "joint_floor": {"lo": 0.0, "lo_open": True},
    "saturation_window": {"lo": 0.0, "lo_open": True},
    "saturation_limit": {"lo": 0.0, "hi": 1.0, "hi_open": True},
}


@dataclass(frozen=True)
class FailureRule:
    """The numbers of the lost-control rule (module docstring).

    Attributes
    ----------
    tracking_factor : float
        Bound on ``|e|`` per unit of the reference's peak-to-peak range so far (>= 0; 1 = 1 m/m or rad/rad).
    position_floor : float
        Bound on ``|e|`` at zero range on the position loop's channels (> 0, m).
    attitude_floor : float
        The same on the attitude loop's channels (> 0, rad).
    joint_floor : float
        The same on the arm's channels (> 0, rad; m for a prismatic joint).
    saturation_window : float
        Length of a window of attitude updates (> 0, s).
    saturation_limit : float
        A window fails when more than this fraction of its updates saturated (in [0, 1)).
    """

    tracking_factor: float
    position_floor: float
    attitude_floor: float
    joint_floor: float
    saturation_window: float
    saturation_limit: float

    def __post_init__(self):
        chk = Checker(UarError, "FailureRule")
        for key, bounds in FAILURE_KEYS.items():
            chk.number(f"failure.{key}", getattr(self, key), **bounds)

    def floors(self, loops: dict) -> dict[str, float]:
        """Floor per channel (m or rad) from the robot's loops: ``{"position": (...), "attitude": ..., "arm": ...}``
        (:attr:`uar_pin.robot.model.Robot.loops`)."""
        of_loop = {"position": self.position_floor, "attitude": self.attitude_floor, "arm": self.joint_floor}
        return {c: of_loop[loop] for loop, channels in loops.items() for c in channels}


def parse_failure_rule(chk: Checker, given: dict, where: str = "[failure]") -> FailureRule:
    """The rule of a file's ``[failure]`` table ``given`` (already checked to be a table), defaults for what it
    leaves out; errors through ``chk`` (``FILE: failure.key = value: expected ...``)."""
    chk.keys(given, FAILURE_KEYS, where)
    values = {key: chk.number(f"failure.{key}", given.get(key, _DEFAULTS[key]), **bounds)
              for key, bounds in FAILURE_KEYS.items()}
    return FailureRule(**values)


_DEFAULTS = parse_toml(FAILURE_CONFIG, "<default [failure]>")["failure"]
DEFAULT_FAILURE_RULE = parse_failure_rule(Checker(UarError, "<default [failure]>"), _DEFAULTS)


def tracking_bounds(reference: np.ndarray, floors: np.ndarray, factor: float) -> np.ndarray:
    """Bound on ``|e|`` at each sample: ``floor + factor * (running max - running min of the reference)``.

    Parameters
    ----------
    reference : ndarray (n, c)
        The tracked reference of ``c`` channels (m or rad).
    floors : ndarray (c,)
        Each channel's floor (m or rad).
    factor : float
        ``tracking_factor``.

    Returns
    -------
    ndarray (n, c)
    """
    span = np.maximum.accumulate(reference, axis=0) - np.minimum.accumulate(reference, axis=0)
    return np.asarray(floors)[None, :] + factor * span


def update_rows(result) -> np.ndarray:
    """Plant steps ``k`` (rows of ``result.t``) at which the attitude loop ran; what it computed is in row k + 1.

    From the cascade's step counter, kept in every row of the controller state, and the loop schedule
    (:class:`~uar_pin.control.schedule.LoopSchedule`).
    """
    cascade = result.loop.cascade
    counter = result.xc[:-1, cascade.index["counter"]].ravel()
    return np.flatnonzero(LoopSchedule.of(cascade.options).case_index_numpy(counter) < 2)


# an input counts as cut when |u_cmd - u_app| > CUT_RELATIVE max(|u_cmd|, |u_app|) + CUT_ABSOLUTE
CUT_RELATIVE, CUT_ABSOLUTE = 1e-6, 1e-9


def cut_channels(loop) -> list[str]:
    """The channels whose input a limit can cut (:func:`limited_inputs`' keys without tilt): all but the position
    loop's horizontal ones (x, y have no actuator of their own), in the loop's channel order."""
    horizontal = [c for c in loop.cascade.robot.loops["position"] if c != "z"]
    return [c for c in loop.channels if c not in horizontal]


def limited_inputs(result, rows: np.ndarray, tilt: bool = False) -> dict[str, np.ndarray]:
    """Which channel's input a limit cut, at the rows just after attitude updates (bool (len(rows),) per channel).

    The commanded input (``u_cmd``) against the one the actuators will make (``u_app``, what the allocation and
    the joint efforts let through), both kept in the controller state: the total thrust on z, the torques on
    yaw, pitch and roll, the joint torques (a relative difference above 1e-6). x and y have no actuator of
    their own. With ``tilt``, pitch and roll also count the updates at which their reference from the position
    loop sat at ``max_tilt``; the union over channels is then the cascade's ``saturated`` flag, update for
    update (``tests/scenario/test_health.py``).
    """
    cascade = result.loop.cascade
    channels = result.loop.channels
    horizontal = [c for c in cascade.robot.loops["position"] if c != "z"]
    xc = result.xc[rows]
    cmd, app = xc[:, cascade.index["u_cmd"]], xc[:, cascade.index["u_app"]]
    cut = np.abs(cmd - app) > CUT_RELATIVE * np.maximum(np.abs(cmd), np.abs(app)) + CUT_ABSOLUTE
    out = {c: cut[:, i] for i, c in enumerate(channels) if c not in horizontal}
    if tilt:
        at_limit = np.abs(xc[:, cascade.index["ref_att"]]) >= cascade.options.max_tilt - 1e-12
        for j, c in enumerate(("pitch", "roll")):
            out[c] = out[c] | at_limit[:, j]
    return out


def saturation_windows(result, window: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Fraction of the attitude updates at which an actuator limit acted (:func:`limited_inputs`, tilt not
    counted), over every whole sliding window of ``window`` seconds.

    Parameters
    ----------
    result : ClosedLoopResult
    window : float
        Window length, s; it holds ``n_w = max(1, round(window / h_attitude))`` updates.

    Returns
    -------
    fraction : ndarray (m,)
        For every update from the ``n_w``-th on, the fraction of the last ``n_w`` updates that saturated
        (empty when the run holds fewer than ``n_w`` updates).
    rows : ndarray (m,) of int
        The row of ``result.t`` just after the last update of each window.
    n_w : int
    """
    n_w = _window_updates(window, result.loop.cascade.options.h_attitude)
    k = update_rows(result)
    if len(k) < n_w:
        return np.zeros(0), np.zeros(0, dtype=int), n_w
    fraction, rows = _sliding(k, np.logical_or.reduce(list(limited_inputs(result, k + 1).values())), n_w)
    return fraction, rows, n_w


def _window_updates(window: float, h_attitude: float) -> int:
    """Attitude updates in a window of ``window`` s (at least one)."""
    return max(1, int(round(window / h_attitude)))


def _sliding(k: np.ndarray, flags: np.ndarray, n_w: int) -> tuple[np.ndarray, np.ndarray]:
    """Fraction of flagged updates over every whole window of ``n_w`` updates, and the row just after each
    window's last update (``k``: the update rows, ``len(k) >= n_w``)."""
    csum = np.concatenate([[0.0], np.cumsum(flags)])
    return (csum[n_w:] - csum[:-n_w]) / n_w, k[n_w - 1:] + 1


def _held(result) -> np.ndarray:
    """(n + 1, channels) bool: whether the controller held each channel at each row -- all of them, except x
    and y while the ``horizontal`` input is 0 (altitude hold only: they drift, they are not tracked)."""
    channels = result.loop.channels
    n = len(result.t)
    W = result.W[:n]
    h = W[:, result.loop.w_index["horizontal"]].ravel()
    horizontal = np.concatenate([h, h[-1:]])[:n] > 0.5
    held = np.ones((n, len(channels)), dtype=bool)
    for c in result.loop.cascade.robot.loops["position"]:
        if c != "z":
            held[:, channels.index(c)] = horizontal
    return held


def _first_tracking(result, rule: FailureRule, reference: np.ndarray):
    """Earliest tracking failure: (row, channel, detail) or None."""
    channels = result.loop.channels
    floors = rule.floors(result.loop.cascade.robot.loops)
    err = np.abs(reference - result.q)
    bound = tracking_bounds(reference, np.array([floors[c] for c in channels]), rule.tracking_factor)
    over = (err > bound) & _held(result)
    if not over.any():
        return None
    first = np.where(over.any(axis=0), np.argmax(over, axis=0), -1)
    cols = np.arange(len(channels))
    return tracking_failure(result.loop, rule, first, err[first, cols], bound[first, cols])


def tracking_failure(loop, rule: FailureRule, first: np.ndarray, err_at: np.ndarray, bound_at: np.ndarray):
    """The earliest tracking failure -- (row, channel, detail) or None -- from each channel's first failing row
    ``first`` (-1: none) and its ``|error|`` and bound there (m or rad): the earliest row wins, at one row the
    channel first in the loop's order."""
    first = np.asarray(first)
    if not np.any(first >= 0):
        return None
    channels = loop.channels
    loops = loop.cascade.robot.loops
    floors = rule.floors(loops)
    i = int(np.argmin(np.where(first >= 0, first, np.iinfo(np.int64).max)))
    k = int(first[i])
    c = channels[i]
    unit = "m" if c in loops["position"] else "rad"
    span = (bound_at[i] - floors[c]) / rule.tracking_factor if rule.tracking_factor else 0.0
    return k, c, (f"|error| = {err_at[i]:.3g} {unit} > bound {bound_at[i]:.3g} {unit} (floor {floors[c]:g} {unit} + "
                  f"{rule.tracking_factor:g} x reference range {span:.3g} {unit})")


# the allocation's priority (uar_pin.control.allocation): roll and pitch are cut only when they alone do not fit,
# the thrust is shifted to make room for them, yaw is sacrificed first -- so at an update where several of the
# vehicle's inputs were cut, the first of these names the cause; each arm joint has its own actuator
_VEHICLE_PRIORITY = (("roll", "pitch"), ("z",), ("yaw",))


def saturation_causes(limited: dict[str, np.ndarray]) -> dict[str, int]:
    """Updates at which each channel caused the saturation, from :func:`limited_inputs` (tilt not counted).

    At each update, the vehicle's cause is the first group of :data:`_VEHICLE_PRIORITY` with a cut input (of
    roll and pitch, each one cut); every cut arm joint is its own cause.
    """
    n = len(next(iter(limited.values()))) if limited else 0
    free = np.ones(n, dtype=bool)                      # no vehicle cause found yet at this update
    out = {}
    for group in _VEHICLE_PRIORITY:
        hit = np.zeros(n, dtype=bool)
        for c in group:
            mine = limited[c] & free
            out[c] = int(mine.sum())
            hit |= mine
        free &= ~hit
    vehicle = {c for group in _VEHICLE_PRIORITY for c in group}
    out.update({c: int(v.sum()) for c, v in limited.items() if c not in vehicle})
    return out


def _first_saturation(result, rule: FailureRule):
    """Earliest saturation failure: (row, channel, detail) or None."""
    k = update_rows(result)
    return saturation_failure(k, limited_inputs(result, k + 1), result.loop.cascade.options.h_attitude, result.t,
                              rule)


def saturation_failure(k: np.ndarray, limited: dict[str, np.ndarray], h_attitude: float, t: np.ndarray,
                       rule: FailureRule):
    """The earliest saturation failure -- (row, channel, detail) or None -- from the attitude updates' rows ``k``
    (:func:`update_rows`), the inputs cut just after each (:func:`limited_inputs` at ``k + 1``), the attitude
    period ``h_attitude`` (s) and the run's times ``t`` (s)."""
    n_w = _window_updates(rule.saturation_window, h_attitude)
    if len(k) < n_w:
        return None
    fraction, rows = _sliding(k, np.logical_or.reduce(list(limited.values())), n_w)
    bad = np.flatnonzero(fraction > rule.saturation_limit)
    if not bad.size:
        return None
    j = int(bad[0])
    end = int(rows[j])
    window = k[j:j + n_w] + 1                                  # rows just after each update of the window
    cut_in = {c: v[j:j + n_w] for c, v in limited.items()}
    causes = saturation_causes(cut_in)
    channel = max(causes, key=causes.get)
    cut = ", ".join(f"{c} {100 * np.mean(v):.0f} %" for c, v in sorted(cut_in.items(), key=lambda kv: -kv[1].sum())
                    if v.any())
    return end, channel, (f"{100 * fraction[j]:.1f} % of the {n_w} attitude updates in {t[window[0] - 1]:.3f}-"
                          f"{t[end]:.3f} s hit an actuator limit (> {100 * rule.saturation_limit:g} %); inputs cut: "
                          f"{cut}")


def assess(result, rule: FailureRule | None = None, reference: np.ndarray | None = None) -> dict | None:
    """The first failure of a closed-loop run under ``rule`` (default :data:`DEFAULT_FAILURE_RULE`), or None.

    Parameters
    ----------
    result : ClosedLoopResult
        A rollout of :class:`uar_pin.sim.closedloop.ClosedLoop` (cut short if it diverged).
    rule : FailureRule, optional
    reference : ndarray (n + 1, channels), optional
        The tracked reference (:func:`~uar_pin.scenario.metrics.tracked_reference`), if already computed.

    Returns
    -------
    dict or None
        ``{"time": s, "channel": str, "reason": one of REASONS, "detail": str}`` of the earliest failure; the
        channel of a divergence is the coordinate farthest outside its bound (or the first non-finite one).
    """
    from .metrics import tracked_reference

    rule = rule or DEFAULT_FAILURE_RULE
    ref = tracked_reference(result) if reference is None else reference
    diverged = divergence(result.loop, result.divergence_state, len(result.t)) if result.diverged else None
    return first_failure(result.divergence_time, diverged, _first_tracking(result, rule, ref),
                         _first_saturation(result, rule), result.t)


def first_failure(divergence_time, diverged, tracking, saturation, t: np.ndarray) -> dict | None:
    """:func:`assess`'s answer from its three findings: ``diverged`` ((channel, detail) or None, at
    ``divergence_time`` s), ``tracking`` and ``saturation`` ((row, channel, detail) or None; ``t`` the rows' times)."""
    events = []
    if diverged is not None:
        events.append((divergence_time, 0, diverged[0], "diverged", diverged[1]))
    for order, found in ((1, tracking), (2, saturation)):
        if found is not None:
            k, channel, detail = found
            events.append((float(t[k]), order, channel, REASONS[order], detail))
    if not events:
        return None
    time, _, channel, reason, detail = min(events, key=lambda e: (e[0], e[1]))
    return {"time": float(time), "channel": channel, "reason": reason, "detail": detail}


def divergence(loop, s: np.ndarray, kept: int) -> tuple[str, str]:
    """The channel whose coordinate or rate was farthest outside the plant's bounds
    (:class:`~uar_pin.sim.plant.PlantOptions`) in the first bad state ``s`` of a run of ``loop`` that kept
    ``kept`` states before it, a non-finite one first; and a one-line detail."""
    channels = loop.channels
    o = loop.plant.options
    L = loop.plant.layout
    if L.root == "euler":
        q, v = s[L.state["q"]], s[L.state["v"]]
    else:                         # the channels' coordinates: the Euler view (NaN where the state is not finite)
        q, v = (a[0] for a in loop.plant.euler_states(s[None, :L.nx]))
    pos, th = L.euler.q["position"], L.euler.q["theta"]
    # the bounds of uar_pin.sim.plant.Plant.build's in_bounds guard (1e3 on the free angles and the joints; the
    # free-flyer has no tilt bound: no singularity)
    q_bound = np.full(len(channels), 1e3)
    q_bound[pos] = o.max_position
    if L.root == "euler":
        q_bound[th] = math.radians(o.max_pitch_deg)
    v_bound = np.full(len(channels), o.max_rate)
    v_bound[pos] = o.max_speed
    with np.errstate(invalid="ignore"):
        ratio = np.fmax(np.abs(q) / q_bound, np.abs(v) / v_bound)
    ratio = np.where(np.isfinite(q) & np.isfinite(v), ratio, np.inf)
    i = int(np.argmax(ratio))
    unit = "m" if channels[i] in loop.cascade.robot.loops["position"] else "rad"
    return channels[i], (f"the state left the plant's bounds: {channels[i]} = {q[i]:.4g} {unit} "
                         f"(bound {q_bound[i]:.4g}), its rate {v[i]:.4g} {unit}/s (bound {v_bound[i]:.4g}); "
                         f"kept {kept - 1} steps")
