"""Time series -> tracking metrics, per channel and overall.

Per channel (``result.loop.channels``: x y z yaw pitch roll, then the arm's joints), on the error ``e = r - y``
between the reference the channel tracked and the true coordinate:

* ``rmse`` and ``max_error`` (m or rad);
* ``itae`` = integral of ``t |e| dt`` (m s^2 or rad s^2), t from the start;
* for every reference step of the channel, over its window (until the
  channel's next step, or the end): ``settling_time`` (s, after the step,
  until ``|e|`` stays within 2 % of the step size) and ``overshoot`` (% of
  the step size beyond the new reference, in the step's direction);
  the channel's ``settling_time`` and ``overshoot`` are the worst over its
  steps (``null`` when the channel has no step, or never settles: then
  ``settled`` is false).

Settling time and overshoot have one definition, :func:`step_response`,
vectorised over a batch of rollouts: :func:`step_metrics` here and the
tuning cost (Eq. 41, :mod:`uar_pin.tuning.cost`) both call it.

For pitch and roll the tracked reference is what the attitude loop was given
(the position loop's command plus any offset). Overall: ``diverged``,
``diverged_at`` (s) and ``saturation_fraction`` (attitude updates at which
the allocation, a torque limit or the tilt limit acted); ``failed`` and
``failure`` -- whether the run lost control, and where first: ``{"time": s,
"channel": ..., "reason": "diverged" | "tracking" | "saturation", "detail":
...}`` or ``null`` -- by the rule of :mod:`uar_pin.scenario.health` (a
diverged run has failed; so has one whose tracking error grew beyond its
bound, or whose actuators saturated for most of a window).
"""

from __future__ import annotations

import numpy as np

from .health import assess

__all__ = ["tracked_reference", "channel_metrics", "step_response", "step_metrics", "scenario_metrics",
           "BAND"]

BAND = 0.02  # settling band, fraction of the step size


def tracked_reference(result) -> np.ndarray:
    """(n + 1, channels) reference each channel tracked: pitch/roll include the position loop's commands (the
    channels are the Euler-root coordinates on either root: ``layout.euler``)."""
    ref = result.reference.copy()
    ref[:, result.loop.plant.layout.euler.q["tilt"]] += result.attitude_reference
    return ref


def step_response(t: np.ndarray, y: np.ndarray, target, size, band: float = BAND) -> dict:
    """Settling time and overshoot of a batch of responses to one reference step, over the step's window.

    Parameters
    ----------
    t : ndarray (n,)
        Time of each sample since the step, s (``t[0] >= 0``: the first sample at or after the step).
    y : ndarray (b, n) or (n,)
        The stepped coordinate of each of ``b`` rollouts over the window (m or rad).
    target : float or ndarray (b,)
        The reference after the step (m or rad).
    size : float or ndarray (b,)
        The step, target minus the reference before it (m or rad); nonzero.
    band : float
        Settling band, fraction of ``|size|``.

    Returns
    -------
    dict of ndarray (b,), or of scalars when ``y`` is 1-D
        ``settled`` (bool): the last sample lies within the band;
        ``settling_time`` (s): ``t`` of the first sample after the last one outside the band
        (0 when none is outside; NaN when not settled);
        ``overshoot`` (%): the largest excursion beyond ``target`` in the step's direction, in % of ``|size|``
        (0 when the response never passes the target).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    one = y.ndim == 1
    Y = np.atleast_2d(y)
    b, n = Y.shape
    if t.shape != (n,) or n == 0:
        raise ValueError(f"t {t.shape} and y {y.shape}: expected (n,) and (b, n) with n >= 1")
    target = np.broadcast_to(np.asarray(target, dtype=float), (b,))
    size = np.broadcast_to(np.asarray(size, dtype=float), (b,))
    outside = np.abs(Y - target[:, None]) > band * np.abs(size)[:, None]
    last = np.where(outside.any(axis=1), n - 1 - np.argmax(outside[:, ::-1], axis=1), -1)   # -1: none outside
    settled = last < n - 1
    settling = np.where(settled, np.where(last < 0, 0.0, t[np.minimum(last + 1, n - 1)]), np.nan)
    beyond = np.max((Y - target[:, None]) * np.sign(size)[:, None], axis=1)
    overshoot = np.maximum(0.0, beyond) / np.abs(size) * 100.0
    out = {"settled": settled, "settling_time": settling, "overshoot": overshoot}
    return {k: v[0].item() for k, v in out.items()} if one else out


def step_metrics(t: np.ndarray, y: np.ndarray, target: float, before: float, t_step: float,
                 t_end: float | None = None) -> dict:
    """Settling time (s, 2 % band) and overshoot (%) of ``y`` after a step from ``before`` to ``target`` at ``t_step``.

    ``t`` (n,) in s and ``y`` (n,) in m or rad; the step's window is ``t_step <= t < t_end`` (default: to the
    end). Returns ``time``, ``size``, ``settling_time`` (``None`` when not settled or no step), ``overshoot``
    (``None`` when no step) and ``settled``; the numbers are :func:`step_response`'s.
    """
    size = target - before
    window = (t >= t_step) & (t < (t_end if t_end is not None else np.inf))
    if abs(size) < 1e-12 or not np.any(window):
        return {"time": t_step, "size": size, "settling_time": None, "overshoot": None, "settled": True}
    r = step_response(t[window] - t_step, y[window], target, size)
    return {"time": t_step, "size": size, "settling_time": float(r["settling_time"]) if r["settled"] else None,
            "overshoot": float(r["overshoot"]), "settled": bool(r["settled"])}


def channel_metrics(t: np.ndarray, y: np.ndarray, r: np.ndarray) -> dict:
    """``rmse``, ``max_error`` and ``itae`` of ``y`` tracking ``r`` over ``t`` (s)."""
    e = np.abs(r - y)
    dt = np.diff(t, prepend=t[0])
    return {"rmse": float(np.sqrt(np.mean(e ** 2))), "max_error": float(e.max()),
            "itae": float(np.sum((t - t[0]) * e * dt))}


def scenario_metrics(result, steps=(), failure_rule=None) -> dict:
    """Metrics (module docstring) of a closed-loop run and its reference steps.

    Parameters
    ----------
    result : ClosedLoopResult
        A rollout of :class:`~uar_pin.sim.closedloop.ClosedLoop`.
    steps : sequence of Step
        The reference steps of the scenario (:class:`uar_pin.scenario.spec.Step`), for settling and overshoot.
    failure_rule : FailureRule, optional
        When the run has lost control (:mod:`uar_pin.scenario.health`; a scenario's ``failure_rule``);
        default :data:`~uar_pin.scenario.health.DEFAULT_FAILURE_RULE`.
    """
    t, q = result.t, result.q
    ref = tracked_reference(result)
    failure = assess(result, failure_rule, reference=ref)
    out = {"channels": {}, "diverged": bool(result.diverged), "diverged_at": result.divergence_time,
           "saturation_fraction": result.saturation_fraction, "duration": float(t[-1] - t[0]),
           "failed": failure is not None, "failure": failure}
    for i, c in enumerate(result.loop.channels):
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
