"""Scenario -> closed-loop inputs: the reference signals and the input matrix of one scenario.

A :class:`~uar_pin.scenario.spec.Scenario` (a validated file) becomes, on the
time grid ``t = k dt``, the references with their analytic rates and
accelerations (:func:`reference_signals`) and the rows ``W`` the compiled
closed loop reads (:func:`build_inputs`): references, disturbances ``tau_D``
(Eq. 10), wind and gusts, the payload schedule, the true vehicle's scales and
the seeded noise sequences -- and, under flight conditions other than ``ideal``
(:mod:`uar_pin.scenario.conditions`), their series: sensor noise and bias walks (added to the measurement
noise), the rotors' thrust scales, and the wind's velocity (mean wind and Dryden turbulence).
"""

from __future__ import annotations

import math
import threading

import numpy as np

from .spec import Scenario
from ..robot.model import HUB_CHANNELS

__all__ = ["reference_signals", "build_inputs", "shared_inputs_key", "disturbance_columns"]

_GRID_REFERENCES: dict = {}     # the last few scenarios' references on their whole grid (Monte-Carlo trials share one)


def _grid_references(scn: Scenario, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`reference_signals` on the scenario's own grid ``t``, kept for the next scenario with the same
    references (the trials of a campaign differ in their vehicle, noise and gusts, not in their path).

    Keyed by everything :func:`reference_signals` reads; the arrays are read-only (shared).
    """
    key = _reference_key(scn, t)
    if key not in _GRID_REFERENCES:
        if len(_GRID_REFERENCES) >= 4:
            _GRID_REFERENCES.pop(next(iter(_GRID_REFERENCES)))
        signals = reference_signals(scn, t)
        for a in signals:
            a.setflags(write=False)
        _GRID_REFERENCES[key] = signals
    return _GRID_REFERENCES[key]


def _reference_key(scn: Scenario, t: np.ndarray) -> tuple:
    """Everything :func:`reference_signals` reads of a scenario on the grid ``t``."""
    return (tuple(scn.q0()), scn.position_hold, scn.waypoints, scn.joints, tuple(sorted(scn.steps, key=repr)),
            tuple(scn.channels), float(t[0]) if len(t) else 0.0, len(t), float(t[1] - t[0]) if len(t) > 1 else 0.0)


def reference_signals(scn: Scenario, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference, its rate and its acceleration (each (n, channels)) at times ``t``.

    Initial pose, then minimum-jerk waypoints, cubic joint knots, and steps
    (a step has zero rate: no feed-forward kick). The rates and accelerations
    are the analytic derivatives of the moves, for the controllers' feed-forward.
    """
    from .trajectory import cubic_through, minimum_jerk

    channels = scn.channels
    q = {"tilt": slice(channels.index("pitch"), channels.index("roll") + 1), "joints": slice(6, len(channels))}
    ref = np.tile(scn.q0(), (len(t), 1))
    rate, accel = np.zeros_like(ref), np.zeros_like(ref)
    if scn.position_hold == "xyz":
        ref[:, q["tilt"]] = 0.0                      # pitch and roll: offsets on the position loop's commands
    current = {c: ref[0, channels.index(c)] for c in ("x", "y", "z", "yaw")}
    for w in scn.waypoints:
        for c, target in w.targets:
            i = channels.index(c)
            later = t >= w.time
            move = (t[later], w.time, w.time + w.duration, current[c], target)
            ref[later, i] = minimum_jerk(*move)
            rate[later, i] = minimum_jerk(*move, order=1)
            accel[later, i] = minimum_jerk(*move, order=2)
            current[c] = target
    if scn.joints:
        times = [j.time for j in scn.joints]
        knots = np.array([j.angles for j in scn.joints])
        arm = q["joints"]
        ref[:, arm] = cubic_through(t, times, knots)
        rate[:, arm] = cubic_through(t, times, knots, order=1)
        accel[:, arm] = cubic_through(t, times, knots, order=2)
    for s in sorted(scn.steps, key=lambda s: s.time):
        i = channels.index(s.channel)
        later = t >= s.time
        ref[later, i] = s.value
        rate[later, i] = accel[later, i] = 0.0
    return ref, rate, accel


def build_inputs(scn: Scenario, loop, out: np.ndarray | None = None,
                 shared_in_out: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Time grid (n,) and closed-loop inputs (n, nw) of a scenario on ``loop`` (:mod:`uar_pin.sim.closedloop`).

    ``out``: a C-contiguous (n, nw) float64 array to write the inputs into (a Monte-Carlo batch's kept buffer;
    nothing of the size of the inputs is allocated then) -- the same numbers, bitwise. What the trials of a
    campaign share (references, disturbances, constants: :func:`_input_template`) is copied from one template --
    or, with ``shared_in_out``, is already in ``out`` (the caller wrote it there for a scenario of the same
    :func:`shared_inputs_key`, and nothing changed it since): only the trial's own inputs are written then;
    the trial's own block (wind and gusts, payload, scales, noise: next to each other in every row) is made in a
    kept scratch array and copied in one pass; the noise is drawn as ``standard_normal`` and scaled as
    ``normal`` scales it.
    """
    from ..sim.rollout import payload_schedule

    if tuple(loop.channels) != tuple(scn.channels):
        raise ValueError(f"{scn.source}: its channels {list(scn.channels)} are not the loop's {list(loop.channels)}")
    channels, noise, wi = loop.channels, loop.noise_index, loop.w_index
    n = scn.n_steps
    t = np.arange(n) * scn.dt
    W = np.empty((n, loop.nw)) if out is None else out
    if W.shape != (n, loop.nw) or W.dtype != np.float64 or not W.flags.c_contiguous:
        raise ValueError(f"out {W.shape} {W.dtype}: expected a C-contiguous ({n}, {loop.nw}) float64 array")
    # the trial's own block, contiguous in every row: wind, payload, scales, input and measurement noise
    lo, hi = wi["wind"].start, wi["measurement_noise"].stop
    if any(not lo <= wi[k].start < hi for k in _OWN):
        raise ValueError(f"the loop's inputs {list(wi)}: expected {_OWN} next to each other")
    own = _scratch("own", n, hi - lo)
    at = {k: slice(wi[k].start - lo, wi[k].stop - lo) for k in _OWN}
    wind = own[:, at["wind"]]
    wind[:] = np.asarray(scn.wind, dtype=float)
    for gust in scn.gusts:                  # the rows with gust.time <= t < its end (t is increasing)
        wind[np.searchsorted(t, gust.time):np.searchsorted(t, gust.time + gust.duration)] += gust.force
    own[:, at["payload_mass"].start] = payload_schedule(t, scn.payload_mass, scn.grasp_time, scn.release_time)
    own[:, at["mass_scale"].start] = scn.mass_scale
    own[:, at["inertia_scale"].start] = scn.inertia_scale
    rng = np.random.default_rng(scn.seed)
    cols = at["input_noise"].start
    for block, std in ((noise["wrench"], math.sqrt(scn.input_variance)), (noise["arm_torque"],
                                                                          math.sqrt(scn.arm_input_variance))):
        own[:, cols + block.start:cols + block.stop] = _normal(rng, n, block.stop - block.start, std)
    z = _normal(rng, n, len(channels), scn.measurement_std)
    if not shared_in_out:
        np.copyto(W, _input_template(scn, loop, t))
    if not scn.conditions.ideal:                  # its own random streams: the noise above is unchanged
        from .conditions import realise

        series = realise(scn.conditions, scn.seed, n, scn.dt, len(channels), loop.plant.layout.n_rotors)
        z += series["measurement_noise"]
        for k in ("thrust_scale", "wind_velocity"):
            if k in wi:
                W[:, wi[k]] = series[k]
    own[:, at["measurement_noise"]] = z
    W[:, lo:hi] = own
    return t, W


_OWN = ("wind", "payload_mass", "mass_scale", "inertia_scale", "input_noise", "measurement_noise")


_SCRATCH = threading.local()        # each thread's noise array, kept from call to call


def _scratch(name: str, n: int, width: int) -> np.ndarray:
    """This thread's kept (n, width) scratch array ``name`` (valid until its next use)."""
    buf = getattr(_SCRATCH, name, None)
    if buf is None or buf.size < n * width:
        buf = np.empty(max(n * width, 8 * n))
        setattr(_SCRATCH, name, buf)
    return buf[:n * width].reshape(n, width)


def _normal(rng, n: int, width: int, std: float) -> np.ndarray:
    """``rng.normal(0.0, std, (n, width))``, bitwise (``0 + std z`` per draw, in the same order), drawn into this
    thread's kept scratch array (valid until the next call)."""
    z = _scratch("noise", n, width)
    rng.standard_normal(out=z)
    np.multiply(z, std, out=z)
    np.add(z, 0.0, out=z)             # as normal's 0 + std z: a -0.0 becomes 0.0
    return z


_TEMPLATES: dict = {}       # the last few scenarios' shared inputs (the trials of a campaign share one)


def shared_inputs_key(scn: Scenario, loop) -> tuple:
    """What the inputs a scenario shares with the trials of its campaign depend on (:func:`_input_template`):
    equal keys, equal shared inputs."""
    t = np.arange(scn.n_steps) * scn.dt
    return (_reference_key(scn, t), scn.disturbances, scn.position_hold, scn.conditions.ideal,
            tuple((k, s.start, s.stop) for k, s in loop.w_index.items()), tuple(disturbance_columns(loop).items()))


def disturbance_columns(loop) -> dict[str, int]:
    """The column of the closed loop's ``tau_D`` (the plant's nv coordinates) a scenario's disturbance on each channel
    goes to. On the Euler root the channel's own coordinate: a force along the world x, y, z axes, a torque about the
    yaw, pitch and roll joints' axes, a joint torque. On the free-flyer root, whose nv coordinates are the hub's body
    twist ``[v_B, omega_B]`` then the joints: x, y, z a force along the body axes, yaw, pitch, roll a torque about the
    body z, y and x axes -- the same as on the Euler root at a level, unyawed hub -- and the joints' own."""
    channels = loop.channels
    if loop.plant.layout.root == "euler":
        return {c: i for i, c in enumerate(channels)}
    body = dict(zip(HUB_CHANNELS, (0, 1, 2, 5, 4, 3)))                       # -> [v_B, omega_B]
    return {c: body[c] if k < len(HUB_CHANNELS) else k for k, c in enumerate(channels)}


def _input_template(scn: Scenario, loop, t: np.ndarray) -> np.ndarray:
    """The inputs a campaign's trials share, (n, nw), read-only: references with their rates and accelerations,
    the disturbances ``tau_D``, ``horizontal``, every other input at its default (:data:`uar_pin.sim.closedloop.W_DEFAULTS`) or 0 --
    :meth:`ClosedLoop.inputs` of those signals. Keyed by all it reads (the scenario's references,
    disturbances and hold, the loop's input layout)."""
    key = shared_inputs_key(scn, loop)
    if key not in _TEMPLATES:
        if len(_TEMPLATES) >= 2:
            _TEMPLATES.pop(next(iter(_TEMPLATES)))
        channels = loop.channels
        ref, ref_rate, ref_accel = _grid_references(scn, t)
        tau_D = np.zeros((len(t), len(channels)))
        column = disturbance_columns(loop)
        for d in scn.disturbances:
            tau_D[(t >= d.time) & (t < d.time + d.duration), column[d.channel]] += d.value
        W = loop.inputs(len(t), reference=ref, reference_rate=ref_rate, reference_accel=ref_accel, tau_D=tau_D,
                        horizontal=1.0 if scn.position_hold == "xyz" else 0.0)
        W.setflags(write=False)
        _TEMPLATES[key] = W
    return _TEMPLATES[key]
