"""The equations, symbolic: spatial algebra (``spatial``), the CasADi twin of Pinocchio's algorithms
(``twin``: RNEA, CRBA, ABA, Coriolis, frames), the paper's kinematics (``kinematics``, Eqs. 2-9) and
its Euler-Lagrange derivation (``lagrange``, Eqs. 10-19), and the free-flyer root's configuration
integration and Euler view (``integrate``: the twins of ``pin.integrate`` / ``pin.difference``, ZYX angles of
the quaternion).

May import: ``uar_pin.robot``, ``uar_pin.core``, CasADi, Pinocchio, NumPy.
"""

from ..core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "dynamics_functions": ".twin", "frame_functions": ".twin", "lagrange_functions": ".lagrange",
})
