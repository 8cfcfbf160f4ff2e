"""Tuning: the config (``config``), the IITAE cost of Eq. 41 and its search space (``cost``), the artificial
bee colony (``colony``), and tuning runs with the CMA-ES peer, checkpoints and figures (``run``).

May import: ``uar_pin.export`` and everything below it.
"""

from ..core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "run_tuning": ".run", "tuning_problem": ".cost", "ArtificialBeeColony": ".colony", "TuningError": ".config",
})
