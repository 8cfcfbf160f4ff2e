"""Tuning: the config file (``config``), the IITAE cost of Eq. 41 and its search space (``cost``), the robust
cost -- the mission under flight conditions over sampled trials (``mission_cost``) --, the
artificial bee colony (``colony``), the optimizers' common interface with the CMA-ES peer (``optimizers``),
exact atomic checkpoints (``checkpoint``), tuning runs (``run``, their ``result``) and their figures (``figures``).

May import: ``uar_pin.export`` and everything below it.
"""

from ..core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "run_tuning": ".run", "tuning_problem": ".cost", "ArtificialBeeColony": ".colony", "TuningError": ".config",
})
