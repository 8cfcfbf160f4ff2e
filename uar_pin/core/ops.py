"""Minimum, maximum and clipping as selects, for expressions that become C.

CasADi writes ``fmin``/``fmax`` as calls to the C library, which GCC may not
inline without ``-ffinite-math-only`` -- a flag this project cannot use, since
its divergence guard tests for NaN. In the allocation and the cascade these
calls were a tenth of a closed-loop step; a comparison and a select
(``a < b ? a : b``) compiles to two instructions. For finite operands the
results are identical; NaN operands are not filtered out (and the guard then
sees them).
"""

from __future__ import annotations

import casadi as ca

__all__ = ["minimum", "maximum", "clip", "vmin", "vmax"]


def minimum(a, b):
    """The smaller of ``a`` and ``b`` (elementwise)."""
    return ca.if_else(a < b, a, b)


def maximum(a, b):
    """The larger of ``a`` and ``b`` (elementwise)."""
    return ca.if_else(a > b, a, b)


def clip(x, lo, hi):
    """``x`` limited to ``[lo, hi]``."""
    return minimum(maximum(x, lo), hi)


def vmin(v):
    """Smallest entry of the column ``v``."""
    out = v[0]
    for k in range(1, v.shape[0]):
        out = minimum(out, v[k])
    return out


def vmax(v):
    """Largest entry of the column ``v``."""
    out = v[0]
    for k in range(1, v.shape[0]):
        out = maximum(out, v[k])
    return out
