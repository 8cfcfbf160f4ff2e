"""The tuning cost (Eq. 41) accumulated inside the compiled rollout: no trajectory leaves C.

:class:`~uar_pin.tuning.cost.TuningProblem` scores a gain set from its whole
trajectory (``(n + 1) x nx`` doubles, 3 MB for the attitude loop's 5 s). Here
the closed loop's state is extended by running sums and extremes, updated at
every step from the state the step starts from (state ``k``, time ``t_k``),
so that only the final extended state comes back (``keep="final"``). Per
step window ``w`` (its states ``i0 <= k < i1``, clock ``t' = t_k - t_w``):

* ``itae_w += in_w * (t' * |e_j|)`` for every channel ``j`` of the loop (``dt`` applied at the end),
* ``effort_w += in_w * (u_j - u_j(0))^2``,
* ``last_w = k`` where ``|q_c - target_w| > band |size_w|`` (the stepped channel ``c``), else unchanged,
* ``beyond_w = max(beyond_w, (q_c - target_w) sign(size_w))`` inside the window,

with ``in_w`` (1 inside, 0 outside), ``t'``, the targets and bands given as extra input columns (shared by the
batch, so the compiled code does not depend on the scenario's numbers). The final state ``n`` is added in
NumPy with the same formulas. Settling time and overshoot then equal
:meth:`TuningProblem.cost_of_batch`'s exactly (the same comparisons and maxima); the integrals differ by the
order of summation only (a running sum against NumPy's pairwise sum: relative ~1e-14; the test states 1e-9).

The extended loop, its lane-parallel rollouts and its reused buffers are
:class:`uar_pin.sim.accumulating.AccumulatingLoop` (shared with the Monte-Carlo trials' summaries).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..sim.accumulating import AccumulatingLoop

__all__ = ["AccumulatedCost"]

N_PER_WINDOW = 4          # itae, effort, last index outside the band, largest excursion beyond the target
_LOWEST = -1e300          # the excursion's start (finite: initial states must be finite)


class AccumulatedCost:
    """Eq. 41 terms of a :class:`~uar_pin.tuning.cost.TuningProblem`'s windows, summed inside the compiled rollout.

    Parameters
    ----------
    problem : TuningProblem
        Its loop, scenario inputs, windows, scored channels and band.
    """

    def __init__(self, problem):
        self.problem = p = problem
        loop = p.loop
        self.nx = loop.nx
        self.n_win = len(p._windows)
        self.n_cols = len(p.cols)
        self.n_acc = N_PER_WINDOW * self.n_win + self.n_cols       # + the initial u of each channel
        n = p.n
        idx = loop.cascade.index
        NX = loop.plant.layout.nx                                             # noqa: N806
        # extra inputs per step: k, then per window in_w, t', target, band |size|, sign(size)
        self.n_extra = 1 + 5 * self.n_win
        extra = np.zeros((n, self.n_extra))
        extra[:, 0] = np.arange(n)
        for w_i, w in enumerate(p._windows):
            i0, i1 = w["i0"], min(w["i1"], n)
            c = 1 + 5 * w_i
            extra[i0:i1, c] = 1.0
            extra[i0:i1, c + 1] = p.t[i0:i1] - w["time"]
            extra[:, c + 2] = w["target"]
            extra[:, c + 3] = p.config.band * abs(w["size"])
            extra[:, c + 4] = np.sign(w["size"])
        self.W = np.ascontiguousarray(np.hstack([p.W, extra])[None])          # (1, n, nw + n_extra), shared
        ref, ref_att = loop.w_index["reference"], NX + idx["ref_att"].start
        root = "" if loop.plant.layout.root == "euler" else "_freeflyer"
        self.loop = AccumulatingLoop(
            loop, f"uar_tune_{p.loop_name}_{loop.kind}{root}", self.n_acc,
            lambda x, x_next, acc, w, wx, px: self._increments(x, acc, w[ref], wx, ref_att), n_extra_w=self.n_extra)
        self.engine = self.loop.engine

    def _increments(self, x, acc, ref_w, ex, ref_att_col: int):
        """The accumulators after state ``x`` (SX): module docstring."""
        p = self.problem
        measured = p.loop.euler_q(x)          # the state's own columns on the Euler root, the Euler view otherwise
        q = ca.vertcat(*[measured[j] for j in p.cols])
        ref = ca.vertcat(*[ref_w[j] for j in p.cols])
        if p.loop_name == "attitude":       # pitch and roll track the position loop's command plus the reference
            ref = ca.vertcat(*[ref[k] + x[ref_att_col + (j - 4)] if j in (4, 5) else ref[k]
                               for k, j in enumerate(p.cols)])
        u0 = acc[N_PER_WINDOW * self.n_win:]
        u = ca.vertcat(*[x[c] for c in p._u_col]) - u0
        e = ca.fabs(ref - q)
        out = []
        for w_i, w in enumerate(p._windows):
            a = acc[N_PER_WINDOW * w_i:N_PER_WINDOW * (w_i + 1)]
            inside, tw, target, band, sign = (ex[1 + 5 * w_i + k] for k in range(5))
            itae, effort = a[0], a[1]
            for j in range(self.n_cols):
                itae = itae + inside * (tw * e[j])
                effort = effort + inside * (u[j] * u[j])
            qc = q[w["col"]]
            outside = ca.logic_and(inside > 0.5, ca.fabs(qc - target) > band)
            beyond = (qc - target) * sign
            last = ca.if_else(outside, ex[0], a[2])
            top = ca.if_else(ca.logic_and(inside > 0.5, beyond > a[3]), beyond, a[3])
            out += [itae, effort, last, top]
        return ca.vertcat(*out, u0)

    def terms(self, gain_sets: list, workers: int | None = None) -> tuple[dict, np.ndarray]:
        """Window terms of each gain set's rollout and the first bad states.

        Returns
        -------
        terms : dict of ndarray (m, windows)
            ``itae`` (m s... as Eq. 41's first integral), ``effort``, ``last`` (index of the last state outside the
            band, -1 if none), ``beyond`` (largest excursion beyond the target in the step's direction, m or rad);
            only meaningful where ``first_bad < 0``.
        first_bad : ndarray (m,) of int
        """
        p = self.problem
        m = len(gain_sets)
        X0, P, final, bad = self.loop.buffers(m)
        for i, g in enumerate(gain_sets):
            X0[i, :self.nx] = p.initial_state(g)
            P[i] = p.loop.parameters(g)
        k = N_PER_WINDOW * self.n_win
        X0[:, self.nx:self.nx + k] = np.tile([0.0, 0.0, -1.0, _LOWEST], self.n_win)
        X0[:, self.nx + k:] = X0[:, p._u_col]
        self.loop.run(X0, self.W, 0, P, p.n, final, bad, workers)
        acc = final[:, self.nx:].copy()
        self._add_final_state(final, acc)
        a = acc[:, :k].reshape(m, self.n_win, N_PER_WINDOW)
        terms = {"itae": a[:, :, 0] * p.dt, "effort": a[:, :, 1] * p.dt, "last": a[:, :, 2].astype(np.int64),
                 "beyond": a[:, :, 3]}
        return terms, bad.copy()

    def _add_final_state(self, final: np.ndarray, acc: np.ndarray) -> None:
        """State n (the last; not the start of any step) into the accumulators of the windows holding it, in NumPy
        with the compiled update's formulas."""
        p = self.problem
        n = p.n
        x = final[:, :self.nx]
        q = p.scored(x)
        ref = np.broadcast_to(p.reference[n, p.cols], q.shape).copy()
        if p.loop_name == "attitude":
            for k, j in enumerate(p.cols):
                if j in (4, 5):
                    ref[:, k] += x[:, p._ref_att_col + (j - 4)]
        u = x[:, p._u_col] - acc[:, N_PER_WINDOW * self.n_win:]
        e = np.abs(ref - q)
        for w_i, w in enumerate(p._windows):
            if not w["i0"] <= n < w["i1"]:
                continue
            a = acc[:, N_PER_WINDOW * w_i:N_PER_WINDOW * (w_i + 1)]
            tw = p.t[n] - w["time"]
            for j in range(self.n_cols):
                a[:, 0] = a[:, 0] + tw * e[:, j]
                a[:, 1] = a[:, 1] + u[:, j] * u[:, j]
            qc = q[:, w["col"]]
            target, size = w["target"], w["size"]
            a[:, 2] = np.where(np.abs(qc - target) > p.config.band * abs(size), n, a[:, 2])
            a[:, 3] = np.maximum(a[:, 3], (qc - target) * np.sign(size))
