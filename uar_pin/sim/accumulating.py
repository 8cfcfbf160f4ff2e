"""A closed loop whose state carries running sums and extremes, updated inside the compiled rollout.

Tuning (:mod:`uar_pin.tuning.accumulate`) and Monte-Carlo (:mod:`uar_pin.scenario.summary`) need a few numbers
of a rollout -- a cost, metrics, a verdict -- not its trajectory (a 50 s mission at 1 ms is 50,000 states of
~100 doubles). Both extend the closed loop's state ``x`` (:class:`~uar_pin.sim.closedloop.ClosedLoop`, ``nx``)
by accumulators ``acc`` (``n_acc``) and let every step update them::

    [x, acc]_(k+1) = [step(x_k, w_k, p),  increments(x_k, x_(k+1), acc_k, w_k, w'_k, p')]

from the state the step starts from (``x_k``, time ``t_k``), the state it makes (``x_(k+1)``), its inputs and
extra inputs ``w'`` (columns appended to the loop's inputs) and extra parameters ``p'`` (appended to the
cascade's). The step's cases, its case selector and the plant's guard are the loop's, so the extended
rollout is the loop's rollout, bitwise, with the accumulators beside it; it runs lane-parallel
(:mod:`uar_pin.sim.lanes`) and keeps only the final extended state (or, for a rollout that left the bounds,
its first bad one, whose accumulators hold the states before it) -- plus, when asked, a trace of one entry of
the state at every step (a few bytes per step where a per-step record is needed).

The buffers (initial states, parameters, final states, first bad states, the trace) are kept and reused from
call to call: a call allocates nothing when its batch fits in the last one's.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .lanes import LaneRollout

__all__ = ["AccumulatingLoop"]


class AccumulatingLoop:
    """The closed loop ``loop`` extended by ``n_acc`` accumulators (module docstring), compiled lane-parallel.

    Parameters
    ----------
    loop : ClosedLoop
    name : str
        Library name in the compile cache (the content decides the cache entry; the name is for people).
    n_acc : int
        Accumulators after the loop's state.
    increments : callable
        ``increments(x, x_next, acc, w, w_extra, p_extra) -> acc_next`` on CasADi SX: ``x`` and ``x_next``
        (``loop.nx``), ``acc`` (``n_acc``), ``w`` (``loop.nw``), ``w_extra`` (``n_extra_w``), ``p_extra``
        (``n_extra_p``); returns ``n_acc`` expressions.
    n_extra_w, n_extra_p : int
        Extra input columns per step and extra parameters per rollout.
    """

    def __init__(self, loop, name: str, n_acc: int, increments, n_extra_w: int = 0, n_extra_p: int = 0):
        self.loop = loop
        self.nx = loop.nx
        self.n_acc = int(n_acc)
        self.nxa = self.nx + self.n_acc
        self.nw, self.n_extra_w = loop.nw, int(n_extra_w)
        self.n_param, self.n_extra_p = loop.cascade.n_param, int(n_extra_p)
        xa = ca.SX.sym("x", self.nxa)
        wa = ca.SX.sym("w", self.nw + self.n_extra_w)
        pa = ca.SX.sym("p", self.n_param + self.n_extra_p)
        x, acc = xa[:self.nx], xa[self.nx:]
        w, wx = wa[:self.nw], wa[self.nw:]
        p, px = pa[:self.n_param], pa[self.n_param:]
        cases = []
        for c in loop.cases:
            x_next = c(x, w, p)
            acc_next = increments(x, x_next, acc, w, wx, px)
            if acc_next.numel() != self.n_acc:
                raise ValueError(f"{name}: increments gave {acc_next.numel()} accumulators: expected {self.n_acc}")
            cases.append(ca.Function(f"{c.name()}_acc", [xa, wa, pa], [ca.vertcat(x_next, acc_next)]).expand())
        xs = ca.SX.sym("x", self.nxa)
        case_of = ca.Function(f"{name}_case_of", [xs], [loop.case_of(xs[:self.nx])]).expand()
        bounds = ca.Function(f"{name}_bounds", [xs], [loop.plant.in_bounds(xs[:loop.plant.layout.nx])]).expand()
        self.engine = LaneRollout(name, cases, case_of, bounds)
        # the update alone, for the state a rollout ends on (not the start of any step): increments(x, x, ...)
        xi, ai = ca.SX.sym("x", self.nx), ca.SX.sym("acc", self.n_acc)
        wi, wxi, pxi = ca.SX.sym("w", self.nw), ca.SX.sym("wx", self.n_extra_w), ca.SX.sym("px", self.n_extra_p)
        self.increment = ca.Function(f"{name}_increment", [xi, ai, wi, wxi, pxi],
                                     [increments(xi, xi, ai, wi, wxi, pxi)]).expand()
        self._capacity = 0
        self._trace = np.empty(0)
        self._inputs = np.empty(0)
        self._row, self._tags = None, []

    def buffers(self, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(X0 (m, nx + n_acc), P (m, n_param + n_extra_p), final (m, nx + n_acc), bad (m,) int64)``: views of
        the kept buffers (grown when ``m`` exceeds them; their contents are whatever the last call left)."""
        if m > self._capacity:
            cap = max(m, 2 * self._capacity)
            self._X0 = np.empty((cap, self.nxa))
            self._P = np.empty((cap, self.n_param + self.n_extra_p))
            self._final = np.empty((cap, self.nxa))
            self._bad = np.empty(cap, dtype=np.int64)
            self._capacity = cap
        return self._X0[:m], self._P[:m], self._final[:m], self._bad[:m]

    def input_buffer(self, m: int, n: int) -> tuple[np.ndarray, list]:
        """A kept (m, n, nw + n_extra_w) buffer for ``m`` rollouts' own inputs (grown when needed), and the
        caller's tags of its rows (a list of m, kept with it; all None when the buffer is new or its row length
        changed): what a caller last wrote into each row, for it to know what it need not write again."""
        width = self.nw + self.n_extra_w
        if self._inputs.size < m * n * width or self._row != (n, width):
            if self._inputs.size < m * n * width:
                self._inputs = np.empty(max(m * n * width, int(1.25 * self._inputs.size)))
            self._row = (n, width)
            self._tags = []
        self._tags += [None] * (m - len(self._tags))
        return self._inputs[:m * n * width].reshape(m, n, width), self._tags

    def trace_buffer(self, m: int, n: int) -> np.ndarray:
        """A kept (m, n) buffer for :meth:`run`'s trace (grown when needed)."""
        if self._trace.size < m * n:
            self._trace = np.empty(max(m * n, 2 * self._trace.size))
        return self._trace[:m * n].reshape(m, n)

    def run(self, X0: np.ndarray, W: np.ndarray, w_stride: int, P: np.ndarray, n: int, final: np.ndarray,
            bad: np.ndarray, workers: int | None = None, trace: tuple[int, np.ndarray] | None = None) -> None:
        """Roll the ``m = len(X0)`` extended states through ``n`` steps into ``final`` and ``bad``
        (:meth:`uar_pin.sim.lanes.LaneRollout.run`'s contract: rollout i's inputs at ``W.flat[i * w_stride]``,
        ``w_stride = 0`` when they share them; ``trace = (col, T)``: entry ``col`` of the extended state after
        every step into ``T`` (m, n)). ``workers``: threads (default: the loop's, all cores)."""
        workers = self.loop.engine.workers if workers is None else int(workers)
        self.engine.run(X0, W, w_stride, P, P.shape[1], n, False, final, bad, workers, trace)
