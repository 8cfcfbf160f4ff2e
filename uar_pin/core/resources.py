"""Memory a run will need, checked against a limit before anything is allocated.

A rollout keeps every state of every step; a scenario of absurd length (or a
batch of them) would otherwise try to allocate terabytes and die. The limit is
:data:`DEFAULT_FRACTION` of the machine's physical memory, or what the
environment variable ``UAR_PIN_MEMORY_LIMIT`` says: a number of bytes
(``8e9``), with a unit (``8GB``, ``512MiB``), or a fraction of the memory
(``0.25``).
"""

from __future__ import annotations

import os
import re

from .errors import UarError

__all__ = ["ResourceError", "memory_limit", "check_memory", "DEFAULT_FRACTION"]

DEFAULT_FRACTION = 0.5       # of the machine's physical memory
_UNITS = {"": 1, "b": 1, "kb": 1e3, "mb": 1e6, "gb": 1e9, "tb": 1e12, "kib": 2 ** 10, "mib": 2 ** 20,
          "gib": 2 ** 30, "tib": 2 ** 40}


class ResourceError(UarError):
    """A run that would need more than the memory limit; the message gives the estimate and the limit."""


def _physical_memory() -> float:
    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 8e9


def memory_limit() -> float:
    """The limit in bytes (module docstring)."""
    raw = os.environ.get("UAR_PIN_MEMORY_LIMIT", "").strip()
    if not raw:
        return DEFAULT_FRACTION * _physical_memory()
    m = re.fullmatch(r"([0-9.eE+-]+)\s*([A-Za-z]*)", raw)
    try:
        value = float(m.group(1)) if m else float("nan")
    except ValueError:
        value = float("nan")
    unit = m.group(2).lower() if m else ""
    if not (value > 0) or unit not in _UNITS or value != value:
        raise ResourceError(f"UAR_PIN_MEMORY_LIMIT = {raw!r}: expected bytes (8e9, 8GB, 512MiB) or a fraction of "
                            "the memory (0.25)")
    if not unit and value <= 1.0:
        return value * _physical_memory()
    return value * _UNITS[unit]


def _human(n: float) -> str:
    for unit, size in (("TiB", 2 ** 40), ("GiB", 2 ** 30), ("MiB", 2 ** 20), ("kiB", 2 ** 10)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{n:.0f} B"


def check_memory(nbytes: float, what: str) -> None:
    """Raise a one-line :class:`ResourceError` when ``what`` would need more than :func:`memory_limit`."""
    limit = memory_limit()
    if nbytes > limit:
        raise ResourceError(f"{what} would need about {_human(nbytes)} of memory: expected at most {_human(limit)} "
                            "(half the machine's; set UAR_PIN_MEMORY_LIMIT to change it)")
