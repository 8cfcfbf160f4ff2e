"""Re-exports that import their module on first use (PEP 562).

A subpackage's ``__init__`` names its main objects so that users write
``uar_pin.sim.Simulator``; importing them eagerly would make every import of
the package pay for Pinocchio, CasADi and matplotlib -- ``uar --help`` among
them. ``lazy_exports`` returns the ``__getattr__`` and ``__dir__`` of such a
module: the first access to a name imports the module that defines it.
"""

from __future__ import annotations

import importlib
import importlib.util

__all__ = ["lazy_exports"]


def lazy_exports(package: str, exports: dict[str, str]):
    """``(__getattr__, __dir__, __all__)`` for ``package`` re-exporting ``{name: ".module"}``."""

    def __getattr__(name: str):
        if name in exports:
            return getattr(importlib.import_module(exports[name], package), name)
        if not name.startswith("_") and importlib.util.find_spec(f"{package}.{name}") is not None:
            return importlib.import_module(f"{package}.{name}")    # a submodule, as after ``import package.name``
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return sorted(exports)

    return __getattr__, __dir__, sorted(exports)
