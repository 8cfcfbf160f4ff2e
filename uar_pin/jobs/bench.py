"""``uar bench``: the compiled plant against the peers, measured side by side in one run.

Three comparisons, each the median of interleaved repeats (the machines are
noisy: a ratio measured in one run holds, a single time does not):

1. **Forward dynamics, ns per call**: the generated ABA (a compiled loop over
   a batch of states) vs ``pinocchio.aba`` called once per state from Python.
2. **Plant RK4 step, us per step, with allocation**: a compiled rollout of
   allocator + exact actuation + RK4 of the twin, vs (a) the loop a user would
   write with Pinocchio (:class:`uar_pin.sim.reference_plant.ReferencePlant`: ``pin.aba``
   + RK4 in Python, NumPy allocation) and (b) MuJoCo's ``mj_step`` with its
   RK4 integrator on the equivalent MJCF generated from the same model
   (:mod:`uar_pin.export.mjcf`; its mass matrix and bias forces are checked against
   Pinocchio before anything is timed). MuJoCo steps without actuation, run
   by its own C loop (``nstep``) -- the most favourable setting for the peer.
3. **Closed loop**: the full step -- plant RK4, allocation, the robot's (8-channel for the paper's)
   LADRC cascade -- against the same MuJoCo step (which has no controller).
4. **Batched throughput**: env-steps per second of 1 and of 1,000 rollouts
   run together on all cores -- the old keys (``1_rollout``, ``1000_rollouts``: the plant, every state kept),
   and, side by side in one interleaved measurement (:func:`batched_throughput`), the plant and the closed loop
   in float64 lanes, float32 lanes and the scalar loop (:mod:`uar_pin.sim.lanes`), the final state kept.
5. **The plant step's operations** (:func:`operation_count`) and the fraction of the machine's peak they reach
   (:func:`machine_peak`: measured, :mod:`uar_pin.jobs.peak`), and the **scalar bound**: the fastest one
   closed-loop step could be with its operations (:func:`closed_loop_operations`) at the measured scalar peak --
   the most any single rollout could beat MuJoCo by on this machine (``scalar_bound``).
6. **Tuning**: 8,000 cost evaluations of the attitude loop in colony batches (:func:`tuning_throughput`).
7. **Flight conditions** (:func:`conditions_step_cost`): the closed loop under the ``outdoor`` profile
   (sensor delay lines and sample-and-hold, rotor scales, ground effect, hub drag against a turbulent wind)
   against the same loop under ``ideal``, us per step side by side, and their ratio
   (``conditions_step_cost_ratio``).

Ratios ``> 1`` mean uar-pin is faster.
"""

from __future__ import annotations

import json
import os
import platform
import re
import statistics
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin

from ..control.allocation import allocator
from ..sim.compile import compile_functions
from ..robot.model import load_robot
from ..sim.plant import INPUT_DEFAULTS, Plant, PlantOptions
from ..sim.reference_plant import ReferencePlant
from ..sim.rollout import CompiledRollout
from ..dynamics.twin import dynamics_functions
from ..core.errors import UarError
from ..core.files import write_atomic

__all__ = ["run_benchmark", "BenchError", "plant_workload", "allocated_step", "n_wrench_inputs", "conditions_step_cost",
           "operation_count", "machine_peak", "closed_loop_operations", "flops_with_calls", "call_count",
           "fused_per_call", "batched_throughput", "tuning_throughput"]


def n_wrench_inputs(plant: Plant) -> int:
    """Inputs of :func:`allocated_step`: [F, tau_phi, tau_theta, tau_psi] replaces the rotors' thrust commands."""
    return 4 + plant.layout.nu - plant.layout.n_rotors


def allocated_step(plant: Plant, outlined: bool = False) -> ca.Function:
    """``step(x, w) -> x_next`` where ``w`` = [wrench (4), the plant's inputs after the thrusts]
    (:func:`n_wrench_inputs`); ``outlined``: on :attr:`Plant.outlined_step` (the ode a call at every stage, as the
    compiled rollouts run it), else on :attr:`Plant.step` (every operation inlined: :func:`operation_count`)."""
    alloc = allocator(plant.robot)
    x = ca.SX.sym("x", plant.step.size1_in(0))
    w = ca.SX.sym("w", n_wrench_inputs(plant))
    thrust, _ = alloc.expression(w[0:4])
    step = plant.outlined_step if outlined else plant.step
    return ca.Function("allocated_plant_step", [x, w], [step(x, ca.vertcat(thrust, w[4:]))])


def operation_count(f: ca.Function) -> dict:
    """Operations of an SX function (the generated C does exactly these, one statement each).

    ``flops``: additions, subtractions, multiplications, divisions, negations and square roots (each one
    floating-point operation); ``math_calls``: transcendental calls (``sin``, ``cos``, ... each a library call of
    tens of operations, counted apart); ``selects``: comparisons, logic and ``if_else`` (bit operations);
    ``moves``: inputs, outputs, constants, copies; ``trig_flops``: the arithmetic of its sines and cosines, which
    the compiled code computes itself (:func:`trig_kernel_flops`), apart from ``flops``; ``trig_fused``: the
    multiply-add pairs among those that it fuses (:data:`TRIG_KERNEL_FUSED`).
    """
    arith = {ca.OP_ADD, ca.OP_SUB, ca.OP_MUL, ca.OP_DIV, ca.OP_NEG, ca.OP_SQ, ca.OP_SQRT, ca.OP_TWICE, ca.OP_INV}
    select = {ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE, ca.OP_NOT, ca.OP_AND, ca.OP_OR, ca.OP_IF_ELSE_ZERO,
              ca.OP_FABS, ca.OP_FMIN, ca.OP_FMAX}
    moves = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_ASSIGN, ca.OP_PARAMETER}
    f = f if f.is_a("SXFunction") else f.expand()
    out = {"flops": 0, "math_calls": 0, "selects": 0, "moves": 0}
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        key = "flops" if op in arith else "selects" if op in select else "moves" if op in moves else "math_calls"
        out[key] += 1
    out["trig_flops"] = trig_kernel_flops(f)
    out["trig_fused"] = trig_kernel_flops(f, TRIG_KERNEL_FUSED)
    return out


# flops of the sin/cos every compiled step runs (uar_pin/sim/templates/trig.h.in), for an angle in the quadrant
# of 0 (attitude and joint angles in flight): the quadrant test (x 2/pi and the rounding, 3), r^2 (1), then the
# sine's polynomial (13) and the cosine's (18); sin and cos of one angle share all but the polynomials
TRIG_KERNEL_FLOPS = {"sin": 3 + 1 + 13, "cos": 3 + 1 + 18, "both": 3 + 1 + 13 + 18}
# of those, the multiply-add pairs the kernel fuses into one instruction each (its FMA: Horner's steps, the last
# products): 6 in the sine's polynomial, 6 in the cosine's
TRIG_KERNEL_FUSED = {"sin": 6, "cos": 6, "both": 6 + 6}


def trig_kernel_flops(f: ca.Function, per_kernel: dict | None = None) -> int:
    """Flops of ``f``'s sines and cosines as the generated code computes them (:data:`TRIG_KERNEL_FLOPS`, arithmetic
    rather than a library call): one kernel per distinct angle, shared by its sine and its cosine; with
    ``per_kernel`` (e.g. :data:`TRIG_KERNEL_FUSED`) that count per kernel instead."""
    per_kernel = TRIG_KERNEL_FLOPS if per_kernel is None else per_kernel
    f = f if f.is_a("SXFunction") else f.expand()
    held, angles = {}, {}                       # work slot -> the instruction whose value it holds; angle -> kinds
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        if op in (ca.OP_SIN, ca.OP_COS):
            angles.setdefault(held.get(f.instruction_input(k)[0]), set()).add("sin" if op == ca.OP_SIN else "cos")
        if op != ca.OP_OUTPUT:
            for slot in f.instruction_output(k):
                held[slot] = k
    return sum(per_kernel["both" if len(kinds) == 2 else next(iter(kinds))] for kinds in angles.values())


def machine_peak(lanes: int) -> dict:
    """The machine's double-precision peak, *measured* (:func:`uar_pin.jobs.peak.measure_peak`: the running clock and
    the separate multiplies and adds per cycle, scalar and in ``lanes``-wide vectors -- the generated code has no
    fused multiply-add, so that lanes and scalar round alike), with the nominal clock of /proc/cpuinfo beside it."""
    from .peak import measure_peak

    nominal = 0.0
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("cpu MHz"):
                nominal = max(nominal, float(line.split(":")[1]) / 1e3)
    except OSError:
        pass
    return {**measure_peak(lanes), "nominal_ghz": nominal}


def flops_with_calls(f: ca.Function, callee_flops: int, trig: bool = False) -> int:
    """Floating-point operations of ``f`` (:func:`operation_count`) with each call node it holds (a function kept
    ``never_inline``, e.g. the plant's ode at every RK4 stage) counted at ``callee_flops``; ``trig``: with the
    arithmetic of ``f``'s own sines and cosines (``trig_flops``; the callee's are then the caller's to include)."""
    ops = operation_count(f)
    return ops["flops"] + (ops["trig_flops"] if trig else 0) + call_count(f) * callee_flops


def call_count(f: ca.Function) -> int:
    """Call nodes in ``f`` (functions kept ``never_inline``, e.g. the plant's ode at every RK4 stage)."""
    f = f if f.is_a("SXFunction") else f.expand()
    return sum(1 for k in range(f.n_instructions()) if f.instruction_id(k) == ca.OP_CALL)


def fused_per_call(f: ca.Function) -> int:
    """Multiply-adds the compiled code of ``f`` fuses into one instruction each (:mod:`uar_pin.sim.fma`, as the
    scalar libraries and the lanes do), per call: its own, and each called function's once per call."""
    from ..sim.fma import fuse_multiply_adds
    from ..sim.lanes import function_bodies

    bodies = function_bodies(f if f.is_a("SXFunction") else f.expand())
    call = re.compile(r"^if \(casadi_f(\d+)\(arg\+")
    done: dict[int, int] = {}

    def total(k: int) -> int:
        if k not in done:
            own = sum(1 for ln in fuse_multiply_adds(bodies[k]) if re.search(r"=uar_f(?:ma|ms|nma)\(", ln))
            done[k] = own + sum(total(int(m.group(1))) for ln in bodies[k] for m in [call.match(ln)] if m)
        return done[k]
    return total(0)


def closed_loop_operations(loop, X: np.ndarray) -> dict:
    """Floating-point operations per step of ``loop`` (a :class:`uar_pin.sim.closedloop.ClosedLoop`), averaged over
    the controller cases its rollout ``X`` (states, n + 1 rows) took: each case's own operations plus its calls of
    the plant's ode (one per RK4 stage) at the ode's (:func:`flops_with_calls`); ``flops_with_trig_*`` with the
    arithmetic of the sines and cosines too (:func:`trig_kernel_flops`); ``fused_*``: the multiply-adds among them
    that the compiled code does as one instruction each (:func:`fused_per_call`), ``fused_with_trig_per_step`` with
    those of the sines' and cosines' polynomials (:data:`TRIG_KERNEL_FUSED`)."""
    ode_ops = operation_count(loop.plant.ode)
    ode = ode_ops["flops"]
    own = [operation_count(case) for case in loop.cases]
    calls = [call_count(case) for case in loop.cases]
    per_case = [o["flops"] + n * ode for o, n in zip(own, calls)]                 # as flops_with_calls counts them
    with_trig = [f + o["trig_flops"] + n * ode_ops["trig_flops"] for f, o, n in zip(per_case, own, calls)]
    fused = [fused_per_call(case) for case in loop.cases]
    fused_trig = [f + o["trig_fused"] + n * ode_ops["trig_fused"] for f, o, n in zip(fused, own, calls)]
    which = np.asarray(loop.case_of.map(X.shape[0] - 1)(X[:-1].T)).ravel().astype(int)
    counts = np.bincount(np.clip(which, 0, len(per_case) - 1), minlength=len(per_case))
    return {"flops_per_step": float(counts @ per_case / counts.sum()), "flops_per_case": per_case,
            "fused_per_step": float(counts @ fused / counts.sum()), "fused_per_case": fused,
            "fused_with_trig_per_step": float(counts @ fused_trig / counts.sum()),
            "flops_with_trig_per_step": float(counts @ with_trig / counts.sum()), "flops_with_trig_per_case": with_trig,
            "ode_flops": ode, "ode_trig_flops": ode_ops["trig_flops"], "case_fractions": (counts / counts.sum()).tolist()}


def plant_workload(plant: Plant, steps: int) -> np.ndarray:
    """The allocated plant's timed inputs (steps, wrench inputs): the robot's weight as thrust and a gentle roll
    torque, 0.05 cos(2 pi t) N m, so that nothing is trivially constant. A cosine, whose roll rate has zero mean: a
    sine's made the roll drift (0.19 rad after 2 s) and the open-loop plant leave its bounds at 16 s."""
    L = plant.layout
    shift = L.n_rotors - 4                        # the wrench's 4 columns replace the rotors' thrust commands
    hover_w = np.zeros(n_wrench_inputs(plant))
    hover_w[0] = plant.robot.weight
    for name, value in INPUT_DEFAULTS.items():    # the vehicle scales (1), shifted by the n - 4 thrust columns
        hover_w[L.input[name].start - shift] = value
    W = np.tile(hover_w, (steps, 1))
    W[:, 1] = 0.05 * np.cos(2 * np.pi * np.arange(steps) * plant.options.dt)
    return W


class BenchError(UarError):
    """A timed workload that did not run as asked."""


def _ran_to_the_end(what: str, bad, n: int, dt: float) -> None:
    """Refuse a timed workload whose rollouts stopped early (a rollout that leaves its bounds stops there, and its
    time per step would then be counted over steps it never flew)."""
    bad = np.atleast_1d(np.asarray(bad))
    if (bad >= 0).any():
        k = int(bad[bad >= 0].min())
        raise BenchError(f"{what}: a timed rollout left its bounds at step {k} of {n} (t = {k * dt:.3f} s): expected "
                         "every step flown, or its speed would be overstated; time fewer steps (--steps)")


def batched_throughput(engines: dict, x0s: dict, inputs: dict, params: dict, batch: int, repeats: int,
                       progress=print, dt: float = 1e-3) -> dict:
    """Env-steps per second of each rollout engine for 1 and ``batch`` rollouts, float64 (lanes and the scalar
    loop) and float32, interleaved (medians).

    ``engines``: ``{label: CompiledRollout}``; ``x0s``, ``inputs`` (n, nu), ``params`` (np or None) by label.
    Returns ``{label: {"float64_1_rollout", "float64_<batch>_rollouts", "scalar_<batch>_rollouts",
    "float32_1_rollout", "float32_<batch>_rollouts", "lanes_float64", "lanes_float32"}}``.
    """
    fns, size = {}, {}
    for label, engine in engines.items():
        n = inputs[label].shape[0]
        X0 = np.tile(x0s[label], (batch, 1))
        U = inputs[label][None]                               # shared by the batch (not copied)
        P = None if params[label] is None else np.tile(params[label], (batch, 1))
        for dtype in ("float64", "float32"):
            engine.lane_engine(np.dtype(dtype))               # compiled before anything is timed
            for b in (1, batch):
                key = f"{dtype}_{b}_rollout" + ("s" if b > 1 else "")
                fns[(label, key)] = (lambda e=engine, b=b, dt=dtype, P=P, X0=X0, U=U:
                                     e.run_batch(X0[:b], U, None if P is None else P[:b], keep="final", dtype=dt))
                size[(label, key)] = b * n
        fns[(label, f"scalar_{batch}_rollouts")] = (lambda e=engine, P=P, X0=X0, U=U:
                                                    e.run_batch(X0, U, P, keep="final", lanes=False))
        size[(label, f"scalar_{batch}_rollouts")] = batch * n
    for (label, key), fn in fns.items():
        _ran_to_the_end(f"batched {label}, {key}", fn()[1], inputs[label].shape[0], dt)
    t = _interleaved(fns, repeats)
    out: dict = {label: {"lanes_float64": e.lane_engine(np.float64).lanes,
                         "lanes_float32": e.lane_engine(np.float32).lanes, "workers": e.workers}
                 for label, e in engines.items()}
    for (label, key), seconds in t.items():
        out[label][key] = size[(label, key)] / seconds
    for label, row in out.items():
        progress(f"batched {label}: " + ", ".join(f"{k} {v / 1e6:.2f} M" for k, v in row.items()
                                                  if isinstance(v, float)) + " env-steps/s")
    return out


def tuning_throughput(evaluations: int = 8000, loop_name: str = "attitude", robot=None, seed: int = 0,
                      progress=print) -> dict:
    """``evaluations`` cost evaluations of ``loop_name``'s tuning problem (default scenario) as ``uar tune`` does
    them: random points of the box in colony batches (``food_sources`` at a time, the ABC's phases)."""
    from ..tuning.config import load_config
    from ..tuning.cost import tuning_problem

    problem = tuning_problem(loop_name, "ladrc", None, robot)
    batch = load_config(None, problem.robot).food_sources
    problem.evaluate(np.full((batch, problem.space.dim), 0.5))      # warm: compiled, buffers allocated
    U = np.random.default_rng(seed).uniform(size=(evaluations, problem.space.dim))
    t0 = time.perf_counter()
    for a in range(0, evaluations, batch):
        problem.evaluate(U[a:a + batch])
    seconds = time.perf_counter() - t0
    out = {"tune_evaluations_per_s": evaluations / seconds, "tune_evaluations": evaluations,
           "tune_evaluations_s": seconds, "tune_batch": batch, "tune_loop": loop_name,
           "tune_steps_per_evaluation": problem.n}
    progress(f"tuning: {evaluations} evaluations of the {loop_name} loop in {seconds:.1f} s "
             f"({out['tune_evaluations_per_s']:.0f}/s, batches of {batch})")
    return out


def montecarlo_throughput(trials: int = 16, repeats: int = 3, progress=print) -> dict:
    """Monte-Carlo trials per second (:func:`uar_pin.jobs.montecarlo.run_trials`: the 50 s mission, the paper's
    robot, ideal conditions, LADRC), one batch of ``trials`` on all cores; the median of ``repeats`` batches
    after a warm one (compiled, buffers allocated)."""
    from .montecarlo import load_mc_config, run_trials

    cfg = load_mc_config()
    cfg["conditions"] = "ideal"
    run_trials("ladrc", range(trials), cfg)
    seconds = _median_time(lambda: run_trials("ladrc", range(trials), cfg), repeats)
    out = {"montecarlo_trials_per_s": trials / seconds, "montecarlo_batch": trials}
    progress(f"Monte-Carlo: {trials} trials of the mission in {seconds:.2f} s ({trials / seconds:.1f} trials/s)")
    return out


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _interleaved_samples(fns: dict, repeats: int, seed: int = 0) -> dict[str, list[float]]:
    """Seconds of every call of each fn, the fns taking turns so that machine noise hits all alike, in an order
    drawn afresh every round (seeded): in a fixed order one fn always runs right after the same other, and a
    rollout run just after MuJoCo's measured up to 1.14x slower than the same rollout in a shuffled order."""
    samples = {k: [] for k in fns}
    order = list(fns)
    rng = np.random.default_rng(seed)
    for _ in range(repeats):
        for i in rng.permutation(len(order)):
            k = order[i]
            t0 = time.perf_counter()
            fns[k]()
            samples[k].append(time.perf_counter() - t0)
    return samples


def _interleaved(fns: dict, repeats: int, seed: int = 0) -> dict[str, float]:
    """Median seconds per call of each fn over :func:`_interleaved_samples`' turns."""
    return {k: statistics.median(v) for k, v in _interleaved_samples(fns, repeats, seed).items()}


def conditions_step_cost(robot, steps: int = 2000, repeats: int = 7, progress=print, profile: str = "outdoor") -> dict:
    """us per closed-loop step (LADRC) under ``profile`` and under ``ideal``, interleaved medians, and their ratio.

    Both hover at the start of the mission with the inputs their conditions make (:func:`uar_pin.scenario.
    conditions.realise`, seed 0); the compiled loops are the ones ``uar simulate`` flies. Medians (and the
    fastest) of ``3 * repeats`` interleaved turns: the two costs differ by less than a loaded machine's noise.
    """
    from ..control.gains import default_gains
    from ..scenario.conditions import IDEAL, load_conditions, realise
    from ..scenario.run import closed_loop

    dt = PlantOptions().dt
    gains = default_gains(robot, "ladrc")
    runs, nc = {}, len(robot.channels)
    for name, c in (("ideal", IDEAL), (profile, load_conditions(profile, dt=dt))):
        loop = closed_loop(robot, "ladrc", dt, c)
        x0 = loop.initial_state(gains)
        series = realise(c, 0, steps, dt, nc, robot.rotors.count)
        extra = {k: series[k] for k in ("thrust_scale", "wind_velocity") if k in loop.w_index}
        W = loop.inputs(steps, reference=x0[:nc], measurement_noise=series["measurement_noise"], **extra)
        P = loop.parameters(gains)
        _ran_to_the_end(f"closed loop under {name}", loop.engine.run(x0, W, P)[1], steps, dt)    # and warm up
        runs[name] = (lambda lp=loop, a=x0, b=W, p=P: lp.engine.run(a, b, p))
    # a ratio of two ~us costs: more turns than the others need
    samples = _interleaved_samples(runs, 3 * repeats)
    us = {k: statistics.median(v) / steps * 1e6 for k, v in samples.items()}
    fastest = {k: min(v) / steps * 1e6 for k, v in samples.items()}
    ratio = us[profile] / us["ideal"]
    progress(f"closed loop under conditions: {profile} {us[profile]:.2f} us/step, ideal {us['ideal']:.2f} us/step "
             f"-> {ratio:.2f}x the cost (fastest turns: {fastest[profile]:.2f} and {fastest['ideal']:.2f} us/step)")
    return {"conditions_step_us": us, "conditions_step_us_fastest": fastest, "conditions_step_cost_ratio": ratio}


def _check_mujoco_model(robot, mj, mujoco, rng, full_mass_matrix, arm: slice) -> float:
    """Largest relative difference of MuJoCo's M and bias forces from Pinocchio's at seeded states."""
    model, data = robot.model, robot.model.createData()
    d = mujoco.MjData(mj)
    worst = 0.0
    for _ in range(20):
        q = rng.uniform(-1.0, 1.0, model.nq)
        q[arm] = rng.uniform(model.lowerPositionLimit[arm], model.upperPositionLimit[arm])
        v = rng.normal(size=model.nv)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(mj, d)
        M_mj = full_mass_matrix(mj, d)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.nonLinearEffects(model, data, q, v)
        worst = max(worst, np.abs(M_mj - M).max() / max(1.0, np.abs(M).max()),
                    np.abs(d.qfrc_bias - b).max() / max(1.0, np.abs(b).max()))
    return worst


def run_benchmark(steps: int = 2000, repeats: int = 7, batch: int = 1000, batch_steps: int = 1000,
                  json_path: str | Path | None = None, progress=print, robot=None, startup: bool = True,
                  tune_evaluations: int = 8000, montecarlo_trials: int = 16) -> dict:
    """Run the three comparisons and return (and optionally write) the results.

    Parameters
    ----------
    steps : int
        Plant steps per timed rollout (1 ms each).
    repeats : int
        Interleaved repeats per measurement; medians are reported.
    batch : int
        Rollouts in the batched-throughput measurement.
    batch_steps : int
        Steps per rollout in that measurement.
    json_path : path, optional
        Where to write the results as JSON.
    progress : callable
        Receives one line per stage.
    robot : Robot, optional
        The robot whose plant is timed (Euler root; default: the paper's).
    startup : bool
        Also time whole processes (:mod:`uar_pin.jobs.startup_bench`: ``mission_wall_s``,
        ``fresh_cache_first_mission_s``, ``uar --help``), some 40 s; always on the paper's mission.
    tune_evaluations : int
        Tuning cost evaluations timed (:func:`tuning_throughput`; 0: skip).
    montecarlo_trials : int
        Monte-Carlo trials per timed batch (:func:`montecarlo_throughput`: ``montecarlo_trials_per_s``; 0: skip).

    Returns
    -------
    dict
        Times (s) and ratios; ``speedup_vs_mujoco_rk4`` and
        ``speedup_vs_python_pinocchio`` are ratios of medians of the
        per-step times (> 1: uar-pin is faster); with ``startup``, ``mission_wall_s`` and
        ``fresh_cache_first_mission_s`` (s, whole processes) and the rest under ``"startup"``.
    """
    import mujoco

    from ..export.mjcf import full_mass_matrix, mjcf_from_model

    rng = np.random.default_rng(0)
    robot = robot or load_robot()
    options = PlantOptions(dt=1e-3)
    plant = Plant.build(robot, options)
    L = plant.layout
    nq, arm = L.nq, L.q["joints"]
    out_of = {"robot": robot.spec.source, "rotors": L.n_rotors, "joints": L.n_joints}
    out: dict = {"machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                             "python": platform.python_version(), "casadi": ca.__version__,
                             "pinocchio": pin.__version__, "mujoco": mujoco.__version__},
                 "steps": steps, "repeats": repeats, "dt_s": options.dt, **out_of}

    # 1. forward dynamics
    progress("compiling the generated ABA and the allocated RK4 plant (cached after the first run) ...")
    F = dynamics_functions(robot)
    n_states = 10_000
    qs, vs, ts = (ca.MX.sym(s, nq, n_states) for s in ("q", "v", "tau"))
    mp = ca.MX.sym("payload_mass", 1, n_states)
    aba_batch = ca.Function("aba_batch", [qs, vs, ts, mp], [F["aba"].map(n_states)(qs, vs, ts, mp)])
    aba_c = compile_functions([aba_batch], "uar_bench_aba")["aba_batch"]
    Q = rng.uniform(-1, 1, (n_states, nq))
    Q[:, arm] = rng.uniform(robot.joints.lower, robot.joints.upper, (n_states, robot.joints.count))
    V, T = rng.normal(size=(n_states, nq)), rng.normal(size=(n_states, nq))
    P = np.zeros(n_states)
    (ddq_c,) = aba_c(Q, V, T, P)
    model, data = robot.model, robot.model.createData()
    ddq_pin = np.array([pin.aba(model, data, Q[k], V[k], T[k]) for k in range(200)])
    agree = float(np.abs(ddq_c[:200] - ddq_pin).max() / np.abs(ddq_pin).max())
    n_py = 2000

    def pin_loop():
        for k in range(n_py):
            pin.aba(model, data, Q[k], V[k], T[k])

    t = _interleaved({"generated": lambda: aba_c(Q, V, T, P), "pinocchio": pin_loop}, repeats)
    fd = {"generated_ns_per_call": t["generated"] / n_states * 1e9,
          "pinocchio_python_ns_per_call": t["pinocchio"] / n_py * 1e9,
          "relative_difference": agree}
    fd["speedup"] = fd["pinocchio_python_ns_per_call"] / fd["generated_ns_per_call"]
    out["forward_dynamics"] = fd
    progress(f"forward dynamics: generated {fd['generated_ns_per_call']:.0f} ns/call, pin.aba from Python "
             f"{fd['pinocchio_python_ns_per_call']:.0f} ns/call -> {fd['speedup']:.1f}x")

    # 2. plant RK4 step with allocation
    engine = CompiledRollout(allocated_step(plant, outlined=True), plant.in_bounds, "uar_bench_plant")
    W = plant_workload(plant, steps)
    t_grid = np.arange(steps) * options.dt
    x0 = plant.hover_state()
    ref = ReferencePlant(robot, options)
    alloc = allocator(robot)
    U_ref = np.zeros((steps, L.nu))
    for name, value in INPUT_DEFAULTS.items():
        U_ref[:, L.input[name]] = value
    n_ref = max(200, steps // 10)

    def python_loop():
        x = x0.copy()
        for k in range(n_ref):
            # what a user writes: allocate with NumPy, then RK4 on pin.aba
            f = np.clip(alloc.B_pinv @ W[k, 0:4], alloc.f_min, alloc.f_max)
            U_ref[k, L.input["thrust_cmd"]] = f
            U_ref[k, L.n_rotors:] = W[k, 4:]
            x = ref.step(x, U_ref[k])

    mj = mujoco.MjModel.from_xml_string(mjcf_from_model(robot.model, timestep=options.dt, integrator="RK4"))
    mismatch = _check_mujoco_model(robot, mj, mujoco, rng, full_mass_matrix, arm)
    if mismatch > 1e-9:
        raise RuntimeError(f"the generated MJCF disagrees with Pinocchio (relative {mismatch:.2e}): not timing it")
    mj_data = mujoco.MjData(mj)
    mj_data.qpos[:] = x0[:nq]

    def mujoco_steps():
        mujoco.mj_step(mj, mj_data, nstep=steps)

    n_mj_py = max(200, steps // 4)

    def mujoco_python_loop():
        for _ in range(n_mj_py):
            mujoco.mj_step(mj, mj_data)

    from ..sim.closedloop import ClosedLoop
    from ..control.gains import default_gains

    loop = ClosedLoop(robot, "ladrc", options)
    r_cl = np.zeros((steps, nq))
    r_cl[:, 2] = 1.0
    r_cl[:, 0] = 0.2 * np.sin(0.5 * t_grid)                 # a slow x sweep: every loop is working
    if L.n_joints:                                          # the first joint swings within its limits
        lo, hi = robot.joints.lower[0], robot.joints.upper[0]
        r_cl[:, arm.start] = np.clip(-0.3 * (1 - np.cos(t_grid)), lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo))
    W_cl = loop.inputs(steps, reference=r_cl)
    gains_cl = default_gains(robot, "ladrc")
    x0_cl = loop.initial_state(gains_cl)
    P_cl = loop.parameters(gains_cl)
    _ran_to_the_end("plant RK4 step", engine.run(x0, W)[1], steps, options.dt)          # and warm up
    X_cl, bad_cl = loop.engine.run(x0_cl, W_cl, P_cl)
    _ran_to_the_end("closed loop", bad_cl, steps, options.dt)
    samples = _interleaved_samples({"uar": lambda: engine.run(x0, W),
                                    "closed_loop": lambda: loop.engine.run(x0_cl, W_cl, P_cl),
                                    "python": python_loop, "mujoco": mujoco_steps,
                                    "mujoco_python": mujoco_python_loop}, repeats)
    t = {k: statistics.median(v) for k, v in samples.items()}
    # the fastest turn of each, beside the medians: on a noisy host the least disturbed run of the same work
    fastest = {k: min(v) for k, v in samples.items()}
    step_us = {"uar_compiled_rk4_with_allocation": t["uar"] / steps * 1e6,
               "python_pinocchio_rk4": t["python"] / n_ref * 1e6,
               "uar_closed_loop_ladrc": t["closed_loop"] / steps * 1e6,
               "mujoco_rk4_nstep": t["mujoco"] / steps * 1e6,
               "mujoco_rk4_python_loop": t["mujoco_python"] / n_mj_py * 1e6}
    out["plant_step_us"] = step_us
    out["mujoco_model_check_relative"] = mismatch
    out["speedup_vs_mujoco_rk4"] = step_us["mujoco_rk4_nstep"] / step_us["uar_compiled_rk4_with_allocation"]
    out["speedup_vs_python_pinocchio"] = step_us["python_pinocchio_rk4"] / step_us["uar_compiled_rk4_with_allocation"]
    out["closed_loop_speedup_vs_mujoco_rk4"] = step_us["mujoco_rk4_nstep"] / step_us["uar_closed_loop_ladrc"]
    out["plant_step_us_fastest"] = {"uar_compiled_rk4_with_allocation": fastest["uar"] / steps * 1e6,
                                    "uar_closed_loop_ladrc": fastest["closed_loop"] / steps * 1e6,
                                    "mujoco_rk4_nstep": fastest["mujoco"] / steps * 1e6}
    out["speedup_vs_mujoco_rk4_fastest"] = fastest["mujoco"] / fastest["uar"]
    out["closed_loop_speedup_vs_mujoco_rk4_fastest"] = fastest["mujoco"] / fastest["closed_loop"]
    progress(f"plant RK4 step: uar-pin {step_us['uar_compiled_rk4_with_allocation']:.2f} us, "
             f"MuJoCo {step_us['mujoco_rk4_nstep']:.2f} us (its C loop; {step_us['mujoco_rk4_python_loop']:.2f} us "
             f"from Python), Python+Pinocchio {step_us['python_pinocchio_rk4']:.1f} us")
    progress(f"  -> {out['speedup_vs_mujoco_rk4']:.1f}x faster than MuJoCo RK4, "
             f"{out['speedup_vs_python_pinocchio']:.0f}x faster than the Python+Pinocchio loop")
    progress(f"closed loop (plant RK4 + allocation + {len(robot.channels)}-channel LADRC cascade): "
             f"{step_us['uar_closed_loop_ladrc']:.2f} us/step -> {out['closed_loop_speedup_vs_mujoco_rk4']:.1f}x "
             "faster than MuJoCo's RK4 step alone")
    progress(f"  fastest turns: plant {out['speedup_vs_mujoco_rk4_fastest']:.1f}x, closed loop "
             f"{out['closed_loop_speedup_vs_mujoco_rk4_fastest']:.1f}x (MuJoCo "
             f"{out['plant_step_us_fastest']['mujoco_rk4_nstep']:.2f} us, closed loop "
             f"{out['plant_step_us_fastest']['uar_closed_loop_ladrc']:.2f} us)")

    # 4. batched throughput: the old keys (the plant, float64: lanes for the batch, the scalar loop for one)
    Wb = np.tile(W[:batch_steps], (batch, 1, 1))
    X0 = np.tile(x0, (batch, 1))
    _ran_to_the_end(f"batched plant, {batch} rollouts", engine.run_batch(X0, Wb, keep="final")[1], batch_steps,
                    options.dt)
    one = _median_time(lambda: engine.run_batch(X0[:1], Wb[:1]), repeats)
    many = _median_time(lambda: engine.run_batch(X0, Wb), max(3, repeats // 2))
    out["batched_env_steps_per_s"] = {"1_rollout": batch_steps / one, f"{batch}_rollouts": batch * batch_steps / many,
                                      "workers": engine.workers}
    progress(f"batched: 1 rollout {batch_steps / one / 1e6:.2f} M env-steps/s, {batch} rollouts "
             f"{batch * batch_steps / many / 1e6:.2f} M env-steps/s on {engine.workers} threads")
    # ... and side by side: plant and closed loop, float64 lanes / scalar loop / float32, final state kept
    rows = batched_throughput({"plant": engine, "closed_loop": loop.engine}, {"plant": x0, "closed_loop": x0_cl},
                              {"plant": W[:batch_steps], "closed_loop": W_cl[:batch_steps]},
                              {"plant": None, "closed_loop": P_cl}, batch, max(1, repeats // 2), progress, options.dt)
    for label, row in rows.items():
        for key, value in row.items():
            out["batched_env_steps_per_s"][f"{label}_{key}"] = value
    mj_rate = 1e6 / step_us["mujoco_rk4_nstep"]
    out["batched_speedup_vs_mujoco_rk4"] = {f"{label}_float64": rows[label][f"float64_{batch}_rollouts"] / mj_rate
                                            for label in rows}
    ops = operation_count(allocated_step(plant))
    # what the compiled rollouts execute: the outlined step, whose RK4 sums also run over the entries the inlined
    # step folds away (structural zeros of the ode) -- a few per cent more
    ops["executed_flops"] = flops_with_calls(allocated_step(plant, outlined=True), operation_count(plant.ode)["flops"])
    # each fused multiply-add is two flops in one instruction; the machine's peak is measured in separate multiplies
    # and adds, so the fractions of it compare operations: flops less the fused pairs
    ops["fused_multiply_adds"] = fused_per_call(allocated_step(plant, outlined=True))
    peak = machine_peak(rows["plant"]["lanes_float64"])
    achieved = ops["executed_flops"] * rows["plant"][f"float64_{batch}_rollouts"] / 1e9
    achieved_ops = (ops["executed_flops"] - ops["fused_multiply_adds"]) * rows["plant"][f"float64_{batch}_rollouts"] / 1e9
    out["plant_step_operations"] = {**ops, "machine": peak, "achieved_gflops": achieved,
                                    "achieved_gops": achieved_ops, "fraction_of_peak": achieved_ops / peak["peak_gflops"]}
    progress(f"machine (measured): {peak['ghz']:.2f} GHz running (nominal {peak['nominal_ghz']:.2f}), "
             f"{peak['scalar_flops_per_cycle']:.2f} scalar and {peak['vector_flops_per_cycle']:.1f} vector "
             f"({peak['lanes']} lanes) double multiplies/adds per cycle -> {peak['peak_gflops']:.0f} GFLOP/s on "
             f"{peak['cores']} cores")
    progress(f"plant step: {ops['flops']} flops ({ops['executed_flops']} as compiled, the ode a call per stage, "
             f"{ops['fused_multiply_adds']} multiply-adds of them fused) + {ops['math_calls']} math calls + "
             f"{ops['selects']} selects; {achieved:.1f} GFLOP/s batched, {achieved_ops:.1f} G operations/s (a fused "
             f"multiply-add one) = {100 * out['plant_step_operations']['fraction_of_peak']:.1f} % of the measured "
             f"{peak['peak_gflops']:.0f} G/s")
    cl_ops = closed_loop_operations(loop, X_cl)
    scalar_gflops = peak["scalar_gflops_per_core"]
    bound = {**cl_ops, "scalar_gflops_per_core": scalar_gflops,
             "min_closed_loop_step_us": (cl_ops["flops_with_trig_per_step"] - cl_ops["fused_with_trig_per_step"])
             / scalar_gflops / 1e3,
             "min_plant_step_us": (ops["executed_flops"] + ops["trig_flops"] - ops["fused_multiply_adds"]
                                   - ops["trig_fused"]) / scalar_gflops / 1e3}
    bound["max_closed_loop_speedup_vs_mujoco_rk4"] = step_us["mujoco_rk4_nstep"] / bound["min_closed_loop_step_us"]
    bound["closed_loop_fraction_of_scalar_peak"] = bound["min_closed_loop_step_us"] / step_us["uar_closed_loop_ladrc"]
    bound["plant_fraction_of_scalar_peak"] = bound["min_plant_step_us"] / step_us["uar_compiled_rk4_with_allocation"]
    out["scalar_bound"] = bound
    progress(f"scalar bound: the closed loop's {cl_ops['flops_with_trig_per_step']:.0f} flops per step (sines and "
             f"cosines at their arithmetic; selects and other math calls not counted), "
             f"{cl_ops['flops_with_trig_per_step'] - cl_ops['fused_with_trig_per_step']:.0f} operations with "
             f"{cl_ops['fused_with_trig_per_step']:.0f} multiply-adds fused, take >= {bound['min_closed_loop_step_us']:.2f} us at "
             f"the measured scalar peak "
             f"({scalar_gflops:.1f} GFLOP/s per core) -> no single rollout beats MuJoCo's step by more than "
             f"{bound['max_closed_loop_speedup_vs_mujoco_rk4']:.1f}x here; this one runs at "
             f"{100 * bound['closed_loop_fraction_of_scalar_peak']:.0f} % of that peak (the plant alone "
             f"{100 * bound['plant_fraction_of_scalar_peak']:.0f} %)")
    if tune_evaluations:
        out.update(tuning_throughput(tune_evaluations, robot=robot, progress=progress))
    out.update(conditions_step_cost(robot, steps, repeats, progress))
    if montecarlo_trials:
        out.update(montecarlo_throughput(montecarlo_trials, max(1, repeats // 2), progress))
    if startup:
        from .startup_bench import startup_benchmark

        out["startup"] = startup_benchmark(repeats=(repeats + 1) // 2, fresh_repeats=min(2, repeats),
                                           progress=progress)
        out["mission_wall_s"] = out["startup"]["mission_wall_s"]
        out["mission_with_replay_wall_s"] = out["startup"]["mission_with_replay_wall_s"]
        out["fresh_cache_first_mission_s"] = out["startup"]["fresh_cache_first_mission_s"]
    if json_path is not None:
        Path(json_path).parent.mkdir(parents=True, exist_ok=True)
        write_atomic(Path(json_path), json.dumps(out, indent=2))
        progress(f"wrote {json_path}")
    return out
