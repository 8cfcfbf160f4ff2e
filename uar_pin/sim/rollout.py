"""Whole rollouts in generated C: the time loop never runs in Python.

A :class:`CompiledRollout` takes a CasADi step ``step(x, u[, p]) -> x_next``
and a guard ``in_bounds(x)``, generates their C, and compiles them once
(:mod:`uar_pin.sim.compile`, cached) together with a small hand-written C loop
over time: one call from Python runs a whole rollout on NumPy buffers, with
no copy per step; batches of rollouts run on all cores in threads (the C code
runs without the GIL). Parameters ``p`` (a gain set, ...) are passed once per
rollout, not per step.

Divergence: after every step the guard evaluates ``in_bounds(x_next)``
(finite and inside the plant's physical bounds). The loop stops at the first
state that fails; the result keeps everything computed before it and reports
the time and the state at which it diverged (:class:`RolloutResult`).

The plant API a notebook uses::

    sim = Simulator(load_robot(), PlantOptions(dt=1e-3))
    U = sim.inputs(n_steps, thrust_cmd=..., payload_mass=payload_schedule(...))
    result = sim.rollout(sim.plant.hover_state(), U)
    result.t, result.q, result.v, result.thrust
"""

from __future__ import annotations

import ctypes
import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable

import casadi as ca
import numpy as np

from .compile import load_library
from ..robot.model import Robot
from .plant import INPUT_DEFAULTS, PAPER_LAYOUT, Plant, PlantLayout, PlantOptions

__all__ = ["CompiledRollout", "RolloutResult", "Simulator", "payload_schedule", "DivergenceError", "make_result",
           "input_array", "driver_source"]


class DivergenceError(RuntimeError):
    """Raised by :meth:`RolloutResult.raise_if_diverged`; carries the partial result."""

    def __init__(self, message: str, result: "RolloutResult"):
        super().__init__(message)
        self.result = result


@dataclass
class RolloutResult:
    """States of one rollout (possibly cut short by divergence).

    Attributes
    ----------
    t : ndarray (n + 1,)
        Time of each state, s; ``t[0]`` is the initial state.
    x : ndarray (n + 1, nx)
        States, the initial one first.
    diverged : bool
    divergence_time : float or None
        Time (s) of the first state that was non-finite or out of bounds.
    divergence_state : ndarray or None
        That state (it may hold NaN or inf).
    layout : PlantLayout
        The plant's layout (its root: ``layout.root``).
    euler_view : callable, optional
        ``euler_view(X) -> (q_euler, v_euler)`` for plant states X (n, nx) (:meth:`Plant.euler_states`);
        needed on the free-flyer root, where :attr:`q` and :attr:`v` are that view.
    """

    t: np.ndarray
    x: np.ndarray
    diverged: bool = False
    divergence_time: float | None = None
    divergence_state: np.ndarray | None = field(default=None, repr=False)
    layout: PlantLayout = field(default=PAPER_LAYOUT, repr=False)
    euler_view: Callable | None = field(default=None, repr=False)

    @property
    def q(self) -> np.ndarray:
        """Euler-root coordinates (n + 1, 6 + joints): x, y, z (m), psi, theta, phi (ZYX), the joints (rad).

        On the Euler root the state's q; on the free-flyer its Euler view (yaw and roll in (-pi, pi],
        pitch in [-pi/2, pi/2]), so that metrics and figures read either root alike (:attr:`q_native`:
        the quaternion state). A closed loop's result shows continuous yaw and roll instead, as its controller
        read them (:class:`uar_pin.sim.closedloop.ClosedLoopResult`).
        """
        return self.x[:, self.layout.state["q"]] if self.layout.root == "euler" else self._euler[0]

    @property
    def v(self) -> np.ndarray:
        """Their rates (n + 1, 6 + joints), m/s (world) and rad/s (Euler rates, joint rates); see :attr:`q`."""
        return self.x[:, self.layout.state["v"]] if self.layout.root == "euler" else self._euler[1]

    @property
    def q_native(self) -> np.ndarray:
        """The plant's own coordinates (n + 1, nq); free-flyer: x, y, z (m), qx, qy, qz, qw, the joints (rad)."""
        return self.x[:, self.layout.state["q"]]

    @property
    def v_native(self) -> np.ndarray:
        """The plant's own velocities (n + 1, nv); free-flyer: v_B (m/s), omega_B (rad/s, body axes), joint rates."""
        return self.x[:, self.layout.state["v"]]

    @cached_property
    def _euler(self) -> tuple[np.ndarray, np.ndarray]:
        if self.euler_view is None:
            raise ValueError(f"a {self.layout.root!r}-root result without its euler_view: expected "
                             "make_result(..., euler_view=plant.euler_states)")
        if len(self.x) == 0:
            n = self.layout.nv
            return np.zeros((0, n)), np.zeros((0, n))
        return self.euler_view(self.x[:, :self.layout.nx])

    @property
    def thrust(self) -> np.ndarray:
        """Rotor thrusts (n + 1, rotors), N."""
        return self.x[:, self.layout.state["thrust"]]

    def message(self) -> str:
        if not self.diverged:
            return "no divergence"
        s = self.divergence_state
        L = self.layout
        return (f"rollout diverged at t = {self.divergence_time:.4f} s: q = "
                f"{np.array2string(s[L.state['q']], precision=4)}, v = {np.array2string(s[L.state['v']], precision=4)} "
                f"(kept {len(self.t) - 1} good steps)")

    def raise_if_diverged(self) -> "RolloutResult":
        if self.diverged:
            raise DivergenceError(self.message(), self)
        return self


def payload_schedule(t: np.ndarray, mass: float, grasp_time: float = math.inf,
                     release_time: float = math.inf) -> np.ndarray:
    """Payload mass at each time ``t`` (s): ``mass`` (kg) from ``grasp_time`` until ``release_time``."""
    t = np.asarray(t, dtype=float)
    if not (mass >= 0.0 and math.isfinite(mass)):
        raise ValueError(f"payload mass={mass!r}: expected a finite mass >= 0 kg")
    if release_time < grasp_time:
        raise ValueError(f"release_time={release_time!r}: expected >= grasp_time={grasp_time!r} s")
    return np.where((t >= grasp_time) & (t < release_time), mass, 0.0)


def input_array(n_steps: int, index: dict, defaults: dict, signals: dict) -> np.ndarray:
    """An (n_steps, width) input array from named signals laid out by ``index`` (name -> slice).

    A signal is a constant (scalar or vector) or an array over time (n_steps, width); signals not
    given take ``defaults`` or zero. Unknown names and wrong shapes are errors naming the signal.
    """
    width_all = max(sl.stop for sl in index.values())
    U = np.zeros((n_steps, width_all))
    for name, value in defaults.items():
        U[:, index[name]] = value
    for name, value in signals.items():
        if name not in index:
            raise ValueError(f"input {name!r}: expected one of {list(index)}")
        sl = index[name]
        width = sl.stop - sl.start
        value = np.asarray(value, dtype=float)
        if value.ndim == 1 and value.shape[0] == n_steps and width == 1:
            value = value[:, None]
        try:
            U[:, sl] = np.broadcast_to(value, (n_steps, width))
        except ValueError:
            raise ValueError(f"input {name!r} has shape {value.shape}: expected ({width},) or "
                             f"({n_steps}, {width})") from None
    return U


def make_result(X: np.ndarray, first_bad: int, t0: float, dt: float, cls=RolloutResult, **extra) -> RolloutResult:
    """A result from the states of one rollout, cut before its first bad state (``first_bad``, -1 if none)."""
    t = t0 + np.arange(X.shape[0]) * dt
    if first_bad < 0:
        return cls(t=t, x=X, **extra)
    k = int(first_bad)
    return cls(t=t[:k], x=X[:k], diverged=True, divergence_time=float(t[k]), divergence_state=X[k].copy(), **extra)


_DRIVER = r"""
/* Rollout driver for {name}: the time loop over the generated step, written by uar_pin.sim.rollout. */
#include <math.h>
#include <string.h>
typedef long long int casadi_int;
{declarations}
int {bounds}(const double** arg, double** res, casadi_int* iw, double* w, int mem);

/* Roll x0 through n steps of inputs W (n x nw, row per step) with parameters P.
   keep_all: X holds all n + 1 states (row per state); otherwise X holds the last state only.
   Returns n when every state passed the guard, otherwise -k for the first state k that failed it
   (with keep_all, rows 0 .. k are filled; row k is the failed state). */
long long {name}_rollout(const double* x0, const double* W, const double* P, long long n, int keep_all,
                          double* X, double* spare, casadi_int* iw, double* w) {{
    const long long nx = {nx}, nw = {nw};
    const double* arg[{sz_arg}];   /* CasADi's functions use the space after their own arguments */
    double* res[{sz_res}];
    double ok = 0.0, which = 0.0;
    double* cur = X;
    double* next = keep_all ? X + nx : spare;
    (void) which;
    memcpy(X, x0, sizeof(double) * nx);
    for (long long k = 0; k < n; ++k) {{
{dispatch}
        arg[0] = next; res[0] = &ok;
        {bounds}(arg, res, iw, w, 0);
        if (!(ok > 0.5)) {{
            if (!keep_all) memcpy(X, next, sizeof(double) * nx);
            return -(k + 1);
        }}
        if (keep_all) {{ cur = next; next += nx; }}
        else {{ double* t = cur; cur = next; next = t; }}
    }}
    if (!keep_all && cur != X) memcpy(X, cur, sizeof(double) * nx);
    return n;
}}
"""

# a step whose CasADi function reports a failure leaves a NaN state, which the guard then rejects as any bad state
_CALL = "if ({f}(arg, res, iw, w, 0)) for (long long i = 0; i < nx; ++i) next[i] = NAN;"


def driver_source(name: str, step, bounds: ca.Function, case_of: ca.Function | None = None) -> str:
    """C source of the time loop ``{name}_rollout`` around the generated step and ``bounds(x)``.

    ``step``: one function ``step(x, u[, p]) -> x_next``, or a sequence of cases of that signature of which
    ``case_of(x) -> k`` picks the one to run at each step (out of range: the last) -- the C picks the case, so a
    step of several cases runs only its own case's code, with no CasADi switch (and its copies) around it.
    """
    cases = [step] if isinstance(step, ca.Function) else list(step)
    if len(cases) > 1 and case_of is None:
        raise ValueError(f"{name}: {len(cases)} cases need a case_of selector")
    signature = "(const double** arg, double** res, casadi_int* iw, double* w, int mem);"
    functions = cases + ([case_of] if len(cases) > 1 else [])
    declarations = "\n".join(f"int {f.name()}{signature}" for f in functions)
    run = ["        arg[0] = cur; arg[1] = W + k * nw; arg[2] = P;", "        res[0] = next;"]
    if len(cases) == 1:
        dispatch = run + ["        " + _CALL.format(f=cases[0].name())]
    else:
        last = len(cases) - 1
        dispatch = ["        arg[0] = cur; res[0] = &which;", "        " + _CALL.format(f=case_of.name()), *run,
                    f"        switch (which >= 0.0 && which < {last}.0 ? (int) which : {last}) {{"]
        dispatch += [f"        case {k}: {_CALL.format(f=c.name())} break;" for k, c in enumerate(cases[:-1])]
        dispatch += [f"        default: {_CALL.format(f=cases[-1].name())} break;", "        }"]
    every = functions + [bounds]
    return _DRIVER.format(name=name, declarations=declarations, bounds=bounds.name(), nx=cases[0].size1_in(0),
                          nw=cases[0].size1_in(1), dispatch="\n".join(dispatch),
                          sz_arg=max(max(f.sz_arg() for f in every), 3), sz_res=max(max(f.sz_res() for f in every), 1))


def _as_sx(f: ca.Function, name: str) -> ca.Function:
    """``f`` as an SX function named ``name`` (its never-inlined calls kept as calls), or as ``f`` renamed when it
    has an operation SX cannot hold: the scalar library's statements then run in registers, not through the MX
    work vector and its copies (the paper's closed loop: ~8 % of its step, measured)."""
    try:
        g = f if f.is_a("SXFunction") else f.expand()
        args = g.sx_in()
    except RuntimeError as exc:
        if "eval_sx not defined" not in str(exc):   # only that; anything else (Ctrl-C as CasADi reports it) goes on
            raise
        g = f
        args = g.mx_in()
    return ca.Function(name, args, g.call(args), f.name_in(), f.name_out())


class CompiledRollout:
    """Rollouts of ``step`` in C: a hand-written time loop around the generated step and guard.

    Parameters
    ----------
    step : casadi.Function
        ``step(x[nx], u[nu]) -> x_next`` or ``step(x, u, p[np]) -> x_next``
        with parameters ``p`` that are the same at every step (gains, ...).
    in_bounds : casadi.Function
        ``in_bounds(x) -> 1.0`` when x is acceptable, else 0.0 (NaN-safe).
    name : str
        Library name in the compile cache.
    cases : sequence of casadi.Function, optional
        The step as cases ``case(x, u, p) -> x_next``, one of which runs at each step, and
    case_of : casadi.Function, optional
        ``case_of(x) -> k``, which (out of range: the last): the scalar loop and the lane-parallel batches
        (:mod:`uar_pin.sim.lanes`) run the cases of ``step`` rather than its switch, the C picking each step's
        case. Default: ``step`` is the one case.
    lanes : bool
        Run batches of two or more rollouts lane-parallel (bitwise the scalar rollouts in float64); ``False``:
        always the scalar loop.

    The loop calls the step with pointers into the caller's arrays -- no
    copies, no per-step Python -- checks the guard after every step, and
    stops at the first state that fails it.
    """

    def __init__(self, step: ca.Function, in_bounds: ca.Function, name: str, cases=None, case_of=None,
                 lanes: bool = True):
        self.nx = step.size1_in(0)
        self.nu = step.size1_in(1)
        self.np = step.size1_in(2) if step.n_in() > 2 else 0
        if step.n_in() == 2:   # give every step the same signature: (x, u, p)
            x, u, p = ca.MX.sym("x", self.nx), ca.MX.sym("u", self.nu), ca.MX.sym("p", 0)
            step = ca.Function(f"{name}_step", [x, u, p], [step(x, u)], ["x", "u", "p"], step.name_out())
        # the C runs the cases (the step itself when it has none) and picks each step's case itself
        several = cases is not None and len(cases) > 1
        scalar = ([_as_sx(c, f"{name}_case{k}") for k, c in enumerate(cases)] if several else
                  [_as_sx(step, f"{name}_step")])
        picker = _as_sx(case_of, f"{name}_case_of") if several else None
        bounds = _as_sx(in_bounds, f"{name}_bounds")
        functions = scalar + ([picker] if picker is not None else []) + [bounds]
        lib, compiled = load_library(functions, name, extra_source=driver_source(name, scalar, bounds, picker))
        self._work = [compiled[f.name()] for f in functions]
        self.name = name
        # the lanes translate the very functions the scalar library compiled, so that both fuse the same products
        # (uar_pin.sim.fma: a function traced again may come out in another order)
        self._lane_parts = (tuple(scalar), picker, bounds) if lanes else None
        self._lane_engines: dict = {}
        self._lane_lock = threading.Lock()
        self.lane_error: str | None = None      # why the lanes fell back to the scalar loop, if they did
        self._fn = getattr(lib, f"{name}_rollout")
        dptr = ctypes.POINTER(ctypes.c_double)
        self._fn.argtypes = [dptr, dptr, dptr, ctypes.c_longlong, ctypes.c_int, dptr, dptr,
                             ctypes.POINTER(ctypes.c_longlong), dptr]
        self._fn.restype = ctypes.c_longlong
        self.sz_iw = max(f.sz_iw for f in self._work)
        self.sz_w = max(f.sz_w for f in self._work)
        self._local = threading.local()
        self.workers = max(1, os.cpu_count() or 1)
        self.library = compiled[scalar[0].name()].library

    def _buffers(self):
        local = self._local
        if not hasattr(local, "w"):
            local.iw = np.empty(max(self.sz_iw, 1), dtype=np.int64)
            local.w = np.empty(max(self.sz_w, 1))
            local.spare = np.empty(self.nx)
        return local

    def _one(self, x0: np.ndarray, U: np.ndarray, P: np.ndarray, out: np.ndarray, keep_all: bool) -> int:
        """Fill ``out`` ((n + 1, nx), or (nx,) for the final state only); return the first bad state or -1."""
        buf = self._buffers()
        dptr = ctypes.POINTER(ctypes.c_double)
        status = self._fn(x0.ctypes.data_as(dptr), U.ctypes.data_as(dptr), P.ctypes.data_as(dptr), U.shape[0],
                          int(keep_all), out.ctypes.data_as(dptr), buf.spare.ctypes.data_as(dptr),
                          buf.iw.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong)), buf.w.ctypes.data_as(dptr))
        return -1 if status == U.shape[0] else int(-status)

    def run(self, x0: np.ndarray, U: np.ndarray, P: np.ndarray | None = None) -> tuple[np.ndarray, int]:
        """Roll ``x0`` (nx) through ``U`` (n, nu) with parameters ``P`` (np): states (n + 1, nx), first bad state.

        The first bad state is -1 when every state passed the guard; otherwise
        the rows after it are unused (NaN).
        """
        X, bad = self.run_batch(np.asarray(x0, dtype=float)[None], np.asarray(U, dtype=float)[None],
                                None if P is None else np.asarray(P, dtype=float)[None])
        return X[0], int(bad[0])

    def lane_engine(self, dtype=np.float64):
        """The lane-parallel rollouts of this step in ``dtype`` (compiled on first use, cached on disk), or ``None``
        when this rollout was made with ``lanes=False`` or its step has a construct the lane translation does not
        know (:attr:`lane_error` says which; the scalar loop then runs)."""
        if self._lane_parts is None:
            return None
        dtype = np.dtype(dtype)
        with self._lane_lock:
            if dtype not in self._lane_engines:
                from .lanes import LaneRollout

                from .lanes import LaneError

                cases, case_of, bounds = self._lane_parts
                try:
                    self._lane_engines[dtype] = LaneRollout(self.name, list(cases), case_of, bounds, dtype=dtype)
                except LaneError as e:      # a construct the translation does not know: the scalar loop runs
                    self.lane_error = str(e)
                    self._lane_engines[dtype] = None
            return self._lane_engines[dtype]

    def run_batch(self, X0: np.ndarray, U: np.ndarray, P: np.ndarray | None = None,
                  keep: str = "all", workers: int | None = None, dtype=np.float64,
                  lanes: bool | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Many rollouts on all cores (or ``workers`` threads).

        Parameters
        ----------
        X0 : (b, nx)
        U : (b, n, nu), or (1, n, nu) for inputs every rollout shares (not copied)
        P : (b, np), optional
            Per-rollout parameters (gain sets, ...).
        keep : {"all", "final"}
            Return every state (b, n + 1, nx), or only the last (b, nx) --
            for tuning, where only a cost accumulated in the state matters.
        workers : int, optional
            Threads for this call (default :attr:`workers`, all cores); the object is not changed.
        dtype : numpy dtype
            ``float64``, or ``float32``: the whole step in single precision (lane-parallel, the states returned as
            float32; accuracy: ``tests/sim/test_lanes.py``).
        lanes : bool, optional
            Lane-parallel (:mod:`uar_pin.sim.lanes`) or the scalar loop; default: lanes for two or more rollouts
            (or float32), when the rollout has them. Both give bitwise the same float64 states.

        Returns
        -------
        states, first_bad : ndarray, ndarray (b,) of int
            ``first_bad[i]`` is -1, or the index of rollout i's first state that
            failed the guard (the rollout stopped there).
        """
        X0 = np.ascontiguousarray(X0, dtype=float)
        U = np.ascontiguousarray(U, dtype=float)
        if U.ndim != 3 or X0.ndim != 2 or X0.shape[1] != self.nx or U.shape[0] not in (1, X0.shape[0]) \
                or U.shape[2] != self.nu:
            raise ValueError(f"X0 {X0.shape} and U {U.shape}: expected (b, {self.nx}) and (b or 1, n, {self.nu})")
        if not np.all(np.isfinite(X0)):
            raise ValueError("initial state holds NaN or inf: expected finite values")
        b = X0.shape[0]
        n = U.shape[1]
        if P is None:
            if self.np:
                raise ValueError(f"this rollout takes {self.np} parameters per rollout: expected P of shape (b, np)")
            P = np.zeros((b, 1))
        P = np.ascontiguousarray(P, dtype=float)
        if P.shape[0] != b or (self.np and P.shape[1] != self.np):
            raise ValueError(f"P {P.shape}: expected ({b}, {self.np})")
        keep_all = keep == "all"
        if keep not in ("all", "final"):
            raise ValueError(f"keep={keep!r}: expected 'all' or 'final'")
        dtype = np.dtype(dtype)
        if dtype not in (np.float64, np.float32):
            raise ValueError(f"dtype={dtype}: expected float64 or float32")
        workers = self.workers if workers is None else int(workers)
        if workers < 1:
            raise ValueError(f"workers={workers!r}: expected a number of threads >= 1")
        use_lanes = (b >= 2 or dtype == np.float32) if lanes is None else bool(lanes)
        engine = self.lane_engine(dtype) if use_lanes else None
        if engine is None and dtype != np.float64:
            raise ValueError(f"dtype={dtype}: float32 rollouts are lane-parallel; this rollout has lanes=False")
        # not filled first: the C writes every row up to a rollout's last (or failed) state, and only the rows after a
        # failed state are set to NaN below (a NaN fill of a whole 2,000-step rollout was 3 % of its time)
        states = np.empty((b, n + 1, self.nx) if keep_all else (b, self.nx), dtype=dtype)
        bad = np.full(b, -1, dtype=np.int64)
        w_stride = 0 if U.shape[0] == 1 else n * self.nu
        if engine is not None:
            engine.run(X0, U, w_stride, P, P.shape[1] if self.np else 0, n, keep_all, states, bad, workers)
        else:
            def one(i):
                bad[i] = self._one(X0[i], U[0 if w_stride == 0 else i], P[i], states[i], keep_all)

            if b == 1 or workers == 1:
                for i in range(b):
                    one(i)
            else:
                with ThreadPoolExecutor(workers) as pool:
                    list(pool.map(one, range(b)))
        if keep_all:
            for i in np.flatnonzero(bad >= 0):
                states[i, bad[i] + 1:] = np.nan
        return states, bad


class Simulator:
    """The compiled plant of one robot: build once, roll out many times.

    Parameters
    ----------
    robot : Robot
        Either root; on the free-flyer the results' ``q``/``v`` are the Euler view (``q_native``: the state).
    options : PlantOptions, optional
    """

    def __init__(self, robot: Robot, options: PlantOptions | None = None):
        self.plant = Plant.build(robot, options)
        self.options = self.plant.options
        name = "uar_plant" if self.plant.layout.root == "euler" else "uar_plant_freeflyer"
        self.engine = CompiledRollout(self.plant.outlined_step, self.plant.in_bounds, name)

    @property
    def dt(self) -> float:
        return self.options.dt

    def inputs(self, n_steps: int, **signals) -> np.ndarray:
        """Input array (n_steps, nu) from named signals (``plant.layout.input``).

        Each signal is a constant (scalar or vector) or an array over time
        (n_steps, width); unnamed signals take :data:`uar_pin.sim.plant.INPUT_DEFAULTS`
        (1 for the vehicle scales) or zero.
        """
        return input_array(n_steps, self.plant.layout.input, INPUT_DEFAULTS, signals)

    def times(self, n_steps: int) -> np.ndarray:
        """Start time of each of ``n_steps`` steps, s."""
        return np.arange(n_steps) * self.dt


    def rollout(self, x0: np.ndarray, U: np.ndarray, t0: float = 0.0) -> RolloutResult:
        """One rollout: initial state ``x0`` (nx) at time ``t0`` (s), inputs ``U`` (n, nu) -> :class:`RolloutResult`."""
        X, bad = self.engine.run(x0, U)
        return make_result(X, bad, t0, self.dt, layout=self.plant.layout, euler_view=self.plant.euler_states)

    def rollout_batch(self, X0: np.ndarray, U: np.ndarray, t0: float = 0.0, dtype=np.float64) -> list[RolloutResult]:
        """Many rollouts on all cores, lane-parallel (:mod:`uar_pin.sim.lanes`): ``X0`` (b, nx), ``U`` (b, n, nu), all
        starting at ``t0`` (s) -> results; ``dtype=np.float32``: single-precision states."""
        X, bad = self.engine.run_batch(X0, U, dtype=dtype)
        return [make_result(X[i], bad[i], t0, self.dt, layout=self.plant.layout, euler_view=self.plant.euler_states)
                for i in range(X.shape[0])]
