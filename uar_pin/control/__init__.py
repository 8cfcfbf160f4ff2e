"""The controllers: the discrete LESO (``leso``, Eqs. 25-31), gains and their defaults (``gains``),
the multi-rate cascade of Fig. 3 with LADRC or PID channels, or the geometric SE(3) hub law
(``geometric``), in ``cascade``, and its loop-update
rule (``schedule``), the saturating rotor
allocation (``allocation``, Eq. 20 inverted) and the sampled-loop stability analysis
(``stability``, Section 4.1).

May import: ``uar_pin.dynamics``, ``uar_pin.robot``, ``uar_pin.core``.
"""

from ..core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "CHANNELS": ".gains", "CascadeGains": ".gains", "GainsError": ".gains", "LadrcGains": ".gains",
    "PidGains": ".gains", "default_gains": ".gains", "load_gains": ".gains",
    "Cascade": ".cascade", "CascadeOptions": ".cascade", "Allocator": ".allocation", "allocator": ".allocation",
    "LoopSchedule": ".schedule",
})
