"""The tuning cost (Eq. 41) and its search space, on batches of compiled rollouts (the config: :mod:`.config`).

**Cost.** For one gain set, on a loop's scenario (a sequence of reference
steps on the loop's channels), summed over the steps ``k``, each on its own
clock ``t' = t - t_k`` over its window ``[t_k, t_(k+1))`` (the last one until
the scenario's end)::

    F = sum_k  c1 int t'|e| dt'  +  c2 int u^2 dt'  +  c3 t_s  +  c4 o_s        (Eq. 41)

* ``e``: tracking error of *every* channel of the loop (m or rad) -- a roll
  step that upsets pitch pays for it;
* ``u``: the input each of the loop's channels applied (``u_app`` of the
  cascade: after saturation, N or N m) minus its hover value (the weight on
  z), so that holding the vehicle up is not "effort";
* ``t_s``: settling time of the stepped channel (s, until ``|e|`` stays within
  ``band`` x the step size), ``o_s`` its overshoot (% of the step size), as in
  :mod:`uar_pin.scenario.metrics`.

The integrals are rectangle sums over the 1 ms states, as in
:func:`uar_pin.scenario.metrics.channel_metrics`. A step that has not settled by the
end of its window gets ``t_s`` = the window and ``unsettled_penalty`` on top.
A rollout that leaves the plant's physical bounds (``first_bad >= 0``) costs
``diverged_cost x (2 - t_div / duration)`` -- finite, and worse the earlier it
diverged, so that an optimizer still sees a slope -- and every other cost is
capped at ``diverged_cost``: a diverged gain set never beats one that flew.

**Search space.** Each tuned channel contributes three coordinates, given in
the config as factor ranges (:data:`uar_pin.tuning.config.DEFAULT_CONFIG`): LADRC ``wc`` (x the
default ``wc``), ``wo_ratio`` (``wo / wc``) and ``b0`` (x the nominal
``b0``); PID ``kp``, ``ki``, ``kd`` (x the bandwidth-matched default; the
derivative filter ``tf`` stays at its default ``1 / (10 wc)``: it is a noise
filter, not a performance knob, and tuning it without noise in the scenario
would only push it to its bound). The optimizers see the unit cube ``[0, 1]^D``
mapped *log-uniformly* onto the ranges (``value = lo (hi / lo)^u``): gains are
scale parameters, and a factor of 2 up should be as far as a factor of 2 down.
Gains are tuned per channel (pitch and roll have different inertias, yaw
another bandwidth), not shared per loop; the other loops keep their defaults.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..control.gains import (
    DEFAULT_WO_RATIO,
    LOOPS,
    CascadeGains,
    default_gains,
)
from ..sim.plant import channel_hover_pose
from .config import TuningConfig, TuningError, load_config
from ..control.kinds import controller_kind, kind_names

__all__ = ["SearchSpace", "TuningProblem", "tuning_problem"]


# ------------------------------------------------------------------------------------------------------------------
# search space


class SearchSpace:
    """Unit cube ``[0, 1]^D`` <-> gain sets of the tuned channels (log-uniform factor ranges, module docstring).

    Parameters
    ----------
    defaults : CascadeGains
        The built-in gains: the reference of every factor, and the gains of every channel not tuned.
    channels : tuple of str
        Tuned channels.
    box : dict
        ``{key: (lo, hi)}`` factor ranges (the controller kind's ``tuning_keys``), the same for every channel, or
        ``{channel: {key: (lo, hi)}}``, one box per tuned channel (channels of several loops).
    """

    def __init__(self, defaults: CascadeGains, channels: tuple, box: dict):
        self.defaults = defaults
        self.kind = defaults.kind
        self.channels = tuple(channels)
        self.law = controller_kind(self.kind)
        self.keys = self.law.tuning_keys
        self.names = [f"{c}.{k}" for c in self.channels for k in self.keys]
        per_channel = set(box) == set(self.channels) and not set(box) & set(self.keys)
        ranges = {c: box[c] if per_channel else box for c in self.channels}
        self.factor_lo = np.array([ranges[c][k][0] for c in self.channels for k in self.keys])
        self.factor_hi = np.array([ranges[c][k][1] for c in self.channels for k in self.keys])
        self._log_lo = np.log(self.factor_lo)
        self._log_span = np.log(self.factor_hi) - self._log_lo
        self.dim = len(self.names)
        self.default_factors = np.array([self._default_factor(c, k) for c in self.channels for k in self.keys])

    def _default_factor(self, channel: str, key: str) -> float:
        g = self.defaults.channels[channel]
        if key == "wo_ratio":
            return g.wo / g.wc
        return 1.0

    def factors(self, u: np.ndarray) -> np.ndarray:
        """Factors (D,) of a point ``u`` of the unit cube (clipped to it)."""
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        return np.exp(self._log_lo + u * self._log_span)

    def point(self, factors: np.ndarray) -> np.ndarray:
        """Unit-cube point of ``factors`` (clipped to the box)."""
        f = np.clip(np.asarray(factors, dtype=float), self.factor_lo, self.factor_hi)
        span = np.where(self._log_span > 0, self._log_span, 1.0)
        return np.where(self._log_span > 0, (np.log(f) - self._log_lo) / span, 0.0)

    @property
    def default_point(self) -> np.ndarray:
        """The default gains in the cube (clipped into the box when a default lies outside it)."""
        return self.point(self.default_factors)

    def gains(self, u: np.ndarray) -> CascadeGains:
        """The full cascade gains of point ``u``: tuned channels from ``u``, every other channel at its default."""
        f = self.factors(u).reshape(len(self.channels), len(self.keys))
        changes = {}
        for c, fc in zip(self.channels, f):
            changes[c] = self.law.factors_to_gains(self.defaults.channels[c], fc)
        return self.defaults.with_channels(**changes)

    def values(self, u: np.ndarray) -> dict:
        """The tuned gains of point ``u`` in their own units: ``{channel: {wo, wc, b0} or {kp, ki, kd, tf}}``."""
        g = self.gains(u)
        return {c: {k: float(v) for k, v in vars(g.channels[c]).items()} for c in self.channels}

    def bounds(self) -> dict:
        """The box in the gains' own units, per channel: ``{channel: {gain: [lo, hi]}}``, and as factors."""
        out = {}
        for c in self.channels:
            d = self.defaults.channels[c]
            lo = dict(zip(self.keys, self.factor_lo[[self.names.index(f"{c}.{k}") for k in self.keys]]))
            hi = dict(zip(self.keys, self.factor_hi[[self.names.index(f"{c}.{k}") for k in self.keys]]))
            out[c] = self.law.factor_bounds(d, lo, hi)
            out[c]["factors"] = {k: [float(lo[k]), float(hi[k])] for k in self.keys}
            out[c] = {k: ([float(x) for x in v] if isinstance(v, list) else v) for k, v in out[c].items()}
        return out


# ------------------------------------------------------------------------------------------------------------------
# the problem: scenario + cost on the compiled closed loop


class TuningProblem:
    """One loop's tuning problem: scenario inputs, search space and the batched cost on the compiled closed loop.

    Build with :func:`tuning_problem`. :meth:`evaluate` takes a batch of
    unit-cube points and returns their costs, running the rollouts as
    batches of compiled closed loops on all cores (``engine.run_batch``).
    """

    CLUSTER_CHUNK = 64

    def __init__(self, loop, config: TuningConfig, loop_name: str, robot):
        if loop_name not in LOOPS:
            raise TuningError(f"loop = {loop_name!r}: expected one of {list(LOOPS)}")
        self.loop = loop
        self.config = config
        self.loop_name = loop_name
        self.lc = config.loops[loop_name]
        self.kind = loop.kind
        self.robot = robot
        self.defaults = default_gains(robot, self.kind)
        self.space = SearchSpace(self.defaults, self.lc.channels, self.lc.box[self.kind])
        self.dt = loop.dt
        self.n = int(round(self.lc.duration / self.dt))
        self.t = np.arange(self.n + 1) * self.dt
        self.channels = robot.channels
        self.W = self._inputs()
        ref = loop.w_index["reference"]
        self.reference = np.vstack([self.W[:, ref], self.W[-1:, ref]])      # at each state's time (n + 1, channels)
        self.cols = [self.channels.index(c) for c in robot.loops[loop_name]]   # every channel of the loop is scored
        idx = loop.cascade.index
        NX = loop.plant.layout.nx                                             # noqa: N806
        self._u_col = [NX + idx["u_app"].start + j for j in self.cols]
        self._ref_att_col = NX + idx["ref_att"].start                      # pitch, roll commands of the position loop
        self._windows = self._step_windows()
        self._accumulated = None
        # points per task when a batch runs on a cluster (uar_pin.tuning.distributed): a point's cost does not
        # depend on how its batch is split -- lanes are bitwise the scalar loop (uar_pin.sim.lanes)
        self.chunk = self.CLUSTER_CHUNK

    # -- scenario --------------------------------------------------------------------------------------------------
    def _inputs(self) -> np.ndarray:
        lc, n = self.lc, self.n
        t = np.arange(n) * self.dt
        ref = np.tile(channel_hover_pose(self.channels), (n, 1))
        for s in lc.steps:
            ref[t >= s.time - 1e-12, self.channels.index(s.channel)] = s.value
        rng = np.random.default_rng(lc.noise_seed)
        block = self.loop.w_index["input_noise"]
        noise_in = np.zeros((n, block.stop - block.start))
        wrench = self.loop.noise_index["wrench"]
        noise_in[:, wrench] = rng.normal(0.0, math.sqrt(lc.input_variance), (n, wrench.stop - wrench.start))
        noise_meas = rng.normal(0.0, lc.measurement_std, (n, len(self.channels)))
        return self.loop.inputs(n, reference=ref, input_noise=noise_in, measurement_noise=noise_meas,
                                horizontal=1.0 if lc.position_hold == "xyz" else 0.0)

    def _step_windows(self):
        out = []
        ref = channel_hover_pose(self.channels)
        ends = [s.time for s in self.lc.steps[1:]] + [self.lc.duration]
        for s, end in zip(self.lc.steps, ends):
            i0 = int(np.searchsorted(self.t, s.time - 1e-12))
            i1 = int(np.searchsorted(self.t, end - 1e-12)) if end < self.lc.duration else self.n + 1
            j = self.channels.index(s.channel)
            out.append({"channel": s.channel, "col": self.cols.index(j), "i0": i0, "i1": i1, "time": s.time,
                        "target": s.value, "size": s.value - ref[j]})
            ref[j] = s.value
        return out

    @property
    def steps(self):
        """The scenario's steps as :class:`uar_pin.scenario.Step` (for :func:`uar_pin.scenario.metrics.scenario_metrics`)."""
        from ..scenario.spec import Step
        return tuple(Step(s.channel, s.time, s.value) for s in self.lc.steps)

    # -- evaluation ------------------------------------------------------------------------------------------------
    def initial_state(self, gains: CascadeGains) -> np.ndarray:
        return self.loop.initial_state(gains)          # at rest at the hover start

    def simulate_states(self, gain_sets: list) -> tuple[np.ndarray, np.ndarray]:
        """Every state of the rollouts of ``gain_sets`` (list of :class:`CascadeGains`) in one batch call."""
        X0 = np.stack([self.initial_state(g) for g in gain_sets])
        P = np.stack([self.loop.parameters(g) for g in gain_sets])
        return self.loop.engine.run_batch(X0, self.W[None], P, keep="all")

    def evaluate(self, U: np.ndarray) -> np.ndarray:
        """Costs (b,) of unit-cube points ``U`` (b, D): one batch of compiled rollouts on all cores, the cost summed
        inside them (:meth:`cost_of_gains`); always finite."""
        U = np.atleast_2d(np.asarray(U, dtype=float))
        return np.array([r["cost"] for r in self.cost_of_gains([self.space.gains(u) for u in U])])

    def evaluate_gains(self, gains: CascadeGains) -> dict:
        """Cost and its terms (:meth:`cost_of_batch`'s dict) of one full gain set."""
        return self.cost_of_gains([gains])[0]

    def simulate(self, gains: CascadeGains):
        """One rollout of the scenario with ``gains`` as a :class:`~uar_pin.sim.closedloop.ClosedLoopResult`."""
        return self.loop.run(self.initial_state(gains), self.W, gains)

    def cost_of_states(self, X: np.ndarray, first_bad: int) -> dict:
        """Eq. 41 on one rollout's states ``X`` (n + 1, nx): ``{"cost", "diverged", "steps": [terms per step]}``."""
        return self.cost_of_batch(np.asarray(X)[None], np.array([int(first_bad)]))[0]

    def cost_of_batch(self, states: np.ndarray, first_bad: np.ndarray) -> list[dict]:
        """Eq. 41 on a batch of rollouts, vectorised over the batch.

        Parameters
        ----------
        states : ndarray (b, n + 1, nx)
            Every state of each rollout (:meth:`simulate_states`); rows from a rollout's first bad state on
            are not read.
        first_bad : ndarray (b,) of int
            Index of each rollout's first state outside the plant's bounds, -1 if none.

        Returns
        -------
        list of dict
            Per rollout: ``cost``, ``diverged`` (and ``diverged_at``, s, when it did) and ``steps``, the terms of
            each step (``itae``, ``effort``, ``settling_time`` in s, ``overshoot`` in %, ``settled``, ``cost``).
            ``settling_time`` and ``overshoot`` are :func:`uar_pin.scenario.metrics.step_response`'s over the
            step's window; a step not settled by the window's end gets ``t_s`` = the window's length and
            ``unsettled_penalty`` on top (module docstring).
        """
        from ..scenario.metrics import step_response

        first_bad = np.asarray(first_bad, dtype=np.int64).reshape(-1)
        flew = np.flatnonzero(first_bad < 0)
        m = flew.size
        if m == 0:
            return self._combine(first_bad, flew, [])
        X = states if m == len(first_bad) else states[flew]
        q = self.scored(X)                                                  # (m, n + 1, k)
        ref = np.broadcast_to(self.reference[:, self.cols], q.shape).copy()
        if self.loop_name == "attitude":       # pitch and roll track the position loop's command plus the reference
            for k, j in enumerate(self.cols):
                if j in (4, 5):
                    ref[:, :, k] += X[:, :, self._ref_att_col + (j - 4)]
        u = X[:, :, self._u_col]
        u = u - u[:, :1]
        e = np.abs(ref - q)
        terms = []
        for w in self._windows:
            i0, i1 = w["i0"], w["i1"]
            tw = self.t[i0:i1] - w["time"]
            r = step_response(tw, q[:, i0:i1, w["col"]], w["target"], w["size"], self.config.band)
            terms.append({"itae": np.sum((tw[None, :, None] * e[:, i0:i1]).reshape(m, -1), axis=1) * self.dt,
                          "effort": np.sum((u[:, i0:i1] ** 2).reshape(m, -1), axis=1) * self.dt,
                          "settled": r["settled"], "settling_time": r["settling_time"], "overshoot": r["overshoot"]})
        return self._combine(first_bad, flew, terms)

    def scored(self, X: np.ndarray) -> np.ndarray:
        """The loop's scored channels (``cols``: m or rad, the Euler-root coordinates the controller measures) in
        closed-loop states ``X`` (..., nx): on the Euler root those columns of the state; on the free-flyer root
        the continuous Euler view (:meth:`uar_pin.sim.closedloop.ClosedLoop.euler_states`), not the quaternion."""
        X = np.asarray(X)
        if self.loop.plant.layout.root == "euler":
            return X[..., self.cols]
        q, _ = self.loop.euler_states(X.reshape(-1, X.shape[-1]))
        return q[:, self.cols].reshape(*X.shape[:-1], len(self.cols))

    def accumulated(self):
        """The cost summed inside the compiled rollout (:class:`uar_pin.tuning.accumulate.AccumulatedCost`; compiled
        on first use)."""
        if self._accumulated is None:
            from .accumulate import AccumulatedCost

            self._accumulated = AccumulatedCost(self)
        return self._accumulated

    def cost_of_gains(self, gain_sets: list) -> list[dict]:
        """Eq. 41 of each gain set (list of :class:`CascadeGains`), summed inside the compiled rollouts: the dicts
        of :meth:`cost_of_batch`, equal to it up to the integrals' order of summation (``tests/tuning``)."""
        acc = self.accumulated()
        raw, first_bad = acc.terms(gain_sets)
        flew = np.flatnonzero(first_bad < 0)
        terms = []
        for k, w in enumerate(self._windows):
            last = raw["last"][flew, k]
            settled = last < w["i1"] - 1
            t_after = self.t[np.clip(last + 1, 0, self.n)] - w["time"]     # the first state after the last outside
            terms.append({"itae": raw["itae"][flew, k], "effort": raw["effort"][flew, k], "settled": settled,
                          "settling_time": np.where(settled, np.where(last < 0, 0.0, t_after), np.nan),
                          "overshoot": np.maximum(0.0, raw["beyond"][flew, k]) / abs(w["size"]) * 100.0})
        return self._combine(first_bad, flew, terms)

    def _combine(self, first_bad: np.ndarray, flew: np.ndarray, terms: list[dict]) -> list[dict]:
        """Eq. 41 from each window's terms over the rollouts that flew (``flew``: their indices), the divergence cost
        for the others (module docstring)."""
        cfg = self.config
        T = self.lc.duration
        out: list = [None] * len(first_bad)
        for i in np.flatnonzero(first_bad >= 0):
            t_div = int(first_bad[i]) * self.dt
            out[i] = {"cost": float(cfg.diverged_cost * (2.0 - min(t_div, T) / T)), "diverged": True,
                      "diverged_at": float(t_div), "steps": []}
        if flew.size == 0:
            return out
        c1, c2, c3, c4 = self.lc.weights
        m = flew.size
        total = np.zeros(m)
        rows = [[] for _ in range(m)]
        for w, r in zip(self._windows, terms):
            settled = r["settled"]
            ts = np.where(settled, r["settling_time"], (w["i1"] - w["i0"]) * self.dt)     # unsettled: the whole window
            f = c1 * r["itae"] + c2 * r["effort"] + c3 * ts + c4 * r["overshoot"] + np.where(settled, 0.0,
                                                                                             cfg.unsettled_penalty)
            for i in range(m):
                rows[i].append({"channel": w["channel"], "time": w["time"], "itae": float(r["itae"][i]),
                                "effort": float(r["effort"][i]), "settling_time": float(ts[i]),
                                "overshoot": float(r["overshoot"][i]), "settled": bool(settled[i]),
                                "cost": float(f[i])})
            total += f
        for i, row in enumerate(flew):
            if not math.isfinite(total[i]):
                out[row] = {"cost": float(cfg.diverged_cost * 2.0), "diverged": True, "diverged_at": None,
                            "steps": rows[i]}
            else:
                out[row] = {"cost": float(min(total[i], cfg.diverged_cost)), "diverged": False, "steps": rows[i]}
        return out


def tuning_problem(loop_name: str, controller: str = "ladrc", config: TuningConfig | str | Path | None = None,
                   robot=None) -> TuningProblem:
    """The tuning problem of ``loop_name`` ("attitude", "position", "arm") for ``controller`` (a registered kind).

    ``config``: a :class:`TuningConfig`, a path to a tuning TOML, or ``None`` for the robot's default
    (:func:`uar_pin.tuning.config.config_text`).
    ``robot``: default :func:`uar_pin.load_robot`. The compiled closed loop is built once per process for
    each robot and controller, cached by what it depends on -- never by the robot object's identity
    (:func:`uar_pin.scenario.run.closed_loop`) -- and on disk.
    """
    if loop_name not in LOOPS:
        raise TuningError(f"loop = {loop_name!r}: expected one of {list(LOOPS)}")
    if controller not in kind_names():
        raise TuningError(f"controller = {controller!r}: expected " + " or ".join(repr(k) for k in kind_names()))
    from ..robot.model import load_robot
    from ..scenario.run import closed_loop
    from ..sim.plant import PlantOptions

    robot = robot or load_robot()
    if not isinstance(config, TuningConfig):
        config = load_config(config, robot)
    return TuningProblem(closed_loop(robot, controller, PlantOptions().dt), config, loop_name, robot)


assert set(DEFAULT_WO_RATIO) == set(LOOPS)
