"""The sensors inside the compiled closed loop: latency (a delay line) and sample-and-hold at the sensor rate.

The controller of :mod:`uar_pin.sim.closedloop` measures the Euler-root coordinates ``y = [x, y, z, psi,
theta, phi, joints]`` (plus the ``measurement_noise`` input). With a :class:`Sensing`, each group of them --
``position`` (3), ``attitude`` (3), ``joints`` -- reaches it the way a real sensor delivers it:

* **rate**: a new sample every ``period`` plant steps (a counter in the state); in between the controller
  reads the last sample (sample-and-hold);
* **latency** of ``delay`` plant steps: a delay line in the closed-loop state, so that the sample read at
  step ``m`` is the measurement taken at ``m - delay``. Only the measurements that will be read are kept:
  those taken at the steps ``j`` with ``(j + delay) mod period == 0``, ``ceil(delay / period)`` of them
  (a shift register that moves only at those steps) -- a 50 ms GNSS fix read at 10 Hz costs one slot, not 50.

So at step ``k`` the controller reads ``y_noisy(m period - delay)`` for the latest ``m`` with
``m period <= k``, where the counter starts at 0 (a sample at step 0). Latency ``L`` seconds is
``delay = round(L / dt)`` steps and a rate ``f`` Hz is ``period = round(1 / (f dt))`` steps
(:func:`steps_of`; the conditions' validation requires ``1 / (f dt)`` to be whole).

The state block (``Sensing.layout``): ``seen`` (every coordinate: what the controller read at the last step,
so that a result shows it), then per group with a delay its line ``line_<group>`` (``ceil(delay / period)``
rows of the group, newest first), per group sampled slower than the plant its counter ``count_<group>``
(the step modulo ``period``). Everything starts
at the initial measurement (:meth:`Sensing.initial_state`), as a sensor that has been running at rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .plant import PlantError, layout

__all__ = ["Sensing", "GROUPS", "steps_of", "group_slices"]

GROUPS = ("position", "attitude", "joints")


def group_slices(n_channels: int) -> dict:
    """``{group: slice}`` of the measured Euler-root coordinates (position 0:3, attitude 3:6, joints 6:)."""
    return {"position": slice(0, 3), "attitude": slice(3, 6), "joints": slice(6, n_channels)}


def steps_of(seconds: float, dt: float) -> int:
    """``round(seconds / dt)``: a duration in plant steps."""
    return int(round(seconds / dt))


@dataclass(frozen=True)
class Sensing:
    """The sensor model of a closed loop: per group, a sample period and a delay, in plant steps.

    Attributes
    ----------
    n_channels : int
        Measured coordinates (``len(robot.channels)``: 6 + joints).
    period : dict
        ``{group: int >= 1}``: a new sample every that many plant steps (1: every step).
    delay : dict
        ``{group: int >= 0}``: plant steps from measurement to controller (0: none).
    """

    n_channels: int
    period: dict
    delay: dict

    def __post_init__(self):
        for g in GROUPS:
            if not (isinstance(self.period.get(g), int) and self.period[g] >= 1):
                raise PlantError(f"sensing period[{g!r}] = {self.period.get(g)!r}: expected an integer >= 1 (steps)")
            if not (isinstance(self.delay.get(g), int) and self.delay[g] >= 0):
                raise PlantError(f"sensing delay[{g!r}] = {self.delay.get(g)!r}: expected an integer >= 0 (steps)")

    @staticmethod
    def of(n_channels: int, dt: float, rate_hz: dict, latency_s: dict) -> "Sensing":
        """From rates (Hz; None: every plant step) and latencies (s) per group at the plant step ``dt`` (s)."""
        period = {g: 1 if rate_hz[g] is None else max(1, int(round(1.0 / (rate_hz[g] * dt)))) for g in GROUPS}
        return Sensing(n_channels, period, {g: steps_of(latency_s[g], dt) for g in GROUPS})

    @property
    def ideal(self) -> bool:
        """Every group sampled every step without delay: the closed loop then needs no sensor state."""
        return all(self.period[g] == 1 and self.delay[g] == 0 for g in GROUPS)

    def _sizes(self) -> dict:
        return {g: s.stop - s.start for g, s in group_slices(self.n_channels).items()}

    def slots(self, group: str) -> int:
        """Measurements of ``group`` the delay line holds: ``ceil(delay / period)``."""
        return -(-self.delay[group] // self.period[group])

    @property
    def layout(self) -> tuple[dict, int]:
        """``({block: slice}, size)`` of the sensor state (module docstring)."""
        sizes = self._sizes()
        blocks = [("seen", self.n_channels)]
        blocks += [(f"line_{g}", self.slots(g) * sizes[g]) for g in GROUPS if self.delay[g] > 0 and sizes[g]]
        blocks += [(f"count_{g}", 1) for g in GROUPS if self.period[g] > 1 and sizes[g]]
        return layout(blocks)

    @property
    def n_state(self) -> int:
        return self.layout[1]

    def initial_state(self, y0: np.ndarray) -> np.ndarray:
        """The sensor state at rest at the measurement ``y0`` (channels): lines full of it, counters at 0."""
        index, n = self.layout
        s = np.zeros(n)
        y0 = np.asarray(y0, dtype=float)
        s[index["seen"]] = y0
        for g, sl in group_slices(self.n_channels).items():
            if f"line_{g}" in index:
                s[index[f"line_{g}"]] = np.tile(y0[sl], self.slots(g))
        return s

    def step(self, s, y):
        """``(s_next, y_read)``: one plant step of the sensors from their state ``s`` given the noisy measurement
        ``y`` (channels) taken now; ``y_read`` is what the controller reads (CasADi)."""
        index, _ = self.layout
        parts = {"seen": None}
        read = []
        for g, sl in group_slices(self.n_channels).items():
            n = sl.stop - sl.start
            if n == 0:
                continue
            now = y[sl]
            N, D = self.period[g], self.delay[g]
            c = s[index[f"count_{g}"]] if f"count_{g}" in index else None      # the step modulo N
            if f"line_{g}" in index:
                K = self.slots(g)
                line = s[index[f"line_{g}"]]                # newest first; the oldest was taken at m - D
                arrived = line[(K - 1) * n:]
                shifted = ca.vertcat(now, line[:(K - 1) * n])
                if c is None:                               # sampled every step: the line moves every step
                    parts[f"line_{g}"] = shifted
                else:                                       # it moves when a measurement to be read is taken
                    take = ca.fabs(c - (-D) % N) < 0.5
                    parts[f"line_{g}"] = ca.if_else(take, shifted, line)
            else:
                arrived = now
            if c is not None:
                value = ca.if_else(c < 0.5, arrived, s[index["seen"]][sl])
                parts[f"count_{g}"] = ca.if_else(c + 1 >= N, 0.0, c + 1)
            else:
                value = arrived
            read.append(value)
        y_read = ca.vertcat(*read)
        parts["seen"] = y_read
        s_next = ca.vertcat(*[parts[name] for name in sorted(index, key=lambda k: index[k].start)])
        return s_next, y_read

