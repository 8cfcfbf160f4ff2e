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

import numpy as np

from .spec import Scenario

__all__ = ["reference_signals", "build_inputs"]

_GRID_REFERENCES: dict = {}     # the last few scenarios' references on their whole grid (Monte-Carlo trials share one)


def _grid_references(scn: Scenario, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`reference_signals` on the scenario's own grid ``t``, kept for the next scenario with the same
    references (the trials of a campaign differ in their vehicle, noise and gusts, not in their path).

    Keyed by everything :func:`reference_signals` reads; the arrays are read-only (shared).
    """
    key = (tuple(scn.q0()), scn.position_hold, scn.waypoints, scn.joints, tuple(sorted(scn.steps, key=repr)),
           tuple(scn.channels), float(t[0]) if len(t) else 0.0, len(t), float(t[1] - t[0]) if len(t) > 1 else 0.0)
    if key not in _GRID_REFERENCES:
        if len(_GRID_REFERENCES) >= 4:
            _GRID_REFERENCES.pop(next(iter(_GRID_REFERENCES)))
        signals = reference_signals(scn, t)
        for a in signals:
            a.setflags(write=False)
        _GRID_REFERENCES[key] = signals
    return _GRID_REFERENCES[key]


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


def build_inputs(scn: Scenario, loop) -> tuple[np.ndarray, np.ndarray]:
    """Time grid (n,) and closed-loop inputs (n, nw) of a scenario on ``loop`` (:mod:`uar_pin.sim.closedloop`)."""
    from ..sim.rollout import payload_schedule

    if tuple(loop.channels) != tuple(scn.channels):
        raise ValueError(f"{scn.source}: its channels {list(scn.channels)} are not the loop's {list(loop.channels)}")
    channels, noise = loop.channels, loop.noise_index

    n = scn.n_steps
    t = np.arange(n) * scn.dt
    ref, ref_rate, ref_accel = _grid_references(scn, t)
    wind = np.tile(np.asarray(scn.wind, dtype=float), (n, 1))
    for gust in scn.gusts:
        wind[(t >= gust.time) & (t < gust.time + gust.duration)] += gust.force
    tau_D = np.zeros((n, len(channels)))
    for d in scn.disturbances:
        tau_D[(t >= d.time) & (t < d.time + d.duration), channels.index(d.channel)] += d.value
    rng = np.random.default_rng(scn.seed)
    noise_in = np.zeros((n, loop.w_index["input_noise"].stop - loop.w_index["input_noise"].start))
    wrench, arm = noise["wrench"], noise["arm_torque"]
    noise_in[:, wrench] = rng.normal(0.0, math.sqrt(scn.input_variance), (n, wrench.stop - wrench.start))
    noise_in[:, arm] = rng.normal(0.0, math.sqrt(scn.arm_input_variance), (n, arm.stop - arm.start))
    noise_meas = rng.normal(0.0, scn.measurement_std, (n, len(channels)))
    extra = {}
    if not scn.conditions.ideal:                  # its own random streams: the noise above is unchanged
        from .conditions import realise

        series = realise(scn.conditions, scn.seed, n, scn.dt, len(channels), loop.plant.layout.n_rotors)
        noise_meas = noise_meas + series["measurement_noise"]
        extra = {k: series[k] for k in ("thrust_scale", "wind_velocity") if k in loop.w_index}
    W = loop.inputs(n, **extra, reference=ref, reference_rate=ref_rate, reference_accel=ref_accel, tau_D=tau_D,
                    wind=wind,
                    payload_mass=payload_schedule(t, scn.payload_mass, scn.grasp_time, scn.release_time),
                    mass_scale=scn.mass_scale, inertia_scale=scn.inertia_scale, input_noise=noise_in,
                    measurement_noise=noise_meas, horizontal=1.0 if scn.position_hold == "xyz" else 0.0)
    return t, W
