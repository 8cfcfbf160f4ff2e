"""A closed-loop run's metrics and verdict, accumulated inside the compiled rollout: no trajectory leaves C.

A Monte-Carlo trial (:mod:`uar_pin.jobs.montecarlo`) flies the 50 s mission (50,000 steps) and keeps a verdict
and a dozen numbers; its whole trajectory (~30 MB) is not needed. :class:`SummaryLoop` extends the closed loop's
state by the running sums and extremes of those numbers (:class:`uar_pin.sim.accumulating.AccumulatingLoop`),
updated at every step ``k`` from the state ``x_k`` it starts from (time ``t_k = k dt``, ``dt_k = t_k - t_(k-1)``,
``dt_0 = 0``, as :func:`~uar_pin.scenario.metrics.channel_metrics` takes them) and the state ``x_(k+1)`` it makes:

* per channel, on ``e = |r - q|`` against the tracked reference ``r``
  (:func:`~uar_pin.scenario.metrics.tracked_reference`: pitch and roll add the position loop's commands):
  ``sum e^2``, ``max e``, ``sum t_k e dt_k`` (ITAE); the reference's running maximum and minimum, and the first
  step at which ``e`` broke the tracking rule's bound (:mod:`uar_pin.scenario.health`) with ``e`` and the bound
  there;
* the largest ``|pitch|``, ``|roll|``; the control-effort integrals (rotor thrust, joint torques squared, body
  torques squared, each ``sum ... dt_k``);
* the plant state at the grasp's and the release's steps (where the mission's criteria place the end effector),
  and the closed-loop state the step started from (its saturation count, on the free-flyer root its last
  measured yaw and roll, so that :attr:`RunSummary.last` is the result's last row) -- a run that leaves the
  plant's bounds ends on its first bad state: the last good one is the one before;
* a per-step trace of one number: at an attitude update, the bit mask of the inputs a limit cut just after it
  (:func:`~uar_pin.scenario.health.limited_inputs`, bit ``i`` for the ``i``-th of
  :func:`~uar_pin.scenario.health.cut_channels`), else -1 -- from which the saturation rule's sliding windows
  are finished in NumPy, exactly.

The last state of a run that did not diverge (state ``n``, the start of no step) is added with the same
update, evaluated by CasADi (:attr:`AccumulatingLoop.increment`). Comparisons, maxima, the first failing step and
the bit masks are the ones NumPy makes on the whole trajectory, on the same doubles: the verdicts, the failure's
time, channel, reason and detail, the largest tilt and error are *equal*; the sums differ from NumPy's pairwise
sums by their order only (relative ~1e-13; ``tests/jobs/test_montecarlo_fast.py`` states 1e-9).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..control.schedule import LoopSchedule
from ..sim.accumulating import AccumulatingLoop
from ..sim.plant import Q_INDEX, layout
from .health import (CUT_ABSOLUTE, CUT_RELATIVE, DEFAULT_FAILURE_RULE, cut_channels, divergence, first_failure,
                     saturation_failure, tracking_failure)

__all__ = ["SummaryLoop", "RunSummary", "summary_loop"]

_LOW, _HIGH = -1e300, 1e300     # the running extremes' start (finite: the initial state must be)


def _max(a, b):
    """The larger of ``a`` and ``b`` (SX, element-wise; NumPy's ``maximum`` on finite values), as a select."""
    return ca.if_else(a > b, a, b)


@dataclass
class RunSummary:
    """What :class:`SummaryLoop` kept of one run (module docstring); the metrics read like a
    :class:`~uar_pin.sim.closedloop.ClosedLoopResult`'s.

    Attributes
    ----------
    loop : ClosedLoop
    n_steps : int
        Steps asked for (the inputs' rows).
    kept : int
        States of the run (``n_steps + 1``, or the index of its first bad state): ``len(result.t)``.
    acc : dict of ndarray
        The accumulators, the last state included (:attr:`SummaryLoop.index`).
    record : ndarray (kept - 1,)
        The per-step trace (module docstring) over the steps from the kept states but the last.
    divergence_state : ndarray (nx,) or None
        The first bad state of a run that left the plant's bounds.
    """

    loop: object
    n_steps: int
    kept: int
    acc: dict
    record: np.ndarray = field(repr=False)
    divergence_state: np.ndarray | None = field(default=None, repr=False)

    @property
    def dt(self) -> float:
        return self.loop.dt

    @property
    def diverged(self) -> bool:
        return self.divergence_state is not None

    @property
    def t(self) -> np.ndarray:
        """Time of each state, s (as :func:`uar_pin.sim.rollout.make_result` makes it)."""
        return 0.0 + np.arange(self.kept) * self.dt

    @property
    def divergence_time(self) -> float | None:
        return float(0.0 + self.kept * self.dt) if self.diverged else None

    @property
    def saturation_fraction(self) -> float:
        """As :attr:`ClosedLoopResult.saturation_fraction`: the cascade's saturation count of the last state."""
        updates = max(1, int(np.ceil((self.kept - 1) / self.loop.cascade.options.attitude_divider)))
        return float(self.acc["last_saturation"][0]) / updates

    def euler(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The Euler view ``(q, v)`` of one plant state (as the result's ``q``, ``v`` rows)."""
        q, v = self.loop.plant.euler_states(state[None])
        return q[0], v[0]

    @property
    def last(self) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` of the last state (``result.q[-1]``, ``result.v[-1]``: on the free-flyer root with the
        continuous yaw and roll, :meth:`uar_pin.sim.closedloop.ClosedLoop.euler_states`)."""
        q, v = self.loop.euler_states(self.acc["last_state"][None])
        return q[0], v[0]

    def state_at(self, which: str) -> np.ndarray | None:
        """The plant state at the ``"grasp"`` or ``"release"`` step, or None when the run did not keep it."""
        k = int(self.acc[f"{which}_k"][0])
        return self.acc[which] if 0 <= k < self.kept else None

    def tracking(self) -> dict:
        """Per channel ``rmse``, ``max_error``, ``itae`` (:func:`~uar_pin.scenario.metrics.channel_metrics`)."""
        a = self.acc
        return {c: {"rmse": float(np.sqrt(a["sq"][i] / self.kept)), "max_error": float(a["emax"][i]),
                    "itae": float(a["itae"][i])} for i, c in enumerate(self.loop.channels)}

    def assess(self, rule=None) -> dict | None:
        """:func:`uar_pin.scenario.health.assess` of the run, from the accumulators and the trace."""
        rule = rule or DEFAULT_FAILURE_RULE
        a = self.acc
        first = a["first"].astype(np.int64)
        tracking = tracking_failure(self.loop, rule, first, a["e_at"], a["b_at"])
        k = np.flatnonzero(self.record >= 0)
        masks = self.record[k].astype(np.int64)
        limited = {c: (masks >> b & 1).astype(bool) for b, c in enumerate(cut_channels(self.loop))}
        t = self.t
        saturation = saturation_failure(k, limited, self.loop.cascade.options.h_attitude, t, rule)
        diverged = divergence(self.loop, self.divergence_state, self.kept) if self.diverged else None
        return first_failure(self.divergence_time, diverged, tracking, saturation, t)


class SummaryLoop:
    """The closed loop ``loop`` with the accumulators of :class:`RunSummary` (module docstring), compiled once.

    Parameters
    ----------
    loop : ClosedLoop
    """

    def __init__(self, loop):
        self.loop = loop
        L = loop.plant.layout
        NX, nc = L.nx, len(loop.channels)                                          # noqa: N806
        self.index, n_acc = layout([
            ("k", 1), ("sq", nc), ("emax", nc), ("itae", nc), ("ref_max", nc), ("ref_min", nc), ("first", nc),
            ("e_at", nc), ("b_at", nc), ("tilt", 1), ("thrust_impulse", 1), ("joint_torque_sq", 1),
            ("body_torque_sq", 1), ("grasp", NX), ("release", NX), ("grasp_k", 1), ("release_k", 1),
            ("last_state", loop.nx), ("last_saturation", 1), ("record", 1)])
        # extra parameters: dt, the grasp's and the release's steps, the tracking factor, each channel's floor
        self.p_index, n_p = layout([("dt", 1), ("grasp_k", 1), ("release_k", 1), ("factor", 1), ("floors", nc)])
        root = "" if L.root == "euler" else "_freeflyer"
        self.acc = AccumulatingLoop(loop, f"uar_summary_{loop.kind}{root}", n_acc, self._increments, n_extra_p=n_p)
        self.record_col = loop.nx + self.index["record"].start

    def _increments(self, x, x_next, acc, w, wx, px):
        """The accumulators after step ``k`` from state ``x`` to ``x_next`` (SX; module docstring)."""
        loop, ix, ip = self.loop, self.index, self.p_index
        L = loop.plant.layout
        NX = L.nx                                                                    # noqa: N806
        cidx = loop.cascade.index
        nc = len(loop.channels)
        a = {name: acc[s] for name, s in ix.items()}
        p = {name: px[s] for name, s in ip.items()}
        xp = x[:NX]
        q = loop.euler_q(x)                        # as the result's q (on the free-flyer: continuous angles)
        ref = w[loop.w_index["reference"]]
        tilt = L.euler.q["tilt"]
        ref_att = x[NX + cidx["ref_att"].start:NX + cidx["ref_att"].stop]
        ref = ca.vertcat(ref[:tilt.start], ref[tilt] + ref_att, ref[tilt.stop:])
        e = ca.fabs(ref - q)
        k, dt = a["k"], p["dt"]
        t_k = k * dt
        dt_k = ca.if_else(k < 0.5, 0.0, t_k - (k - 1.0) * dt)
        # the tracking rule (uar_pin.scenario.health): bound = floor + factor x the reference's range so far
        ref_max = _max(ref, a["ref_max"])
        ref_min = ca.if_else(ref < a["ref_min"], ref, a["ref_min"])
        bound = p["floors"] + p["factor"] * (ref_max - ref_min)
        horizontal = w[loop.w_index["horizontal"].start] > 0.5
        held = [horizontal if c in loop.cascade.robot.loops["position"] and c != "z" else 1.0 for c in loop.channels]
        over = ca.vertcat(*[ca.logic_and(e[j] > bound[j], held[j]) for j in range(nc)])
        new = ca.logic_and(a["first"] < 0, over)
        # the inputs a limit cut just after an attitude update (health.limited_inputs), as a bit mask
        xc_next = x_next[NX:]
        cmd, app = xc_next[cidx["u_cmd"]], xc_next[cidx["u_app"]]
        cut = ca.fabs(cmd - app) > CUT_RELATIVE * _max(ca.fabs(cmd), ca.fabs(app)) + CUT_ABSOLUTE
        mask = 0.0
        for b, c in enumerate(cut_channels(loop)):
            mask = mask + cut[loop.channels.index(c)] * float(2 ** b)
        counter = x[NX + cidx["counter"].start]
        update = LoopSchedule.of(loop.cascade.options).case_index(counter) < 1.5
        u_app = x[NX + cidx["u_app"].start:NX + cidx["u_app"].stop]
        torque = x[NX + cidx["hold_torque"].start:NX + cidx["hold_torque"].stop]
        att = Q_INDEX["attitude"]
        out = {
            "k": k + 1.0, "sq": a["sq"] + e * e, "emax": _max(e, a["emax"]),
            "itae": a["itae"] + (t_k * e) * dt_k, "ref_max": ref_max, "ref_min": ref_min,
            "first": ca.if_else(new, ca.repmat(k, nc, 1), a["first"]), "e_at": ca.if_else(new, e, a["e_at"]),
            "b_at": ca.if_else(new, bound, a["b_at"]),
            "tilt": _max(a["tilt"], _max(ca.fabs(q[Q_INDEX["tilt"].start]), ca.fabs(q[Q_INDEX["tilt"].stop - 1]))),
            "thrust_impulse": a["thrust_impulse"] + ca.sum1(xp[L.state["thrust"]]) * dt_k,
            "joint_torque_sq": a["joint_torque_sq"] + ca.sum1(torque * torque) * dt_k,
            "body_torque_sq": a["body_torque_sq"] + ca.sum1(u_app[att] * u_app[att]) * dt_k,
            "grasp": ca.if_else(ca.fabs(k - p["grasp_k"]) < 0.5, xp, a["grasp"]),
            "release": ca.if_else(ca.fabs(k - p["release_k"]) < 0.5, xp, a["release"]),
            "grasp_k": p["grasp_k"], "release_k": p["release_k"],
            "last_state": x[:loop.nx], "last_saturation": x[loop.nx - 1],
            "record": ca.if_else(update, mask, -1.0)}
        return ca.vertcat(*[out[name] for name in ix])

    def initial(self, x0: np.ndarray, out: np.ndarray) -> None:
        """The extended initial state ``out`` (nx + accumulators) of the loop's initial state ``x0``."""
        nx, ix = self.loop.nx, self.index
        out[:nx] = x0
        a = out[nx:]
        a[:] = 0.0
        a[ix["ref_max"]] = _LOW
        a[ix["ref_min"]] = _HIGH
        a[ix["first"]] = -1.0
        a[ix["grasp_k"]] = a[ix["release_k"]] = -1.0
        a[ix["last_state"]] = x0[:nx]
        a[ix["last_saturation"]] = x0[nx - 1]
        a[ix["record"]] = -1.0

    def parameters(self, grasp_step: int, release_step: int, rule, out: np.ndarray) -> None:
        """The extra parameters (module docstring) into ``out``; a step of -1: not kept."""
        ip = self.p_index
        floors = rule.floors(self.loop.cascade.robot.loops)
        out[ip["dt"]] = self.loop.dt
        out[ip["grasp_k"]] = grasp_step
        out[ip["release_k"]] = release_step
        out[ip["factor"]] = rule.tracking_factor
        out[ip["floors"]] = [floors[c] for c in self.loop.channels]

    def run(self, X0: np.ndarray, W: np.ndarray, P: np.ndarray, grasp_steps, release_steps, rules,
            workers: int | None = None) -> list[RunSummary]:
        """Fly ``b`` runs and summarise them.

        Parameters
        ----------
        X0 : ndarray (b, nx)
            The loop's initial states.
        W : ndarray (b, n, nw)
            Their inputs (C-contiguous float64; read, not copied).
        P : ndarray (b, n_param)
            Their cascade parameters (:meth:`ClosedLoop.parameters`).
        grasp_steps, release_steps : sequence of int
            Per run, the step whose plant state to keep (-1: none).
        rules : sequence of FailureRule
            Per run, the tracking rule's numbers.
        workers : int, optional
            Threads (default: all cores).
        """
        b, n = W.shape[0], W.shape[1]
        eng = self.acc
        XA, PA, final, bad = eng.buffers(b)
        for i in range(b):
            self.initial(X0[i], XA[i])
            PA[i, :eng.n_param] = P[i]
            self.parameters(grasp_steps[i], release_steps[i], rules[i], PA[i, eng.n_param:])
        trace = eng.trace_buffer(b, n)
        eng.run(XA, W, n * W.shape[2], PA, n, final, bad, workers, trace=(self.record_col, trace))
        out = []
        nx = self.loop.nx
        for i in range(b):
            if bad[i] >= 0:
                kept, acc, dead = int(bad[i]), final[i, nx:].copy(), final[i, :nx].copy()
            else:
                kept, dead = n + 1, None
                acc = np.asarray(eng.increment(final[i, :nx], final[i, nx:], W[i, n - 1], np.zeros(0),
                                               PA[i, eng.n_param:])).ravel()
            out.append(RunSummary(self.loop, n, kept, {name: acc[s] for name, s in self.index.items()},
                                  trace[i, :max(kept - 1, 0)].copy(), dead))
        return out


_SUMMARIES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def summary_loop(loop) -> SummaryLoop:
    """The :class:`SummaryLoop` of ``loop`` (built and compiled once per loop, kept as long as the loop)."""
    if loop not in _SUMMARIES:
        _SUMMARIES[loop] = SummaryLoop(loop)
    return _SUMMARIES[loop]
