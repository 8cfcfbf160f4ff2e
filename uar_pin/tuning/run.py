"""``uar tune``: ABC (or CMA-ES) tuning of one loop of the cascade on the IITAE cost (Section 4.2, Eq. 41).

One job, :func:`run_tuning`::

    result = run_tuning("attitude", controller="ladrc", budget=8000, seed=0, out="runs/att")

* the cost, its scenario and the search box come from a tuning config
  (:data:`uar_pin.tuning.config.DEFAULT_CONFIG`, printed by :func:`print_config`):
  steps on the loop's channels, Eq. 41 summed over them, a finite penalty for
  a diverged or unsettled rollout (:mod:`uar_pin.cost`);
* the optimizer is Karaboga's ABC (:mod:`uar_pin.abc`) or, as its peer at the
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

import base64
import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .colony import ArtificialBeeColony
from ..control.gains import LOOPS, CascadeGains
from .config import DEFAULT_CONFIG, TuningConfig, TuningError, load_config, print_config
from .cost import TuningProblem, tuning_problem

__all__ = ["run_tuning", "TuningResult", "TuningError", "tuning_benchmark", "print_config", "DEFAULT_CONFIG",
           "CmaesOptimizer", "OPTIMIZERS"]

OPTIMIZERS = ("abc", "cmaes")
CHECKPOINT_FORMAT = "uar-pin tuning checkpoint 1"


# ------------------------------------------------------------------------------------------------------------------
# exact JSON for numpy state


def _encode(obj):
    """JSON-ready copy of ``obj``; numpy arrays and scalars as base64 of their bytes (exact, NaN payloads too)."""
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        return {"__ndarray__": base64.b64encode(a.tobytes()).decode(), "dtype": a.dtype.str, "shape": list(a.shape)}
    if isinstance(obj, np.generic):
        return {"__npscalar__": base64.b64encode(np.asarray(obj).tobytes()).decode(), "dtype": obj.dtype.str}
    if isinstance(obj, float) and not math.isfinite(obj):
        return {"__float__": repr(obj)}
    if isinstance(obj, dict):
        return {str(k): _encode(v) for k, v in obj.items()}
    if isinstance(obj, tuple):
        return {"__tuple__": [_encode(v) for v in obj]}
    if isinstance(obj, list):
        return [_encode(v) for v in obj]
    return obj


def _decode(obj):
    if isinstance(obj, dict):
        if "__ndarray__" in obj:
            raw = base64.b64decode(obj["__ndarray__"])
            return np.frombuffer(raw, dtype=np.dtype(obj["dtype"])).reshape(obj["shape"]).copy()
        if "__npscalar__" in obj:
            return np.frombuffer(base64.b64decode(obj["__npscalar__"]), dtype=np.dtype(obj["dtype"]))[0]
        if "__float__" in obj:
            return float(obj["__float__"])
        if "__tuple__" in obj:
            return tuple(_decode(v) for v in obj["__tuple__"])
        return {k: _decode(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_decode(v) for v in obj]
    return obj


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


# ------------------------------------------------------------------------------------------------------------------
# optimizers with one interface: initialize(evaluate), step(evaluate, budget), best_x / best_f, state_dict()


class AbcOptimizer(ArtificialBeeColony):
    """:class:`uar_pin.abc.ArtificialBeeColony` under the tuner's optimizer interface."""

    name = "abc"

    @classmethod
    def create(cls, dim: int, x0: np.ndarray, seed: int, config: TuningConfig) -> "AbcOptimizer":
        return cls(dim, config.food_sources, config.limit, seed, x0 if config.start_from_defaults else None)


class CmaesOptimizer:
    """CMA-ES (``cmaes.CMA``) on the unit cube, one generation per cycle, IPOP restarts when it stops.

    The mean starts at ``x0`` (the default gains), evaluated once first;
    ``sigma`` is a fraction of the cube; population 0 = the package's default.
    A last generation cut by the budget is evaluated but not told.
    """

    name = "cmaes"
    MAX_POPULATION_GROWTH = 16    # IPOP doubles the population at each restart, up to this factor

    def __init__(self, dim: int, x0: np.ndarray, seed: int, sigma: float = 0.25, population: int = 0):
        import cmaes  # noqa: F401  (fail early, with the import error, when the package is missing)

        self.dim = int(dim)
        self.x0 = np.clip(np.asarray(x0, dtype=float), 0.0, 1.0)
        self.seed = int(seed)
        self.sigma0 = float(sigma)
        self.base_population = int(population) or 4 + int(math.floor(3 * math.log(dim)))
        self.restarts = 0
        self.cycle = 0
        self.evaluations = 0
        self.best_x: np.ndarray | None = None
        self.best_f = math.inf
        self.cma = None
        self.initialized = False

    @classmethod
    def create(cls, dim: int, x0: np.ndarray, seed: int, config: TuningConfig) -> "CmaesOptimizer":
        return cls(dim, x0, seed, config.cmaes_sigma, config.cmaes_population)

    def _new_cma(self, mean: np.ndarray):
        from cmaes import CMA

        pop = self.base_population * min(2 ** self.restarts, self.MAX_POPULATION_GROWTH)
        bounds = np.column_stack([np.zeros(self.dim), np.ones(self.dim)])
        return CMA(mean=np.clip(mean, 0.0, 1.0), sigma=self.sigma0, bounds=bounds, seed=self.seed,
                   population_size=pop)

    def _remember(self, X: np.ndarray, f: np.ndarray):
        i = int(np.argmin(f))
        if f[i] < self.best_f:
            self.best_f, self.best_x = float(f[i]), X[i].copy()

    def initialize(self, evaluate) -> int:
        f = np.asarray(evaluate(self.x0[None]), dtype=float)
        self.evaluations += 1
        self._remember(self.x0[None], f)
        self.cma = self._new_cma(self.x0)
        self.initialized = True
        return 1

    @staticmethod
    def _restore(state: dict):
        from cmaes import CMA

        cma = CMA.__new__(CMA)
        cma.__setstate__(_decode(state))   # its generator is reseeded before every generation
        return cma

    def step(self, evaluate, budget: int) -> int:
        # The package's pickled state is not exact (it stores the covariance as its upper triangle): pass the
        # distribution through it at every generation, so that a run resumed from a checkpoint and one that never
        # stopped compute with the very same numbers.
        self.cma = self._restore(_encode(self.cma.__getstate__()))
        if self.cma.should_stop():
            self.restarts += 1
            self.cma = self._new_cma(self.best_x)
        ss = np.random.SeedSequence([self.seed, self.restarts, self.cma.generation])
        self.cma.reseed_rng(int(ss.generate_state(1)[0]))
        m = min(self.cma.population_size, budget)
        X = np.array([self.cma.ask() for _ in range(m)])
        f = np.asarray(evaluate(X), dtype=float)
        self.evaluations += m
        self._remember(X, f)
        if m == self.cma.population_size:
            self.cma.tell([(x, float(c)) for x, c in zip(X, f)])
        self.cycle += 1
        return m

    def state_dict(self) -> dict:
        return {"dim": self.dim, "x0": self.x0.tolist(), "seed": self.seed, "sigma0": self.sigma0,
                "base_population": self.base_population, "restarts": self.restarts, "cycle": self.cycle,
                "evaluations": self.evaluations, "best_x": None if self.best_x is None else self.best_x.tolist(),
                "best_f": self.best_f if math.isfinite(self.best_f) else None, "initialized": self.initialized,
                "cma": None if self.cma is None else _encode(self.cma.__getstate__())}

    @classmethod
    def from_state(cls, state: dict) -> "CmaesOptimizer":
        self = cls(state["dim"], state["x0"], state["seed"], state["sigma0"], state["base_population"])
        self.restarts, self.cycle, self.evaluations = state["restarts"], state["cycle"], state["evaluations"]
        self.best_x = None if state["best_x"] is None else np.asarray(state["best_x"], dtype=float)
        self.best_f = math.inf if state["best_f"] is None else float(state["best_f"])
        self.initialized = state["initialized"]
        if state["cma"] is not None:
            self.cma = cls._restore(state["cma"])
        return self


_OPTIMIZER_CLASSES = {"abc": AbcOptimizer, "cmaes": CmaesOptimizer}


# ------------------------------------------------------------------------------------------------------------------
# the job


@dataclass
class TuningResult:
    """What :func:`run_tuning` found (also written to ``tuning.json``)."""

    loop: str
    controller: str
    optimizer: str
    seed: int
    budget: int
    gains: CascadeGains
    best_cost: float
    default_cost: float
    best_point: np.ndarray
    values: dict
    history: dict          # per cycle: "cycle", "evaluations", "best_cost", "best_point"
    evaluations: int
    cycles: int
    wall_time: float
    finished: bool
    interrupted: bool = False
    paths: list = field(default_factory=list)
    problem: TuningProblem | None = field(default=None, repr=False)

    def best_values_per_cycle(self) -> dict:
        """Best gains after every cycle, in their units: ``{"roll.wc": [...], ...}`` (parameter evolution)."""
        out = {}
        for u in self.history["best_point"]:
            for c, vals in self.problem.space.values(np.asarray(u)).items():
                for k, v in vals.items():
                    out.setdefault(f"{c}.{k}", []).append(v)
        return out


def _checkpoint_path(out) -> Path | None:
    return None if out is None else Path(out) / "checkpoint.json"


def _validate_request(loop_name, controller, budget, seed, optimizer):
    if loop_name not in LOOPS:
        raise TuningError(f"loop = {loop_name!r}: expected one of {list(LOOPS)}")
    if controller not in ("ladrc", "pid"):
        raise TuningError(f"controller = {controller!r}: expected 'ladrc' or 'pid'")
    if optimizer not in OPTIMIZERS:
        raise TuningError(f"optimizer = {optimizer!r}: expected one of {list(OPTIMIZERS)}")
    if isinstance(budget, bool) or not isinstance(budget, (int, np.integer)) or budget < 1:
        raise TuningError(f"budget = {budget!r}: expected a number of evaluations >= 1")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise TuningError(f"seed = {seed!r}: expected an integer >= 0")


def run_tuning(loop_name: str, controller: str = "ladrc", budget: int = 8000, seed: int = 0, out=None,
               resume: bool = False, optimizer: str = "abc", config=None, progress: bool = True,
               max_cycles: int | None = None, callback=None, robot=None, plots: bool = True) -> TuningResult:
    """Tune ``loop_name``'s channels of the ``controller`` cascade with ``budget`` closed-loop evaluations.

    Parameters
    ----------
    loop_name : {"attitude", "position", "arm"}
    controller : {"ladrc", "pid"}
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
        Tuning config (``None``: :data:`DEFAULT_CONFIG`).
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

    Returns
    -------
    TuningResult
    """
    _validate_request(loop_name, controller, budget, seed, optimizer)
    budget, seed = int(budget), int(seed)
    cfg = config if isinstance(config, TuningConfig) else load_config(config)
    if optimizer == "abc" and budget < cfg.food_sources:
        raise TuningError(f"budget = {budget}: expected >= abc.food_sources = {cfg.food_sources} (the first "
                          f"colony alone costs that many evaluations)")
    problem = tuning_problem(loop_name, controller, cfg, robot)
    space = problem.space
    ckpt = _checkpoint_path(out)
    if out is not None:
        Path(out).mkdir(parents=True, exist_ok=True)

    default_terms = problem.evaluate_gains(problem.defaults)
    history = {"cycle": [], "evaluations": [], "best_cost": [], "best_point": []}
    wall_before = 0.0
    if resume:
        if ckpt is None or not ckpt.is_file():
            raise TuningError(f"{ckpt}: no checkpoint to resume from (run without resume first)")
        state = json.loads(ckpt.read_text())
        expect = {"format": CHECKPOINT_FORMAT, "loop": loop_name, "controller": controller, "optimizer": optimizer,
                  "seed": seed, "config": cfg.text}
        for key, want in expect.items():
            if state.get(key) != want:
                shown = "(another config)" if key == "config" else repr(state.get(key))
                raise TuningError(f"{ckpt}: {key} = {shown}: expected {want!r} to resume this run"
                                  if key != "config" else f"{ckpt}: made with another tuning config than "
                                                          f"{cfg.source}: expected the same config to resume")
        opt = _OPTIMIZER_CLASSES[optimizer].from_state(state["optimizer_state"])
        history = state["history"]
        wall_before = float(state["wall_time"])
    else:
        opt = _OPTIMIZER_CLASSES[optimizer].create(space.dim, space.default_point, seed, cfg)

    live = {"x": opt.best_x, "f": opt.best_f}
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=budget, initial=min(opt.evaluations, budget), unit="eval",
                   desc=f"{optimizer} {loop_name} ({controller})", dynamic_ncols=True)

    def evaluate(U):
        f = problem.evaluate(U)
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
        state = {"format": CHECKPOINT_FORMAT, "loop": loop_name, "controller": controller, "optimizer": optimizer,
                 "seed": seed, "budget": budget, "config": cfg.text, "config_source": cfg.source,
                 "wall_time": wall_before + time.perf_counter() - t_start, "history": history,
                 "optimizer_state": opt.state_dict()}
        _write_atomic(ckpt, json.dumps(state))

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
    except BaseException:      # Ctrl-C (KeyboardInterrupt) or any failure: keep what was found, then go on
        interrupted = True
        raise
    finally:
        if bar is not None:
            bar.close()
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
                interrupted=interrupted, problem=problem)
            if out is not None:
                result.paths = _write_outputs(Path(out), result, default_terms, cfg, plots)
    return result


def _write_outputs(out: Path, result: TuningResult, default_terms: dict, cfg: TuningConfig,
                   plots: bool = True) -> list[Path]:
    problem = result.problem
    space = problem.space
    best_terms = problem.evaluate_gains(result.gains)
    header = (f"# written by uar tune: loop {result.loop}, {result.controller}, {result.optimizer}, seed "
              f"{result.seed}, {result.evaluations} evaluations\n# cost (Eq. 41) {result.best_cost:.6g} "
              f"(default gains: {result.default_cost:.6g}); channels {', '.join(space.channels)} tuned, "
              f"the others at their defaults\n")
    gains_path = out / "gains.toml"
    _write_atomic(gains_path, header + result.gains.to_toml())
    n_eval = result.evaluations
    info = {
        "loop": result.loop, "controller": result.controller, "optimizer": result.optimizer, "seed": result.seed,
        "budget": result.budget, "evaluations": n_eval, "cycles": result.cycles, "finished": result.finished,
        "interrupted": result.interrupted, "wall_time_s": result.wall_time,
        "evaluations_per_s": n_eval / result.wall_time if result.wall_time > 0 else None,
        "config_source": cfg.source, "tuned_channels": list(space.channels), "parameters": space.names,
        "bounds": space.bounds(),
        "default": {"cost": result.default_cost, "gains": {c: vars(problem.defaults.channels[c])
                                                          for c in space.channels}, "terms": default_terms},
        "best": {"cost": result.best_cost, "gains": result.values, "point": [float(x) for x in result.best_point],
                 "terms": best_terms},
        "improvement": result.default_cost / result.best_cost if result.best_cost > 0 else None,
        "history": {"cycle": result.history["cycle"], "evaluations": result.history["evaluations"],
                    "best_cost": result.history["best_cost"],
                    "best_parameters": result.best_values_per_cycle()},
        "scenario": {"duration_s": problem.lc.duration, "position_hold": problem.lc.position_hold,
                     "weights": dict(zip(("c1", "c2", "c3", "c4"), problem.lc.weights)),
                     "steps": [vars(s) for s in problem.lc.steps], "band": cfg.band,
                     "dt_s": problem.dt},
        "config": cfg.text,
    }
    json_path = out / "tuning.json"
    _write_atomic(json_path, json.dumps(info, indent=2, allow_nan=False, default=float))
    return [gains_path, json_path] + (tuning_figures(result, out) if plots else [])


# ------------------------------------------------------------------------------------------------------------------
# figures


def tuning_figures(result: TuningResult, out) -> list[Path]:
    """``convergence.png`` (Fig. 5), ``parameters.png`` (Fig. 6), ``responses.png`` (Fig. 4) into ``out``."""
    from matplotlib.figure import Figure

    out = Path(out)
    problem, space = result.problem, result.problem.space
    paths = []
    h = result.history
    title = f"{result.loop} loop, {result.controller}, {result.optimizer}, seed {result.seed}"

    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    ax.step(h["evaluations"], h["best_cost"], where="post", lw=1.5, label=f"{result.optimizer} best")
    ax.axhline(result.default_cost, color="k", ls="--", lw=1, label="default gains")
    ax.set_xlabel("closed-loop evaluations")
    ax.set_ylabel("best cost F (Eq. 41)")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    ax.set_title(f"Convergence: {title}", fontsize=10)
    fig.tight_layout()
    paths.append(out / "convergence.png")
    fig.savefig(paths[-1], dpi=110)

    per = result.best_values_per_cycle()
    keys = ("wo", "wc", "b0") if result.controller == "ladrc" else ("kp", "ki", "kd")
    units = {"wo": "rad/s", "wc": "rad/s", "b0": "", "kp": "", "ki": "", "kd": ""}
    fig = Figure(figsize=(10, 2.4 * len(space.channels)))
    axes = fig.subplots(len(space.channels), len(keys), squeeze=False, sharex=True)
    for r, c in enumerate(space.channels):
        for k, key in enumerate(keys):
            a = axes[r, k]
            a.plot(h["cycle"], per[f"{c}.{key}"], lw=1.3)
            a.axhline(getattr(problem.defaults.channels[c], key), color="k", ls="--", lw=0.8)
            a.set_ylabel(f"{c} {key} {units[key]}".strip(), fontsize=9)
            a.grid(alpha=0.3)
    for a in axes[-1]:
        a.set_xlabel("cycle")
    fig.suptitle(f"Best gains per cycle (dashed: default): {title}", fontsize=10)
    fig.tight_layout()
    paths.append(out / "parameters.png")
    fig.savefig(paths[-1], dpi=110)

    paths.append(step_response_figure(problem, {"default": problem.defaults, "tuned": result.gains},
                                      out / "responses.png", title))
    return paths


def step_response_figure(problem: TuningProblem, gain_sets: dict, path, title: str = "", fig=None):
    """The loop's step responses (Fig. 4) for each of ``gain_sets`` (``{label: CascadeGains}``)."""
    from matplotlib.figure import Figure

    from ..scenario.metrics import tracked_reference

    chans = LOOPS[problem.loop_name]
    deg = problem.loop_name != "position"
    scale = 180.0 / math.pi if deg else 1.0
    own = fig is None
    fig = fig or Figure(figsize=(8, 2.2 * len(chans)))
    axes = fig.subplots(len(chans), 1, sharex=True, squeeze=False)[:, 0]
    for k, (label, g) in enumerate(gain_sets.items()):
        res = problem.simulate(g)
        ref = tracked_reference(res)
        for a, c in zip(axes, chans):
            i = ("x", "y", "z", "yaw", "pitch", "roll", "eps1", "eps2").index(c)
            if k == 0:
                a.plot(res.t, ref[:, i] * scale, "k--", lw=1, label="reference")
            a.plot(res.t, res.q[:, i] * scale, lw=1.3, label=label)
    for a, c in zip(axes, chans):
        a.set_ylabel(f"{c} [{'deg' if deg else 'm'}]")
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="best")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"Step responses: {title}", fontsize=10)
    fig.tight_layout()
    if own and path is not None:
        fig.savefig(path, dpi=110)
    return Path(path) if path is not None else fig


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
