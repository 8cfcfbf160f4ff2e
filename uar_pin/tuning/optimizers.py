"""The tuner's optimizers, one interface on the unit cube of the search space (:class:`~uar_pin.tuning.cost.SearchSpace`).

Every optimizer has ``create(dim, x0, seed, config)``, ``initialize(evaluate)``,
``step(evaluate, budget)`` (one cycle; returns the evaluations it made),
``best_x`` / ``best_f``, ``evaluations``, ``cycle``, ``initialized``, and
``state_dict()`` / ``from_state(state)`` for checkpoints. ``evaluate`` takes
a batch of points (b, D) and returns their costs (b,).

* ``abc``: Karaboga's artificial bee colony (:mod:`uar_pin.tuning.colony`),
  food source 0 at the default gains;
* ``cmaes``: CMA-ES from the ``cmaes`` package, the mean at the default gains
  (evaluated first), IPOP restarts when it stops early. Its ``RandomState`` is
  reseeded before each generation from ``SeedSequence([seed, restart,
  generation])`` (the package's pickled state leaves its generator out, so a
  per-generation seed is what makes a checkpoint complete).
"""

from __future__ import annotations

import math

import numpy as np

from .checkpoint import decode, encode
from .colony import ArtificialBeeColony
from .cost import TuningConfig

__all__ = ["OPTIMIZERS", "OPTIMIZER_CLASSES", "AbcOptimizer", "CmaesOptimizer"]

OPTIMIZERS = ("abc", "cmaes")


class AbcOptimizer(ArtificialBeeColony):
    """:class:`uar_pin.tuning.colony.ArtificialBeeColony` under the tuner's optimizer interface."""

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
        cma.__setstate__(decode(state))   # its generator is reseeded before every generation
        return cma

    def step(self, evaluate, budget: int) -> int:
        # The package's pickled state is not exact (it stores the covariance as its upper triangle): pass the
        # distribution through it at every generation, so that a run resumed from a checkpoint and one that never
        # stopped compute with the very same numbers.
        self.cma = self._restore(encode(self.cma.__getstate__()))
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
                "cma": None if self.cma is None else encode(self.cma.__getstate__())}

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


OPTIMIZER_CLASSES = {"abc": AbcOptimizer, "cmaes": CmaesOptimizer}
