"""Foundations every layer may use: the user-error base class, file validation, lazy re-exports,
branch-free min/max for generated C.

May import: the standard library, NumPy, CasADi. Nothing from uar_pin above it.
"""

from .lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "UarError": ".errors",
})
