"""What ``uar`` runs end to end: the pick-and-place mission (``mission``), Monte-Carlo campaigns
(``montecarlo``), the paired comparison of the controllers per conditions profile (``compare``), the
breaking-point sweeps (``sweep``) and the benchmark against the peers (``bench``).

May import: ``uar_pin.tuning`` and everything below it.
"""

from ..core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "run_mission": ".mission", "run_campaign": ".montecarlo", "run_benchmark": ".bench",
    "run_comparison": ".compare", "run_sweep": ".sweep",
})
