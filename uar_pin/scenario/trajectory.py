"""Reference trajectories: cubic-polynomial joint moves (the paper's Table 4) and smooth position moves.

Table 4 gives the arm's joint angles at 5, 13, 21, 27 and 50 s; "the
trajectories in joint space are planned by the third-order polynomial":
between consecutive knots each joint follows the cubic with zero velocity at
both ends, ``q(s) = q0 + (q1 - q0) (3 s^2 - 2 s^3)``, ``s = (t - t0)/(t1 - t0)``,
and holds its first (last) value before (after) the knots.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["TABLE4", "cubic_through", "table4_joint_references", "minimum_jerk"]

# Table 4: time (s), eps1 (deg), eps2 (deg)
TABLE4 = ((5.0, 0.0, -30.0), (13.0, -60.0, 0.0), (21.0, -60.0, 0.0), (27.0, 0.0, -30.0), (50.0, 0.0, -30.0))


def cubic_through(t: np.ndarray, times, values, order: int = 0) -> np.ndarray:
    """Piecewise cubic through ``(times[k], values[k])`` with zero slope at every knot.

    Parameters
    ----------
    t : array (n,)
        Times, s.
    times : sequence (m,)
        Increasing knot times, s.
    values : array (m,) or (m, d)
        Knot values.

    order : {0, 1, 2}
        The value, its first or its second time derivative.

    Returns
    -------
    ndarray (n,) or (n, d)
    """
    t = np.asarray(t, dtype=float)
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    if times.ndim != 1 or len(times) != len(values) or len(times) < 1:
        raise ValueError(f"times {times.shape} and values {values.shape}: expected as many knots")
    if np.any(np.diff(times) <= 0):
        raise ValueError(f"times={times.tolist()}: expected strictly increasing knot times")
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1)
    k1 = np.minimum(k + 1, len(times) - 1)
    span = np.where(k1 > k, times[k1] - times[k], 1.0)
    s = np.clip((t - times[k]) / span, 0.0, 1.0)
    s = np.where(t < times[0], 0.0, s)
    inside = (t >= times[0]) & (t <= times[-1]) & (k1 > k)
    blend = [3 * s ** 2 - 2 * s ** 3, (6 * s - 6 * s ** 2) / span, (6 - 12 * s) / span ** 2][order]
    if order:
        blend = np.where(inside, blend, 0.0)
    if values.ndim == 2:
        blend = blend[:, None]
    return (values[k] if order == 0 else 0.0) + (values[k1] - values[k]) * blend


def table4_joint_references(t: np.ndarray) -> np.ndarray:
    """Joint references (n, 2) in rad at times ``t`` (s): Table 4 with cubic interpolation."""
    times = [row[0] for row in TABLE4]
    values = np.radians([[row[1], row[2]] for row in TABLE4])
    return cubic_through(t, times, values)


def minimum_jerk(t: np.ndarray, t0: float, t1: float, p0, p1, order: int = 0) -> np.ndarray:
    """Minimum-jerk move from ``p0`` at ``t0`` to ``p1`` at ``t1`` (rest to rest); held outside [t0, t1].

    ``order`` 1 or 2 gives the velocity or the acceleration of the move.
    """
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
        raise ValueError(f"t0={t0!r}, t1={t1!r}: expected finite times with t1 > t0")
    T = t1 - t0
    s = np.clip((np.asarray(t, dtype=float) - t0) / T, 0.0, 1.0)
    blend = [10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5, (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / T,
             (60 * s - 180 * s ** 2 + 120 * s ** 3) / T ** 2][order]
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    return (p0 if order == 0 else 0.0) + np.multiply.outer(blend, p1 - p0)
