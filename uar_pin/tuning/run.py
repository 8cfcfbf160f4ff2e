"""``uar tune``: ABC (or CMA-ES) tuning of one loop of the cascade on the IITAE cost (Section 4.2, Eq. 41).

One job, :func:`run_tuning` (the optimizers in :mod:`uar_pin.tuning.optimizers`, the checkpoint in
:mod:`uar_pin.tuning.checkpoint`, the figures in :mod:`uar_pin.tuning.figures`)::

    result = run_tuning("attitude", controller="ladrc", budget=8000, seed=0, out="runs/att")

* the cost, its scenario and the search box come from a tuning config
  (:func:`uar_pin.tuning.config.config_text`, printed by :func:`print_config`):
  steps on the loop's channels (the arm loop's from the robot description, ``Robot.arm_tuning``), Eq. 41 summed over them, a finite penalty for
  a diverged or unsettled rollout (:mod:`uar_pin.tuning.cost`);
* or, with ``cost="mission"``, the job itself: the mission under a conditions
  profile, averaged over ``trials`` sampled Monte-Carlo trials that every gain
  set flies (common random numbers; :mod:`uar_pin.tuning.mission_cost`), tuning
  one loop's channels or every loop's (``loop_name="all"``);
* the optimizer is Karaboga's ABC (:mod:`uar_pin.tuning.colony`) or, as its peer at the
  same budget, CMA-ES from the ``cmaes`` package (IPOP restarts when it
  stops early); both work on the same unit cube, start from the default
  gains (ABC: food source 0; CMA-ES: the mean, evaluated first) and evaluate
  a whole phase (ABC) or generation (CMA-ES) as one batch of compiled
  closed-loop rollouts on all cores;
* only the tuned loop's channels change; every other channel keeps its
  default gains; ``budget`` counts every closed-loop evaluation the
  optimizer makes (the one extra rollout of the default gains for the report
  is not counted).

**Outputs** in ``out``: ``gains.toml`` (the full cascade, readable by
:func:`uar_pin.control.load_gains` and ``uar simulate``'s
``controller.gains``), ``tuning.json`` (best cost per cycle, evaluations,
wall time, seed, box, the default's and the best gains' cost terms, final
gains), ``convergence.png`` (Fig. 5: best cost against evaluations),
``parameters.png`` (Fig. 6: best gains against cycle), ``responses.png``
(Fig. 4: the loop's step responses before and after) and ``checkpoint.json``.

**Checkpoint and resume.** After every cycle the whole state -- the
optimizer's (colony or CMA-ES distribution), its random stream, the history,
the evaluation count -- is written atomically (temporary file + rename) to
``checkpoint.json``; floats are stored exactly (JSON floats round-trip,
CMA-ES arrays as base64 of their bytes). ``resume=True`` continues from it,
and the final result is the same, bit for bit, as an uninterrupted run with
the same seed and budget. On Ctrl-C the best gains found so far are written
(``gains.toml``, ``tuning.json`` with ``"interrupted": true``) before the
``KeyboardInterrupt`` goes on; the checkpoint stays at the last whole cycle.

**Randomness.** ABC: one ``numpy.random.Generator`` (PCG64) seeded with
``seed``. CMA-ES: the package's ``RandomState`` is reseeded before each
generation from ``SeedSequence([seed, restart, generation])`` (the package's
pickled state leaves its generator out, so a per-generation seed is what
makes a checkpoint complete).
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from ..control.gains import LOOPS
from ..control.kinds import kind_names
from ..core import interrupt
from ..core.cluster import connect
from ..scenario.spec import robot_file_of
from .checkpoint import checkpoint_path, read_checkpoint, write_atomic, write_checkpoint
from .config import TuningConfig, TuningError, load_config
from .cost import tuning_problem
from .distributed import ClusterEvaluator, ProblemSpec
from .figures import tuning_figures
from .mission_cost import ALL_LOOPS, mission_problem
from .optimizers import OPTIMIZER_CLASSES, OPTIMIZERS
from .result import TuningResult

__all__ = ["run_tuning", "TuningResult", "tuning_benchmark"]


COSTS = ("step", "mission")


def _validate_request(loop_name, controller, budget, seed, optimizer, cost="step", trials=None, trial_seed=None,
                      scheduler=None):
    if cost not in COSTS:
        raise TuningError(f"cost = {cost!r}: expected one of {list(COSTS)} (Eq. 41 on the loop's steps, or the "
                          "mission over sampled trials)")
    if loop_name == ALL_LOOPS and cost != "mission":
        raise TuningError(f"loop = {loop_name!r}: expected cost = 'mission' (the step cost scores one loop's steps)")
    if loop_name not in LOOPS and loop_name != ALL_LOOPS:
        raise TuningError(f"loop = {loop_name!r}: expected one of {[*LOOPS, ALL_LOOPS]}")
    for name, value, lo in (("trials", trials, 1), ("trial_seed", trial_seed, 0)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo):
            raise TuningError(f"{name} = {value!r}: expected an integer >= {lo}")
    if cost == "step" and (trials is not None or trial_seed is not None):
        raise TuningError(f"trials = {trials!r}, trial_seed = {trial_seed!r}: expected cost = 'mission' (the step "
                          "cost flies no trials)")
    if cost == "mission" and scheduler:
        raise TuningError(f"scheduler = {scheduler!r}: expected none with cost = 'mission' (its trials run on "
                          "this machine's cores)")
    if controller not in kind_names():
        raise TuningError(f"controller = {controller!r}: expected " + " or ".join(repr(k) for k in kind_names()))
    if optimizer not in OPTIMIZERS:
        raise TuningError(f"optimizer = {optimizer!r}: expected one of {list(OPTIMIZERS)}")
    if isinstance(budget, bool) or not isinstance(budget, (int, np.integer)) or budget < 1:
        raise TuningError(f"budget = {budget!r}: expected a number of evaluations >= 1")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise TuningError(f"seed = {seed!r}: expected an integer >= 0")


FEW_CYCLES = 5          # ABC cycles below which `uar tune` warns that the budget hardly lets the colony search


def run_tuning(loop_name: str, controller: str = "ladrc", budget: int = 8000, seed: int = 0, out=None,
               resume: bool = False, optimizer: str = "abc", config=None, progress: bool = True,
               max_cycles: int | None = None, callback=None, robot=None, plots: bool = True,
               scheduler: str | None = None, scheduler_timeout: float | None = None, cost: str = "step",
               mission: str | None = None, conditions: str | None = None, trials: int | None = None,
               trial_seed: int | None = None) -> TuningResult:
    """Tune ``loop_name``'s channels of the ``controller`` cascade with ``budget`` closed-loop evaluations.

    Parameters
    ----------
    loop_name : {"attitude", "position", "arm", "all"}
        The loop whose channels are tuned; ``"all"``: every loop's (``cost="mission"`` only).
    controller : str
        A registered controller kind (:data:`uar_pin.control.kinds.KIND_NAMES`).
    budget : int
        Closed-loop evaluations the optimizer may make (ABC: at least ``food_sources``).
    seed : int
        Seed of the optimizer's random stream; the same seed gives the same result bit for bit.
    out : path, optional
        Output folder (module docstring); ``None`` writes nothing (no checkpoint either).
    resume : bool
        Continue from ``out/checkpoint.json`` (same loop, controller, optimizer, seed and config).
    optimizer : {"abc", "cmaes"}
    config : TuningConfig, path or None
        Tuning config (``None``: the robot's default, :func:`uar_pin.tuning.config.config_text`).
    progress : bool
        A ``tqdm`` bar on stderr with the best cost so far.
    max_cycles : int, optional
        Stop (as if interrupted, checkpoint kept) once this many cycles are complete.
    callback : callable, optional
        ``callback(info)`` after every cycle's checkpoint, ``info`` a dict with ``cycle``,
        ``evaluations`` and ``best_cost``; raising ``KeyboardInterrupt`` from it acts as Ctrl-C.
    robot : Robot, optional
        Default: :func:`uar_pin.load_robot`.
    plots : bool
        Write the PNG figures (with ``out``).
    scheduler : str, optional
        Address of a Dask distributed scheduler: every batch of the optimizer runs there, chunk by chunk
        (:mod:`uar_pin.tuning.distributed`), with the same results as here. ``robot`` must then come from a
        robot file (the workers load it), or be ``None``.
    scheduler_timeout : float, optional
        s: how long the scheduler may take to answer (default :data:`uar_pin.core.cluster.SCHEDULER_TIMEOUT`).
    cost : {"step", "mission"}
        ``"step"``: Eq. 41 on the loop's step sequence (:mod:`uar_pin.tuning.cost`, the paper's); ``"mission"``:
        the mission under a conditions profile over sampled trials (:mod:`uar_pin.tuning.mission_cost`).
    mission : path, optional
        Mission file of the mission cost (default: the config's ``[mission] file``, "" = the built-in mission).
    conditions : str, optional
        Flight-conditions profile (name or file) of the mission cost (default: the config's, ``"lab"``).
    trials : int, optional
        K, trials every gain set flies (default: the config's, 4).
    trial_seed : int, optional
        Seed of the trials' draws (default: the config's, 1000); check the result on other seeds.

    Returns
    -------
    TuningResult
    """
    _validate_request(loop_name, controller, budget, seed, optimizer, cost, trials, trial_seed, scheduler)
    if cost == "step" and (mission is not None or conditions is not None):
        raise TuningError(f"mission = {mission!r}, conditions = {conditions!r}: expected cost = 'mission' (the step "
                          "cost flies its own noise-free steps)")
    budget, seed = int(budget), int(seed)
    worker_robot = robot_file_of(robot, TuningError, "the tuning batches") if scheduler else ""
    if robot is None:
        from ..robot.model import load_robot
        robot = load_robot()
    cfg = config if isinstance(config, TuningConfig) else load_config(config, robot)
    if optimizer == "abc" and budget < cfg.food_sources:
        raise TuningError(f"budget = {budget}: expected >= abc.food_sources = {cfg.food_sources} (the first "
                          f"colony alone costs that many evaluations)")
    cycles = (budget - cfg.food_sources) / (2 * cfg.food_sources)
    if optimizer == "abc" and cycles < FEW_CYCLES and not resume:
        import sys

        print(f"uar: warning: budget = {budget} with abc.food_sources = {cfg.food_sources} is {cycles:.1f} colony "
              f"cycles (2 x {cfg.food_sources} evaluations each, after the first colony): mostly a random search; "
              "a smaller colony searches longer (README \"Tuning on the mission\")", file=sys.stderr)
    identity = {"loop": loop_name, "controller": controller, "optimizer": optimizer, "seed": seed,
                "config": cfg.text, "root": robot.root}
    if cost == "mission":
        cfg = _with_mission(cfg, mission, conditions, trials, trial_seed)
        problem = mission_problem(loop_name, controller, cfg, robot)
        identity["cost"] = dataclasses.asdict(cfg.mission)      # the checkpoint's run: the same trials
    else:
        problem = tuning_problem(loop_name, controller, cfg, robot)
    space = problem.space
    ckpt = checkpoint_path(out)

    default_terms = problem.evaluate_gains(problem.defaults)
    history = {"cycle": [], "evaluations": [], "best_cost": [], "best_point": []}
    wall_before = 0.0
    if resume:
        state = read_checkpoint(ckpt, identity, cfg.source)
        try:
            opt = OPTIMIZER_CLASSES[optimizer].from_state(state["optimizer_state"])
            history = state["history"]
            wall_before = float(state["wall_time"])
            if not all(isinstance(history.get(k), list) for k in ("cycle", "evaluations", "best_cost", "best_point")):
                raise KeyError("history")
        except (KeyError, IndexError, TypeError, ValueError, AttributeError) as exc:
            raise TuningError(f"{ckpt}: a checkpoint of this run but its {exc!s} is missing or malformed: expected "
                              "a checkpoint this command wrote (delete it to start again)") from None
    else:
        opt = OPTIMIZER_CLASSES[optimizer].create(space.dim, space.default_point, seed, cfg)

    client = connect(scheduler, scheduler_timeout, TuningError) if scheduler else None   # before any output
    batch = problem.evaluate if client is None else ClusterEvaluator(
        client, ProblemSpec(loop_name, controller, cfg.text, cfg.source, worker_robot, robot.root), problem.chunk)
    if out is not None:
        Path(out).mkdir(parents=True, exist_ok=True)
    live = {"x": opt.best_x, "f": opt.best_f}
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=budget, initial=min(opt.evaluations, budget), unit="eval",
                   desc=f"{optimizer} {loop_name} ({controller})", dynamic_ncols=True)

    def evaluate(U):
        f = batch(U)
        i = int(np.argmin(f))
        if f[i] < live["f"]:
            live["x"], live["f"] = np.asarray(U[i], dtype=float).copy(), float(f[i])
        if bar is not None:
            bar.update(len(U))
            bar.set_postfix(best=f"{live['f']:.4g}", refresh=False)
        return f

    def record():
        history["cycle"].append(int(opt.cycle))
        history["evaluations"].append(int(opt.evaluations))
        history["best_cost"].append(float(opt.best_f))
        history["best_point"].append([float(x) for x in opt.best_x])

    t_start = time.perf_counter()

    def save_checkpoint():
        if ckpt is None:
            return
        write_checkpoint(ckpt, {**identity, "budget": budget, "config_source": cfg.source,
                                "wall_time": wall_before + time.perf_counter() - t_start, "history": history,
                                "optimizer_state": opt.state_dict()})

    interrupted = False
    try:
        if not opt.initialized:
            opt.initialize(evaluate)
            record()
            save_checkpoint()
        while opt.evaluations < budget and (max_cycles is None or opt.cycle < max_cycles):
            opt.step(evaluate, budget - opt.evaluations)
            record()
            save_checkpoint()
            if callback is not None:
                callback({"cycle": opt.cycle, "evaluations": opt.evaluations, "best_cost": opt.best_f})
            interrupt.check()           # a Ctrl-C a library swallowed stops here, the cycle saved
    except BaseException:      # Ctrl-C (KeyboardInterrupt) or any failure: keep what was found, then go on
        interrupted = True
        raise
    finally:
        if bar is not None:
            bar.close()
        if client is not None:
            client.close()
        wall = wall_before + time.perf_counter() - t_start
        finished = opt.evaluations >= budget
        # on Ctrl-C the best point may come from a cycle the checkpoint does not hold yet: keep it all the same
        best_x, best_f = ((live["x"], live["f"]) if interrupted and live["x"] is not None and live["f"] < opt.best_f
                          else (opt.best_x, opt.best_f))
        result = None
        if best_x is not None:
            result = TuningResult(
                loop=loop_name, controller=controller, optimizer=optimizer, seed=seed, budget=budget,
                gains=space.gains(best_x), best_cost=float(best_f), default_cost=float(default_terms["cost"]),
                best_point=np.asarray(best_x), values=space.values(best_x), history=history,
                evaluations=int(opt.evaluations), cycles=int(opt.cycle), wall_time=float(wall), finished=finished,
                interrupted=interrupted, problem=problem, cost=cost)
            if out is not None:
                result.paths = _write_outputs(Path(out), result, default_terms, cfg, plots)
    return result


def _write_outputs(out: Path, result: TuningResult, default_terms: dict, cfg: TuningConfig,
                   plots: bool = True) -> list[Path]:
    problem = result.problem
    space = problem.space
    best_terms = problem.evaluate_gains(result.gains)
    what = ("(Eq. 41)" if result.cost == "step" else
            f"(mission, {len(problem.indices)} trials under {problem.base.conditions.name}, seed "
            f"{problem.settings.trial_seed})")
    header = (f"# written by uar tune: loop {result.loop}, {result.controller}, {result.optimizer}, seed "
              f"{result.seed}, {result.evaluations} evaluations\n# cost {what} {result.best_cost:.6g} "
              f"(default gains: {result.default_cost:.6g}); channels {', '.join(space.channels)} tuned, "
              f"the others at their defaults\n")
    gains_path = out / "gains.toml"
    write_atomic(gains_path, header + result.gains.to_toml())
    n_eval = result.evaluations
    info = {
        "loop": result.loop, "controller": result.controller, "optimizer": result.optimizer, "seed": result.seed,
        "budget": result.budget, "evaluations": n_eval, "cycles": result.cycles, "finished": result.finished,
        "interrupted": result.interrupted, "wall_time_s": result.wall_time,
        "evaluations_per_s": n_eval / result.wall_time if result.wall_time > 0 else None,
        "config_source": cfg.source, "root": problem.robot.root, "tuned_channels": list(space.channels),
        "parameters": space.names, "bounds": space.bounds(),
        "default": {"cost": result.default_cost, "gains": {c: vars(problem.defaults.channels[c])
                                                          for c in space.channels}, "terms": default_terms},
        "best": {"cost": result.best_cost, "gains": result.values, "point": [float(x) for x in result.best_point],
                 "terms": best_terms},
        "improvement": result.default_cost / result.best_cost if result.best_cost > 0 else None,
        "history": {"cycle": result.history["cycle"], "evaluations": result.history["evaluations"],
                    "best_cost": result.history["best_cost"],
                    "best_parameters": result.best_values_per_cycle()},
        "cost": result.cost,
        "scenario": problem.describe() if result.cost == "mission" else {
            "duration_s": problem.lc.duration, "position_hold": problem.lc.position_hold,
            "weights": dict(zip(("c1", "c2", "c3", "c4"), problem.lc.weights)),
            "steps": [vars(s) for s in problem.lc.steps], "band": cfg.band, "dt_s": problem.dt},
        "config": cfg.text,
    }
    json_path = out / "tuning.json"
    write_atomic(json_path, json.dumps(info, indent=2, allow_nan=False, default=float))
    return [gains_path, json_path] + (tuning_figures(result, out) if plots else [])

def _with_mission(cfg: TuningConfig, mission, conditions, trials, trial_seed) -> TuningConfig:
    """``cfg`` with its ``[mission]`` settings overridden by the arguments given (``None``: the config's)."""
    changes = {}
    if mission is not None:
        if not Path(mission).is_file():
            raise TuningError(f"mission = {str(mission)!r}: no such file: expected a mission TOML "
                              "(see uar mission --print-config)")
        changes["file"] = str(Path(mission).resolve())
    if conditions is not None:
        changes["conditions"] = str(Path(conditions).resolve()) if str(conditions).endswith(".toml") else conditions
    if trials is not None:
        changes["trials"] = int(trials)
    if trial_seed is not None:
        changes["trial_seed"] = int(trial_seed)
    return dataclasses.replace(cfg, mission=dataclasses.replace(cfg.mission, **changes))


# ------------------------------------------------------------------------------------------------------------------
# benchmark


def tuning_benchmark(evaluations: int = 800, full: bool = False, loop_name: str = "attitude",
                     controller: str = "ladrc", food_sources: int = 40, cycles: int = 100, seed: int = 0,
                     robot=None, verbose: bool = True) -> dict:
    """Closed-loop evaluations per second on this machine, and the time of a full ABC run.

    Measures (a) the cost evaluation alone: ``evaluations`` random gain sets
    from the box, in colony-sized batches (``2 x food_sources``), on the
    loop's default scenario (the attitude loop's is 5 s at 1 kHz); (b) ABC
    itself (colony of ``food_sources`` sources) for ``evaluations``
    evaluations, extrapolated to ``cycles`` cycles (``~2 x food_sources x
    cycles`` evaluations: 8,000 by default); with ``full=True`` it also runs
    those cycles once and reports the real time.

    Returns a dict of the numbers (also printed when ``verbose``).
    """
    problem = tuning_problem(loop_name, controller, None, robot)
    problem.evaluate(np.full((2, problem.space.dim), 0.5))       # warm: library loaded, buffers allocated
    rng = np.random.default_rng(seed)
    U = rng.uniform(size=(evaluations, problem.space.dim))
    batch = 2 * food_sources
    t0 = time.perf_counter()
    for a in range(0, evaluations, batch):
        problem.evaluate(U[a:a + batch])
    t_eval = time.perf_counter() - t0
    steps = problem.n
    cfg = dataclasses.replace(load_config(None), food_sources=int(food_sources))
    t0 = time.perf_counter()
    run_tuning(loop_name, controller, evaluations, seed, None, optimizer="abc", config=cfg, progress=False,
               robot=robot)
    t_abc = time.perf_counter() - t0
    target = 2 * food_sources * cycles
    out = {"loop": loop_name, "controller": controller, "scenario_s": problem.lc.duration,
           "plant_steps_per_rollout": steps, "workers": problem.loop.engine.workers,
           "evaluations": evaluations, "cost_evaluations_per_s": evaluations / t_eval,
           "us_per_plant_step": t_eval / evaluations / steps * 1e6 * problem.loop.engine.workers,
           "abc_evaluations_per_s": evaluations / t_abc, "projected_evaluations": target,
           "projected_s": target / (evaluations / t_abc)}
    if full:
        t0 = time.perf_counter()
        res = run_tuning(loop_name, controller, target, seed, None, optimizer="abc", config=cfg, progress=False,
                         robot=robot)
        out["full_s"] = time.perf_counter() - t0
        out["full_evaluations"] = res.evaluations
        out["full_cycles"] = res.cycles
        out["full_best_cost"] = res.best_cost
        out["full_default_cost"] = res.default_cost
    if verbose:
        print(f"{loop_name} loop ({controller}), {out['scenario_s']:g} s scenario at 1 kHz, "
              f"{out['workers']} workers")
        print(f"  cost evaluations:   {out['cost_evaluations_per_s']:8.1f} /s  "
              f"({out['us_per_plant_step']:.2f} us per plant step per core)")
        print(f"  ABC (colony {food_sources}):   {out['abc_evaluations_per_s']:8.1f} evaluations/s over "
              f"{evaluations}")
        print(f"  projected {cycles} cycles ({target} evaluations): {out['projected_s']:.1f} s")
        if full:
            print(f"  measured  {out['full_cycles']} cycles ({out['full_evaluations']} evaluations): "
                  f"{out['full_s']:.1f} s; cost {out['full_default_cost']:.4g} -> {out['full_best_cost']:.4g}")
    return out
