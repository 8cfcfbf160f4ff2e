"""Time series -> tracking metrics, per channel and overall.

Per channel (x y z yaw pitch roll eps1 eps2), on the error ``e = r - y``
between the reference the channel tracked and the true coordinate:

* ``rmse`` and ``max_error`` (m or rad);
* ``itae`` = integral of ``t |e| dt`` (m s^2 or rad s^2), t from the start;
* for every reference step of the channel: ``settling_time`` (s, after the
  step, until ``|e|`` stays within 2 % of the step size) and ``overshoot``
  (% of the step size beyond the new reference, in the step's direction);
  the channel's ``settling_time`` and ``overshoot`` are the worst over its
  steps (``null`` when the channel has no step, or never settles: then
  ``settled`` is false).

For pitch and roll the tracked reference is what the attitude loop was given
(the position loop's command plus any offset). Overall: ``diverged``,
``diverged_at`` (s) and ``saturation_fraction`` (attitude updates at which
the allocation, a torque limit or the tilt limit acted).
"""

from __future__ import annotations

import numpy as np

from ..control.gains import CHANNELS

__all__ = ["tracked_reference", "channel_metrics", "step_metrics", "scenario_metrics", "BAND"]

BAND = 0.02  # settling band, fraction of the step size


def tracked_reference(result) -> np.ndarray:
    """(n + 1, 8) reference each channel tracked: pitch/roll include the position loop's commands."""
    ref = result.reference.copy()
    ref[:, 4:6] += result.attitude_reference
    return ref


def step_metrics(t: np.ndarray, y: np.ndarray, target: float, before: float, t_step: float,
                 t_end: float | None = None) -> dict:
    """Settling time (s, 2 % band) and overshoot (%) of ``y`` after a step from ``before`` to ``target`` at ``t_step``."""
    size = target - before
    window = (t >= t_step) & (t < (t_end if t_end is not None else np.inf))
    if abs(size) < 1e-12 or not np.any(window):
        return {"time": t_step, "size": size, "settling_time": None, "overshoot": None, "settled": True}
    tw, yw = t[window], y[window]
    outside = np.flatnonzero(np.abs(yw - target) > BAND * abs(size))
    settled = outside.size == 0 or outside[-1] < len(yw) - 1
    settling = 0.0 if outside.size == 0 else float(tw[min(outside[-1] + 1, len(tw) - 1)] - t_step)
    beyond = (yw - target) * np.sign(size)
    return {"time": t_step, "size": size, "settling_time": settling if settled else None,
            "overshoot": float(max(0.0, beyond.max()) / abs(size) * 100.0), "settled": bool(settled)}


def channel_metrics(t: np.ndarray, y: np.ndarray, r: np.ndarray) -> dict:
    """``rmse``, ``max_error`` and ``itae`` of ``y`` tracking ``r`` over ``t`` (s)."""
    e = np.abs(r - y)
    dt = np.diff(t, prepend=t[0])
    return {"rmse": float(np.sqrt(np.mean(e ** 2))), "max_error": float(e.max()),
            "itae": float(np.sum((t - t[0]) * e * dt))}


def scenario_metrics(result, steps=()) -> dict:
    """Metrics (module docstring) of a :class:`~uar_pin.closedloop.ClosedLoopResult` and its reference steps."""
    t, q = result.t, result.q
    ref = tracked_reference(result)
    out = {"channels": {}, "diverged": bool(result.diverged), "diverged_at": result.divergence_time,
           "saturation_fraction": result.saturation_fraction, "duration": float(t[-1] - t[0])}
    for i, c in enumerate(CHANNELS):
        m = channel_metrics(t, q[:, i], ref[:, i])
        own = sorted((s for s in steps if s.channel == c), key=lambda s: s.time)
        m["steps"] = []
        for k, s in enumerate(own):
            before_idx = np.flatnonzero(t < s.time)
            before = float(result.reference[before_idx[-1], i]) if before_idx.size else float(result.reference[0, i])
            t_next = own[k + 1].time if k + 1 < len(own) else None
            m["steps"].append(step_metrics(t, q[:, i], s.value, before, s.time, t_next))
        timed = [s for s in m["steps"] if s["overshoot"] is not None]
        m["settled"] = all(s["settled"] for s in m["steps"])
        m["settling_time"] = (max(s["settling_time"] for s in timed) if timed and m["settled"] else None)
        m["overshoot"] = max((s["overshoot"] for s in timed), default=None)
        out["channels"][c] = m
    return out
