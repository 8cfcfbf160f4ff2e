"""What leaves Python: the generated C kernels (``kernels``: M, C, G, ABA, plant step, rollout),
the embedded C99 controller library (``embedded``) and the MuJoCo model of the robot (``mjcf``).

May import: ``uar_pin.scenario`` and everything below it.
"""

from ..core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "write_kernels": ".kernels", "write_embedded": ".embedded", "mjcf_from_model": ".mjcf",
})
