"""Karaboga's artificial bee colony (ABC) on the unit cube, one batch of cost evaluations per phase.

The algorithm (Karaboga 2005; Karaboga & Basturk 2007), for ``SN`` food
sources ``x_i`` in ``[0, 1]^D`` with costs ``f_i`` and trial counters:

* **initialisation**: ``x_i`` uniform in the cube (optionally ``x_0`` given:
  the default gains), all evaluated;
* **employed bees**: each source ``i`` tries a neighbour that differs in one
  random dimension ``j``, ``v_ij = x_ij + phi (x_ij - x_kj)`` with
  ``phi ~ U[-1, 1]`` and a random partner ``k != i``, clipped to the cube;
  greedy selection: the better of ``x_i`` and ``v_i`` stays, a failure adds
  one trial;
* **onlooker bees**: ``SN`` onlookers pick sources with probability
  proportional to the fitness ``1 / (1 + f_i)`` (roulette wheel) and try a
  neighbour of the source they picked, with the same greedy rule;
* **scout**: the source with the most trials, if above ``limit``, is
  abandoned for a uniform random one (one scout per cycle, as in Karaboga's
  reference code);
* the best source ever seen is memorised.

**Batches.** Every phase generates all its candidates first and evaluates them
as *one* batch -- ``evaluate(V)`` with ``V`` of shape ``(m, D)`` -- so the cost
can run them as one call of compiled rollouts on all cores. Neighbours are
therefore built from the colony as it was at the start of the phase (a
synchronous ABC: in the sequential original, bee ``i`` may already see the
move bee ``i - 1`` made in the same phase). Greedy selection is then applied
candidate by candidate in bee order, so several onlookers on one source
behave as in the original: each is compared with the source as the previous
ones left it, and each failure counts a trial.

**Randomness.** One ``numpy.random.Generator`` (PCG64, seeded), drawn in a
fixed order; its state is part of :meth:`ArtificialBeeColony.state_dict`, so a
run restored from a checkpoint continues bit for bit.

**Why not a library.** PyPI's ABC implementations were looked at before
writing this one (downloaded and read, not installed):

* ``beecolpy`` 2.3.2 calls the cost on one point at a time and draws from the
  process-global ``random`` module (``random.seed``): no batch evaluation, no
  state to checkpoint, and any other user of ``random`` changes its stream;
* ``mealpy`` 3.0.3 (``mealpy.swarm_based.ABC.OriginalABC``) evaluates agent
  by agent (``is_parallelizable = False``), moves *every* dimension instead of
  one, has no resume, and pins ``numpy <= 1.26`` (this project runs numpy 2)
  with pandas, scipy and opfunu as dependencies.

The algorithm is some 100 lines; owning it gives batched phases, a
checkpointable state and a documented random stream.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ["ArtificialBeeColony"]

Evaluate = Callable[[np.ndarray], np.ndarray]


class ArtificialBeeColony:
    """ABC minimiser on ``[0, 1]^dim`` (module docstring).

    Parameters
    ----------
    dim : int
    food_sources : int
        ``SN`` (>= 2); a full cycle costs ``2 SN`` evaluations (+1 when a scout flies).
    limit : int
        Failed trials after which a source is abandoned.
    seed : int
        Seed of the one generator every random draw comes from.
    x0 : array (dim,), optional
        Position of food source 0 at initialisation (e.g. the default gains).
    """

    def __init__(self, dim: int, food_sources: int = 40, limit: int = 40, seed: int = 0, x0=None):
        if food_sources < 2:
            raise ValueError(f"food_sources = {food_sources}: expected >= 2 (a neighbour needs a partner)")
        self.dim = int(dim)
        self.sn = int(food_sources)
        self.limit = int(limit)
        self.rng = np.random.default_rng(seed)
        self.x0 = None if x0 is None else np.clip(np.asarray(x0, dtype=float), 0.0, 1.0)
        self.X: np.ndarray | None = None       # (SN, dim) food sources
        self.f: np.ndarray | None = None       # (SN,) their costs
        self.trials: np.ndarray | None = None  # (SN,) failures since the last improvement
        self.best_x: np.ndarray | None = None
        self.best_f = np.inf
        self.cycle = 0                         # completed cycles (0: only initialised)
        self.evaluations = 0
        self.scouts = 0

    @property
    def initialized(self) -> bool:
        return self.X is not None

    def _eval(self, evaluate: Evaluate, V: np.ndarray) -> np.ndarray:
        f = np.asarray(evaluate(V), dtype=float).reshape(len(V))
        self.evaluations += len(V)
        return f

    def _memorize(self):
        i = int(np.argmin(self.f))
        if self.f[i] < self.best_f:
            self.best_f, self.best_x = float(self.f[i]), self.X[i].copy()

    def initialize(self, evaluate: Evaluate) -> int:
        """Scatter and evaluate the colony (``SN`` evaluations); return the evaluations used."""
        X = self.rng.uniform(0.0, 1.0, (self.sn, self.dim))
        if self.x0 is not None:
            X[0] = self.x0
        self.X = X
        self.f = self._eval(evaluate, X)
        self.trials = np.zeros(self.sn, dtype=np.int64)
        self._memorize()
        return self.sn

    def _neighbours(self, sources: np.ndarray) -> np.ndarray:
        """One-dimension moves ``v_ij = x_ij + phi (x_ij - x_kj)`` of the given sources, partners ``k != i``."""
        m = len(sources)
        k = self.rng.integers(0, self.sn - 1, m)
        k = k + (k >= sources)                               # uniform over the other SN - 1 sources
        j = self.rng.integers(0, self.dim, m)
        phi = self.rng.uniform(-1.0, 1.0, m)
        V = self.X[sources].copy()
        rows = np.arange(m)
        V[rows, j] = np.clip(V[rows, j] + phi * (V[rows, j] - self.X[k, j]), 0.0, 1.0)
        return V

    def _greedy(self, sources: np.ndarray, V: np.ndarray, fv: np.ndarray):
        for i, v, c in zip(sources, V, fv):
            if c < self.f[i]:
                self.X[i], self.f[i], self.trials[i] = v, c, 0
            else:
                self.trials[i] += 1

    def step(self, evaluate: Evaluate, budget: int) -> int:
        """One cycle -- employed, onlooker and scout phases -- within ``budget`` evaluations; return those used.

        A phase that does not fit the budget is cut short (its first bees
        only), so a run spends exactly its budget.
        """
        if not self.initialized:
            raise RuntimeError("initialize() the colony first")
        used = 0
        # employed bees
        m = min(self.sn, budget - used)
        if m > 0:
            src = np.arange(m)
            V = self._neighbours(src)
            fv = self._eval(evaluate, V)
            used += m
            self._greedy(src, V, fv)
        # onlooker bees: roulette wheel on the fitness 1 / (1 + f) (costs are >= 0)
        m = min(self.sn, budget - used)
        if m > 0:
            fit = np.where(self.f >= 0, 1.0 / (1.0 + self.f), 1.0 + np.abs(self.f))
            src = self.rng.choice(self.sn, size=m, p=fit / fit.sum())
            V = self._neighbours(src)
            fv = self._eval(evaluate, V)
            used += m
            self._greedy(src, V, fv)
        self._memorize()
        # scout: the most-tried source, if beyond the limit
        i = int(np.argmax(self.trials))
        if self.trials[i] > self.limit and budget - used > 0:
            x = self.rng.uniform(0.0, 1.0, (1, self.dim))
            self.X[i], self.f[i], self.trials[i] = x[0], self._eval(evaluate, x)[0], 0
            used += 1
            self.scouts += 1
            self._memorize()
        self.cycle += 1
        return used

    # -- checkpoint ------------------------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything needed to continue bit for bit (JSON-serialisable: floats round-trip exactly)."""
        arr = (lambda a: None if a is None else a.tolist())
        return {"dim": self.dim, "food_sources": self.sn, "limit": self.limit,
                "rng": self.rng.bit_generator.state, "x0": arr(self.x0), "X": arr(self.X), "f": arr(self.f),
                "trials": arr(self.trials), "best_x": arr(self.best_x),
                "best_f": self.best_f if np.isfinite(self.best_f) else None, "cycle": self.cycle,
                "evaluations": self.evaluations, "scouts": self.scouts}

    @classmethod
    def from_state(cls, state: dict) -> "ArtificialBeeColony":
        self = cls(state["dim"], state["food_sources"], state["limit"], seed=0, x0=state["x0"])
        self.rng.bit_generator.state = state["rng"]
        opt = (lambda a, dt=float: None if a is None else np.asarray(a, dtype=dt))
        self.X, self.f = opt(state["X"]), opt(state["f"])
        self.trials = opt(state["trials"], np.int64)
        self.best_x = opt(state["best_x"])
        self.best_f = np.inf if state["best_f"] is None else float(state["best_f"])
        self.cycle, self.evaluations, self.scouts = state["cycle"], state["evaluations"], state["scouts"]
        return self
