"""Simulation: the plant as one CasADi definition (``plant``: exact actuation, payload, disturbances,
RK4), the compile cache (``compile``), chunked and batched C rollouts (``rollout``), the cascade and
plant compiled as one closed loop (``closedloop``), that loop extended by running sums updated inside the
compiled rollout (``accumulating``: the tuning cost, the Monte-Carlo summaries), the sensors' latency and rates inside it
(``sensing``), Dryden turbulence series (``turbulence``), and a NumPy + Pinocchio reference plant for the
tests and the benchmark (``reference_plant``).

May import: ``uar_pin.control``, ``uar_pin.dynamics``, ``uar_pin.robot``, ``uar_pin.core``.
"""

from ..core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "Plant": ".plant", "PlantOptions": ".plant", "STATE_INDEX": ".plant", "INPUT_INDEX": ".plant",
    "Simulator": ".rollout", "CompiledRollout": ".rollout", "ClosedLoop": ".closedloop",
    "ClosedLoopResult": ".closedloop", "Sensing": ".sensing", "dryden_series": ".turbulence",
})
