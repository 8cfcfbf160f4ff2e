"""Post-processing of CasADi's C for the embedded library: warning-free, and single precision for a float build.

CasADi's code generator writes C that is correct but not yet what a flight controller's build accepts:

1. ``(void)name;`` for the parameters a generated function does not use (CasADi's calling convention passes
   ``iw``, ``w`` and ``mem`` to every function) -- the only warnings ``-Wall -Wextra`` raise on CasADi's C;
2. ``precision="float"`` only: every floating literal gets an ``f`` suffix and every libm call its ``float``
   variant (``cos`` -> ``cosf``, ...), so that the float build does single-precision arithmetic throughout (on a
   Cortex-M4F a double operation is a software routine); a literal below the smallest normal float (the
   allocation's ``1e-300`` guard against a zero division) becomes ``FLT_MIN``. The float build is compiled
   with ``-Wdouble-promotion -Wfloat-conversion -Werror``, which fails on any double arithmetic left over.

:func:`postprocess` does both and states what it did in the file's first lines.
"""

from __future__ import annotations

import re

import numpy as np

__all__ = ["postprocess"]

_LIBM = ("acos", "asin", "atan", "atan2", "cbrt", "ceil", "copysign", "cos", "cosh", "erf", "exp", "expm1", "fabs",
         "floor", "fmax", "fmin", "fmod", "hypot", "log", "log10", "log1p", "pow", "round", "sin", "sinh", "sqrt",
         "tan", "tanh", "trunc")
_FLT_MIN = float(np.finfo(np.float32).tiny)
_FLT_MAX = float(np.finfo(np.float32).max)

_FUNC_START = re.compile(r"^(?:static\s+)?[A-Za-z_][\w \t\*]*?\b(\w+)\(([^()]*)\)\s*\{\s*$")
_LITERAL = re.compile(r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])")
_DECL = re.compile(r"^\s*(?:const\s+)?(?:casadi_real|casadi_int|int|double|float)\b[^=(]*(?:;|,)\s*$")


def _void_unused_parameters(code: str) -> tuple[str, int]:
    """Insert ``(void)p;`` after the declarations of every function whose parameter ``p`` is unused."""
    lines = code.split("\n")
    out, i, n_fixed = [], 0, 0
    while i < len(lines):
        line = lines[i]
        m = _FUNC_START.match(line)
        if not m or line.startswith((" ", "\t", "#")):
            out.append(line)
            i += 1
            continue
        j = i + 1
        while j < len(lines) and lines[j] != "}":
            j += 1
        body = lines[i + 1:j]
        params = [p.strip() for p in m.group(2).split(",") if p.strip() and p.strip() != "void"]
        names = [re.findall(r"(\w+)\s*$", p)[0] for p in params]
        unused = [nm for nm in names if not any(re.search(rf"\b{nm}\b", b) for b in body)]
        k = 0
        while k < len(body) and _DECL.match(body[k]):
            k += 1
        casts = [f"  (void){nm};" for nm in unused]
        n_fixed += len(casts)
        out += [line, *body[:k], *casts, *body[k:]]
        i = j
    return "\n".join(out), n_fixed


def _float_literal(match: re.Match) -> str:
    text = match.group(1)
    value = float(text)
    if value > _FLT_MAX:
        raise ValueError(f"literal {text} does not fit a float")
    if 0.0 < value < _FLT_MIN:
        return f"{_FLT_MIN:.9g}f"
    return text + "f"


def postprocess(code: str, precision: str) -> str:
    """CasADi's C made warning-free and, for ``float``, single precision throughout (module docstring).

    Parameters
    ----------
    code : str
        The C source CasADi's ``CodeGenerator`` wrote (it includes ``<math.h>``).
    precision : {"double", "float"}
        The ``casadi_real`` it was generated for.

    Returns
    -------
    str
        The source with a comment after the preamble saying what was changed.

    Raises
    ------
    ValueError
        Output of the generator this post-processing does not know (no ``<math.h>``, infinity or NaN
        constants, a literal beyond the float range).
    """
    head, sep, body = code.partition("#include <math.h>")
    if not sep:
        raise ValueError("CasADi's C does not include <math.h>: unexpected generator output")
    body, n_void = _void_unused_parameters(body)
    note = ["/* uar_pin.export.embedded post-processed this file (see uar_pin/export/embedded/postprocess.py):",
            f" *  - (void) casts for {n_void} unused parameters of CasADi's calling convention (iw, w, mem)"]
    if precision == "float":
        lines = []
        for line in body.split("\n"):
            stripped = line.lstrip()
            if stripped.startswith(("/*", "*", "#")):
                lines.append(line)
                continue
            line = _LITERAL.sub(_float_literal, line)
            line = re.sub(rf"(?<![\w.])({'|'.join(_LIBM)})\s*\(", lambda m: m.group(1) + "f(", line)
            lines.append(line)
        body = "\n".join(lines)
        if re.search(r"\b(?:casadi_inf|INFINITY|NAN|HUGE_VAL)\b", body):
            raise ValueError("CasADi's C uses infinity or NaN constants: not handled by the float post-processing")
        note.append(" *  - float build: 'f' suffix on every literal, float libm calls (cosf, sinf, ...), literals "
                    "below FLT_MIN raised to FLT_MIN")
    note.append(" */")
    return head + "\n".join(note) + "\n" + sep + body

