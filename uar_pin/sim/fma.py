"""Fused multiply-adds written into the generated C, the same ones in the scalar libraries and in the lanes.

The libraries are compiled with ``-ffp-contract=off`` (:data:`uar_pin.sim.compile.DEFAULT_FLAGS`): were the
compiler left to fuse, it would fuse the scalar code and the vector code of the lanes differently (tried: the
plant's lanes then differ from its scalar loop by 9e-16 within 400 steps), and a lane would no longer be bitwise
its scalar rollout. So the fusing is done here, on the statements of CasADi's generated C of an SX function,
before either compiler sees them: the scalar library and the lane translation (:mod:`uar_pin.sim.lanes`) run
:func:`fuse_multiply_adds` on the same statements and so fuse the same products.

The rule: every addition or subtraction ``y=(x+c);``, ``y=(c+x);``, ``y=(x-c);``, ``y=(c-x);`` of a product
``x=(a*b);`` takes the product in -- ``y=uar_fma(a,b,c);`` (``a*b + c``), ``uar_fms`` (``a*b - c``), ``uar_fnma``
(``c - a*b``): one rounding instead of two -- its first operand if both are products. The product's statement
stays for its other reads (the compiler drops it when none is left). The choice is each addition's own, never
a count of the product's other uses, so that two functions that share statements (a closed loop, and the same
closed loop with its metrics in the state) fuse them alike; for that the statements are first put in single
assignment (:func:`single_assignment`). A product computed in a called function and added in its caller is not
fused (the call is in between), so a step with its ode kept as a call (``never_inline``) and the same step
inlined may agree to rounding only (the tests find them bitwise equal still: the plant's ode hands its caller
sums, not products). Measured, CPU time best of 41, interleaved: the paper's closed loop 0.597 -> 0.555 us in
one rollout (1.075x), its 1-thread lanes 5.39 -> 5.85 M env-steps/s (1.085x). GCC's own contraction of the same
code measured 1.16x and 1.18x: it also fuses the sine and cosine polynomials, which templates/trig.h.in now does
itself (its kernel's FMA: ``fma`` in the scalar step, the vector instruction in the lanes; 1.02-1.06x the closed
loop, best of 41 in a shuffled order).
"""

from __future__ import annotations

import re

__all__ = ["fuse_multiply_adds", "single_assignment", "SCALAR_FMA"]

_VAR = r"[a-z]\w*"
_NUM = r"[-+]?(?:\d+\.?\d*(?:e[-+]?\d+)?|\.\d+(?:e[-+]?\d+)?)"
_OPERAND = rf"(?:{_VAR}|{_NUM})"
_MUL = re.compile(rf"^(\s*)({_VAR})=\(({_OPERAND})\*({_OPERAND})\);$")
_ADDSUB = re.compile(rf"^(\s*)({_VAR})=\(({_OPERAND})([-+])({_OPERAND})\);$")
_ASSIGN = re.compile(rf"^\s*({_VAR})\s*=[^=]")
_TOKEN = re.compile(rf"(?<![\w.])({_VAR})\b")

# the scalar libraries' definitions (the lanes define v_fma, v_fms, v_fnma in templates/lanes.c.in)
SCALAR_FMA = ("#define uar_fma(a, b, c) fma((a), (b), (c))\n"
              "#define uar_fms(a, b, c) fma((a), (b), -(c))\n"
              "#define uar_fnma(a, b, c) fma(-(a), (b), (c))\n")


_DECLARATION = re.compile(rf"^\s*casadi_real ((?:{_VAR}, )*{_VAR});$")


def single_assignment(lines: list[str]) -> list[str]:
    """The statements ``lines`` of one SX function with every assignment to a work variable given a name of its own
    (``s0``, ``s1``, ...; declared together in one line): CasADi reuses a work variable for value after value, so
    whether a product's operands are still at hand where it is added would depend on that reuse, which differs from
    one function to another; with a name per value it never does."""
    declared = set()
    for line in lines:
        m = _DECLARATION.match(line)
        if m:
            declared.update(m.group(1).split(", "))
    current: dict[str, str] = {}
    names: list[str] = []
    out = []

    def renamed(text: str) -> str:
        return _TOKEN.sub(lambda t: current.get(t.group(1), t.group(1)) if t.group(1) in declared else t.group(1),
                          text)

    indent = "  "
    for line in lines:
        if _DECLARATION.match(line):
            indent = line[:len(line) - len(line.lstrip())]
            continue
        m = _ASSIGN.match(line)
        if m and m.group(1) in declared:
            at = line.index("=", m.end(1))
            rhs = renamed(line[at + 1:])
            name = f"s{len(names)}"
            names.append(name)
            current[m.group(1)] = name
            out.append(line[:m.start(1)] + name + line[m.end(1):at] + "=" + rhs)
        else:
            out.append(renamed(line))
    return ([f"{indent}casadi_real {', '.join(names)};"] if names else []) + out


def fuse_multiply_adds(lines: list[str]) -> list[str]:
    """The statements ``lines`` (one SX function's body) in single assignment (:func:`single_assignment`), with
    every addition or subtraction of a product fused (module docstring). The choice is the addition's own -- its
    first operand if that is a product, else its second -- so that a function sharing the statements of another
    (a closed loop and the same closed loop with its metrics) fuses them alike, whatever else it adds."""
    lines = single_assignment(lines)
    products = {}
    for line in lines:
        m = _MUL.match(line)
        if m and m.group(2) not in (m.group(3), m.group(4)):
            products[m.group(2)] = (m.group(3), m.group(4))
    out = []
    for line in lines:
        u = _ADDSUB.match(line)
        if u:
            indent, y, p, op, q = u.groups()
            x = p if p in products else q if q in products else None
            if x is not None and p != q:
                a, b = products[x]
                other = q if x == p else p
                fn = "uar_fma" if op == "+" else ("uar_fms" if x == p else "uar_fnma")
                line = f"{indent}{y}={fn}({a},{b},{other});"
        out.append(line)
    return out
