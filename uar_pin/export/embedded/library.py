"""Embedded reference build of the controller: a self-contained C99 library for a flight controller.

``write_embedded(out_dir, kind="ladrc", precision="double" | "float")`` writes

* ``uar_ctrl_casadi.c`` / ``.h`` -- CasADi's C for the *same* functions the
  Python controller and the simulator use: the three cases of
  :attr:`uar_pin.control.cascade.Cascade.cases` (position + attitude update,
  attitude update, hold) and :attr:`Cascade.init`, renamed
  ``uar_ctrl_cg_position``, ``_attitude``, ``_hold``, ``_init`` (a rename
  only: the generated bodies are those of the original functions);
* ``uar_ctrl_gains.c`` -- the parameter vector ``p = cascade.params(gains)``,
  computed here in Python, as a ``const`` struct, one commented line per
  channel;
* ``uar_ctrl.h`` / ``uar_ctrl.c`` -- the hand-written wrapper (templates
  below): a context struct with every array sized at generation, input
  validation, the case selection of :attr:`Cascade.step`, and the fault rule;
* ``Makefile`` -- host and Cortex-M builds of ``libuar_ctrl.a`` with
  ``-std=c99 -pedantic -Wall -Wextra -Werror``.

No ``malloc``, no recursion, no VLAs (``-Wvla``), no mutable static data (the
library's ``.data`` and ``.bss`` are empty; the embedded test checks it).

**Post-processing of CasADi's output** (done by :func:`_postprocess`, stated
in the generated file's first lines):

1. ``(void)name;`` for the parameters a generated function does not use
   (CasADi's calling convention passes ``iw``, ``w`` and ``mem`` to every
   function) -- the only warnings ``-Wall -Wextra`` raise on CasADi's C;
2. ``precision="float"`` only: every floating literal gets an ``f`` suffix
   and every libm call its ``float`` variant (``cos`` -> ``cosf``, ...), so
   that the float build does single-precision arithmetic throughout (on a
   Cortex-M4F a double operation is a software routine); a literal below the
   smallest normal float (the allocation's ``1e-300`` guard against a zero
   division) becomes ``FLT_MIN``. The float build is compiled with
   ``-Wdouble-promotion -Wfloat-conversion -Werror``, which fails on any
   double arithmetic left over.

**Faults.** A step whose inputs are unusable -- a NaN or infinite entry of
``y`` or ``r``, a non-finite ``horizontal``, or a ``dt`` that is not finite,
not positive or outside ``tick * (1 +- 0.1)`` -- or whose update produced a
non-finite number, is rejected as a whole: the controller state is kept
(the step counter included: the tick is skipped as if it had not happened),
the outputs are the last valid thrusts and torques, and the returned status
has one bit per fault kind (:data:`STATUS_BITS`). Finiteness is tested on the
bit pattern, so it holds under ``-ffinite-math-only`` too.

**Verification helpers** (``tests/test_embedded.py``): :func:`write_trace` writes a recorded run as C data
for ``codegen/embedded/harness.c``; :class:`RoundingModel` and :func:`rounding_ensemble` replay the cascade's
operation sequence under discrete stochastic arithmetic at float32 -- the derivation of the float build's
error bound.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from ...control.cascade import N_GAIN, N_OBS, N_PARAM, Cascade, CascadeOptions
from ...control.gains import CHANNELS, CascadeGains, GainsError, default_gains
from ...robot.model import Robot, load_robot

__all__ = ["write_embedded", "embedded_functions", "write_trace", "RoundingModel", "rounding_ensemble",
           "STATUS_BITS", "FAULT_MASK", "CASE_SHIFT", "PRECISIONS", "DT_TOLERANCE", "TARGETS", "SOURCES",
           "HARNESS_DIR"]

PRECISIONS = ("double", "float")
DT_TOLERANCE = 0.1    # accepted dt: tick * (1 +- DT_TOLERANCE)
# status bits returned by uar_ctrl_step (the header's UAR_CTRL_* macros are generated from this table)
STATUS_BITS = {
    "FAULT_MEASUREMENT": 1 << 0,   # y has a NaN or infinite entry
    "FAULT_REFERENCE": 1 << 1,     # r has a NaN or infinite entry
    "FAULT_HORIZONTAL": 1 << 2,    # horizontal is NaN or infinite
    "FAULT_DT": 1 << 3,            # dt not finite, <= 0, or outside tick * (1 +- 0.1)
    "FAULT_NUMERIC": 1 << 4,       # the update produced a non-finite value (discarded)
    "FAULT_NOT_READY": 1 << 5,     # no successful uar_ctrl_init (or a NULL context)
    "SATURATED": 1 << 8,           # information: a limit acted at this update (allocation, thrust, tilt, joint)
}
FAULT_MASK = 0xFF
CASE_SHIFT = 9                     # bits 9-10: which case ran (0 position + attitude, 1 attitude, 2 hold); 3: none
TARGETS = {
    "host": "",
    "cortex-m7": "-mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb",
    "cortex-m4f": "-mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb",
}
SOURCES = ("uar_ctrl.c", "uar_ctrl_casadi.c", "uar_ctrl_gains.c")
_CASE_NAMES = ("position", "attitude", "hold")
_LIBM = ("acos", "asin", "atan", "atan2", "cbrt", "ceil", "copysign", "cos", "cosh", "erf", "exp", "expm1", "fabs",
         "floor", "fmax", "fmin", "fmod", "hypot", "log", "log10", "log1p", "pow", "round", "sin", "sinh", "sqrt",
         "tan", "tanh", "trunc")
_FLT_MIN = float(np.finfo(np.float32).tiny)
_FLT_MAX = float(np.finfo(np.float32).max)


def _renamed(f: ca.Function, name: str) -> ca.Function:
    """``f`` under another name: the same SX algorithm (the generated body is identical, tested)."""
    xs = f.sx_in()
    return ca.Function(name, xs, f.call(xs), f.name_in(), f.name_out())


def embedded_functions(cascade: Cascade) -> dict[str, ca.Function]:
    """The functions the library holds, by C name: the three cases of ``cascade.step`` and ``cascade.init``."""
    out = {f"uar_ctrl_cg_{n}": _renamed(f, f"uar_ctrl_cg_{n}") for n, f in zip(_CASE_NAMES, cascade.cases)}
    out["uar_ctrl_cg_init"] = _renamed(cascade.init, "uar_ctrl_cg_init")
    return out


# ---------------------------------------------------------------------------------------------------------------
# post-processing of CasADi's C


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


def _postprocess(code: str, precision: str) -> str:
    """CasADi's C made warning-free and, for ``float``, single precision throughout (module docstring)."""
    head, sep, body = code.partition("#include <math.h>")
    if not sep:
        raise ValueError("CasADi's C does not include <math.h>: unexpected generator output")
    body, n_void = _void_unused_parameters(body)
    note = ["/* uar_pin.embedded post-processed this file (see uar_pin/export/embedded.py):",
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


# ---------------------------------------------------------------------------------------------------------------
# templates (placeholders @NAME@)

_HEADER = r"""/* uar_ctrl.h -- the uar-pin cascade controller (@KIND@, @PRECISION@) for a flight controller.
 *
 * Generated by uar_pin.embedded (uar-pin @VERSION@, CasADi @CASADI@) from the same CasADi definitions the
 * Python controller uses; do not edit: regenerate with `uar codegen --embedded --out DIR`.
 * Parameter vector hash: @PHASH@
 *
 * Units: SI (m, rad, N, N m, s). Channels, in the order of q: x y z yaw pitch roll eps1 eps2.
 *   y[8]           measured q = [x, y, z, psi, theta, phi, eps1, eps2] (m, rad), world frame z up
 *   r[@NR@]          @R_DOC@;
 *                  with horizontal = 1 the pitch and roll references are added to the position loop's tilt
 *                  references, with horizontal = 0 they are the tilt references
 *   thrust[6]      rotor thrust commands, N (rotor1..rotor6)
 *   torque[2]      arm joint torque commands, N m
 *   observer[24]   per channel the observer states @OBS_DOC@
 *
 * Timing: call uar_ctrl_step once per tick of @DT_MS@ ms (UAR_CTRL_DT); the attitude and arm loops update every
 * @ATT_DIV@ ticks, the position loop every @POS_DIV@ ticks; commands are held in between.
 *
 * Faults: a tick with a NaN/infinite y, r or horizontal, a dt that is not finite, <= 0 or outside
 * UAR_CTRL_DT * (1 +- @DT_TOL@), or an update that would produce a non-finite number is rejected as a whole: the
 * state is kept (the tick is skipped, the step counter too), thrust/torque are the last valid commands, observer
 * is the kept state, and the status has a UAR_CTRL_FAULT_* bit per fault kind. The library never outputs a
 * non-finite number. Repeated faults are the caller's to act on (ctx->consecutive_faults).
 *
 * C99, no dynamic memory, no recursion, no VLAs, no mutable global state: everything lives in uar_ctrl_t.
 * Not reentrant per context; distinct contexts are independent.
 */
#ifndef UAR_CTRL_H
#define UAR_CTRL_H

#ifdef __cplusplus
extern "C" {
#endif

typedef @REAL@ uar_real;
#define UAR_CTRL_REAL_IS_FLOAT @IS_FLOAT@
#define UAR_CTRL_KIND "@KIND@"
#define UAR_CTRL_DT @DT_LIT@   /* s, the tick the controller was discretised for */
#define UAR_CTRL_DT_TOLERANCE @DT_TOL_LIT@   /* accepted dt: UAR_CTRL_DT * (1 +- this) */
#define UAR_CTRL_ATTITUDE_DIVIDER @ATT_DIV@u
#define UAR_CTRL_POSITION_DIVIDER @POS_DIV@u

#define UAR_CTRL_NY @NY@
#define UAR_CTRL_NR @NR@
#define UAR_CTRL_NTHRUST @NTHRUST@
#define UAR_CTRL_NTORQUE @NTORQUE@
#define UAR_CTRL_NOBS @NOBS@
#define UAR_CTRL_NP @NP@
#define UAR_CTRL_NXC @NXC@
/* layout of uar_ctrl_t.xc (uar_pin.control.cascade.Cascade.index) */
@XC_LAYOUT@
/* sizes of CasADi's work arrays, the largest over the generated functions */
#define UAR_CTRL_SZ_ARG @SZ_ARG@
#define UAR_CTRL_SZ_RES @SZ_RES@
#define UAR_CTRL_SZ_IW @SZ_IW@
#define UAR_CTRL_SZ_W @SZ_W@

/* status bits returned by uar_ctrl_step and uar_ctrl_init */
@STATUS_BITS@
#define UAR_CTRL_FAULT_MASK 0x@FAULT_MASK@u
/* UAR_CTRL_CASE(status): which update ran -- 0 position + attitude, 1 attitude, 2 hold, 3 none (rejected) */
#define UAR_CTRL_CASE_SHIFT @CASE_SHIFT@
#define UAR_CTRL_CASE(status) (((status) >> UAR_CTRL_CASE_SHIFT) & 3u)

/* the gains, compiled in: p = cascade.params(gains) (uar_ctrl_gains.c) */
typedef struct {
    const char *kind;               /* "ladrc" or "pid" */
    uar_real dt;                    /* s */
    unsigned attitude_divider, position_divider;
    uar_real gains[8][4];           /* per channel: @GAIN_DOC@ */
    uar_real p[UAR_CTRL_NP];        /* the parameter vector passed to every step (gains, then derived constants) */
} uar_ctrl_config_t;
extern const uar_ctrl_config_t uar_ctrl_config;

typedef struct {
    uar_real xc[2][UAR_CTRL_NXC];       /* controller state xc[cur] (layout UAR_CTRL_XC_*) and the candidate next
                                           state: an accepted tick flips cur, a rejected one leaves both alone */
    unsigned cur;                       /* which of xc holds the state: use UAR_CTRL_STATE(ctx) */
    uar_real out[UAR_CTRL_NTHRUST + UAR_CTRL_NTORQUE + 1];   /* scratch: candidate thrust, torque, saturated */
    uar_real w[UAR_CTRL_SZ_W];          /* CasADi work array */
    int iw[UAR_CTRL_SZ_IW];             /* CasADi integer work array */
    uar_real last_thrust[UAR_CTRL_NTHRUST];   /* N, the last valid rotor commands */
    uar_real last_torque[UAR_CTRL_NTORQUE];   /* N m, the last valid joint commands */
    unsigned status;                    /* status of the last call */
    unsigned ready;                     /* UAR_CTRL_READY after a successful uar_ctrl_init */
    unsigned long steps;                /* accepted ticks */
    unsigned long faults;               /* rejected ticks */
    unsigned long consecutive_faults;   /* rejected ticks since the last accepted one */
} uar_ctrl_t;
#define UAR_CTRL_READY 0x5541u
#define UAR_CTRL_STATE(ctx) ((ctx)->xc[(ctx)->cur & 1u])   /* the controller state, UAR_CTRL_NXC entries */

/* At rest at the measured pose y0, hover thrust held, observers warm (cascade.init). Returns 0, or
 * UAR_CTRL_FAULT_MEASUREMENT | UAR_CTRL_FAULT_NOT_READY when y0 has a non-finite entry: the context then holds
 * the hover thrust and zero joint torques, and every step returns UAR_CTRL_FAULT_NOT_READY with these commands
 * until an init succeeds. */
unsigned uar_ctrl_init(uar_ctrl_t *ctx, const uar_real y0[UAR_CTRL_NY]);

/* One tick. dt: the measured time since the previous tick (s), checked against UAR_CTRL_DT. Writes thrust,
 * torque and (when not NULL) observer; returns the status (0: an accepted tick without saturation). */
unsigned uar_ctrl_step(uar_ctrl_t *ctx, const uar_real y[UAR_CTRL_NY], const uar_real r[UAR_CTRL_NR],
                       uar_real horizontal, uar_real dt, uar_real thrust[UAR_CTRL_NTHRUST],
                       uar_real torque[UAR_CTRL_NTORQUE], uar_real observer[UAR_CTRL_NOBS]);

#ifdef __cplusplus
}
#endif
#endif /* UAR_CTRL_H */
"""

_SOURCE = r"""/* uar_ctrl.c -- wrapper of the generated cascade (@KIND@, @PRECISION@); generated by uar_pin.embedded,
 * do not edit. See uar_ctrl.h for the API and the fault rule. */
#include "uar_ctrl.h"
#include "uar_ctrl_casadi.h"

#include <stdint.h>
#include <string.h>

/* the generated code and this wrapper agree on the types (compile-time checks) */
typedef char uar_ctrl_check_real[(sizeof(casadi_real) == sizeof(uar_real)) ? 1 : -1];
typedef char uar_ctrl_check_int[(sizeof(casadi_int) == sizeof(int)) ? 1 : -1];

#define UAR_R(x) ((uar_real)(x))
#define UAR_DT_MIN (UAR_R(UAR_CTRL_DT) * (UAR_R(1) - UAR_R(UAR_CTRL_DT_TOLERANCE)))
#define UAR_DT_MAX (UAR_R(UAR_CTRL_DT) * (UAR_R(1) + UAR_R(UAR_CTRL_DT_TOLERANCE)))
#define UAR_NOUT (UAR_CTRL_NTHRUST + UAR_CTRL_NTORQUE + 1)

/* nonzero when an entry of x[0..n) is NaN or infinite, i.e. its exponent bits are all ones. Read from the bit
 * pattern (memcpy, which compilers turn into a load), so that -ffinite-math-only cannot fold the test away.
 * (e & mask) + lowest exponent bit reaches bit 31 only for an all-ones exponent: no compare per entry. */
static uint32_t uar_nonfinite(const uar_real *x, int n)
{
    uint32_t bad = 0u;
    int i;
    for (i = 0; i < n; ++i) {
#if UAR_CTRL_REAL_IS_FLOAT
        uint32_t b;
        memcpy(&b, &x[i], sizeof b);
        bad |= (b & UINT32_C(0x7F800000)) + UINT32_C(0x00800000);
#else
        uint64_t b;
        memcpy(&b, &x[i], sizeof b);
        bad |= ((uint32_t)(b >> 32) & UINT32_C(0x7FF00000)) + UINT32_C(0x00100000);
#endif
    }
    return bad >> 31;
}

typedef int (*uar_cg_fn)(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);

unsigned uar_ctrl_init(uar_ctrl_t *ctx, const uar_real y0[UAR_CTRL_NY])
{
    const casadi_real *arg[UAR_CTRL_SZ_ARG] = {0};
    casadi_real *res[UAR_CTRL_SZ_RES] = {0};
    uar_real y[UAR_CTRL_NY];
    unsigned status = 0u;
    int i;
    if (!ctx) {
        return UAR_CTRL_FAULT_NOT_READY;
    }
    memset(ctx, 0, sizeof *ctx);
    for (i = 0; i < UAR_CTRL_NY; ++i) {
        /* a non-finite y0 still initialises the held hover commands (they do not depend on y0) */
        if (y0 && !uar_nonfinite(&y0[i], 1)) {
            y[i] = y0[i];
        } else {
            y[i] = UAR_R(0);
            status = UAR_CTRL_FAULT_MEASUREMENT | UAR_CTRL_FAULT_NOT_READY;
        }
    }
    arg[0] = y;
    arg[1] = uar_ctrl_config.p;
    res[0] = ctx->xc[0];
    if (uar_ctrl_cg_init(arg, res, ctx->iw, ctx->w, 0) != 0 || uar_nonfinite(ctx->xc[0], UAR_CTRL_NXC)) {
        status |= UAR_CTRL_FAULT_NUMERIC | UAR_CTRL_FAULT_NOT_READY;
    }
    memcpy(ctx->last_thrust, ctx->xc[0] + UAR_CTRL_XC_HOLD, sizeof ctx->last_thrust);
    memcpy(ctx->last_torque, ctx->xc[0] + UAR_CTRL_XC_HOLD + UAR_CTRL_NTHRUST, sizeof ctx->last_torque);
    if (status & UAR_CTRL_FAULT_NOT_READY) {
        memset(ctx->last_torque, 0, sizeof ctx->last_torque);   /* not ready: hover thrust, joint torques off */
    }
    ctx->ready = (status & UAR_CTRL_FAULT_NOT_READY) ? 0u : UAR_CTRL_READY;
    ctx->status = status;
    return status;
}

unsigned uar_ctrl_step(uar_ctrl_t *ctx, const uar_real y[UAR_CTRL_NY], const uar_real r[UAR_CTRL_NR],
                       uar_real horizontal, uar_real dt, uar_real thrust[UAR_CTRL_NTHRUST],
                       uar_real torque[UAR_CTRL_NTORQUE], uar_real observer[UAR_CTRL_NOBS])
{
    static const uar_cg_fn cases[3] = {uar_ctrl_cg_position, uar_ctrl_cg_attitude, uar_ctrl_cg_hold};
    const casadi_real *arg[UAR_CTRL_SZ_ARG] = {0};
    casadi_real *res[UAR_CTRL_SZ_RES] = {0};
    unsigned status = 0u, which = 3u, cur;
    uar_real counter;
    if (!ctx) {
        return UAR_CTRL_FAULT_NOT_READY | (3u << UAR_CTRL_CASE_SHIFT);
    }
    cur = ctx->cur & 1u;
    counter = ctx->xc[cur][UAR_CTRL_XC_COUNTER];
    if (ctx->ready != UAR_CTRL_READY || !(counter >= UAR_R(0) && counter < UAR_R(UAR_CTRL_POSITION_DIVIDER))) {
        status |= UAR_CTRL_FAULT_NOT_READY;
    }
    if (!y || uar_nonfinite(y, UAR_CTRL_NY)) {
        status |= UAR_CTRL_FAULT_MEASUREMENT;
    }
    if (!r || uar_nonfinite(r, UAR_CTRL_NR)) {
        status |= UAR_CTRL_FAULT_REFERENCE;
    }
    if (uar_nonfinite(&horizontal, 1)) {
        status |= UAR_CTRL_FAULT_HORIZONTAL;
    }
    if (uar_nonfinite(&dt, 1) || !(dt > UAR_R(0)) || !(dt >= UAR_DT_MIN && dt <= UAR_DT_MAX)) {
        status |= UAR_CTRL_FAULT_DT;
    }
    if (status == 0u) {
        /* the selection of Cascade.step: counter 0 -> position + attitude, counter % attitude_divider == 0 ->
         * attitude, else hold (the counter holds exact small integers) */
        unsigned k = (unsigned)(counter + UAR_R(0.5));
        which = (counter < UAR_R(0.5)) ? 0u : ((k % UAR_CTRL_ATTITUDE_DIVIDER) == 0u ? 1u : 2u);
        arg[0] = ctx->xc[cur];
        arg[1] = y;
        arg[2] = r;
        arg[3] = &horizontal;
        arg[4] = uar_ctrl_config.p;
        res[0] = ctx->xc[cur ^ 1u];
        res[1] = ctx->out;
        res[2] = ctx->out + UAR_CTRL_NTHRUST;
        res[3] = ctx->out + UAR_CTRL_NTHRUST + UAR_CTRL_NTORQUE;
        if (cases[which](arg, res, ctx->iw, ctx->w, 0) != 0
            || (uar_nonfinite(ctx->xc[cur ^ 1u], UAR_CTRL_NXC) | uar_nonfinite(ctx->out, UAR_NOUT))) {
            status |= UAR_CTRL_FAULT_NUMERIC;
        } else {
            cur ^= 1u;   /* accept: the candidate becomes the state */
            ctx->cur = cur;
            memcpy(ctx->last_thrust, ctx->out, sizeof ctx->last_thrust);
            memcpy(ctx->last_torque, ctx->out + UAR_CTRL_NTHRUST, sizeof ctx->last_torque);
            if (ctx->out[UAR_CTRL_NTHRUST + UAR_CTRL_NTORQUE] > UAR_R(0.5)) {
                status |= UAR_CTRL_SATURATED;
            }
        }
    }
    if (status & UAR_CTRL_FAULT_MASK) {
        which = 3u;
        ctx->faults += 1u;
        ctx->consecutive_faults += 1u;
    } else {
        ctx->steps += 1u;
        ctx->consecutive_faults = 0u;
    }
    status |= which << UAR_CTRL_CASE_SHIFT;
    if (thrust && torque) {
        memcpy(thrust, ctx->last_thrust, sizeof ctx->last_thrust);
        memcpy(torque, ctx->last_torque, sizeof ctx->last_torque);
    }
    if (observer) {
        memcpy(observer, ctx->xc[cur] + UAR_CTRL_XC_OBS, UAR_CTRL_NOBS * sizeof(uar_real));
    }
    ctx->status = status;
    return status;
}
"""

_MAKEFILE = r"""# Makefile of the uar_ctrl library (@KIND@, @PRECISION@) -- generated by uar_pin.embedded, do not edit.
#
#   make                                  host build:   build/host/libuar_ctrl.a   (CC, default cc)
#   make TARGET=cortex-m7                 Cortex-M7 (double FPU), arm-none-eabi-gcc: build/cortex-m7/
#   make TARGET=cortex-m4f                Cortex-M4F (single FPU), arm-none-eabi-gcc: build/cortex-m4f/
#   make TARGET=host BUILD=dir EXTRA_CFLAGS='-g -fsanitize=address,undefined'
#   make size                             text (flash) / data, bss (RAM) per object
#
# Warnings are errors (WARN); do not add -ffast-math: the generated code relies on IEEE semantics (the fault
# checks themselves read bit patterns and survive -ffinite-math-only). -ffp-contract=off keeps host and target
# results identical (no fused multiply-add on one side only).
TARGET ?= host
CROSS ?= arm-none-eabi-
ifeq ($(TARGET),host)
  ARCH ?=
  SIZE ?= size
else ifeq ($(TARGET),cortex-m7)
  ARCH ?= @ARCH_M7@
  CC := $(CROSS)gcc
  AR := $(CROSS)ar
  SIZE := $(CROSS)size
else ifeq ($(TARGET),cortex-m4f)
  ARCH ?= @ARCH_M4F@
  CC := $(CROSS)gcc
  AR := $(CROSS)ar
  SIZE := $(CROSS)size
else
  $(error TARGET=$(TARGET): expected host, cortex-m7 or cortex-m4f)
endif

BUILD ?= build/$(TARGET)
OPT ?= -O2
WARN := -std=c99 -pedantic -Wall -Wextra -Werror -Wvla -Wshadow -Wdouble-promotion@WARN_FLOAT@
STACK_USAGE ?= -fstack-usage
CFLAGS ?= $(OPT) -ffunction-sections -fdata-sections
# not overridable: identical results on host and target (no contraction into fused multiply-adds)
REQUIRED := -ffp-contract=off
ALL_CFLAGS := $(WARN) $(ARCH) $(CFLAGS) $(REQUIRED) $(STACK_USAGE) $(EXTRA_CFLAGS)
SRCS := @SOURCES@
OBJS := $(SRCS:%.c=$(BUILD)/%.o)

.PHONY: all lib size clean
all: lib
lib: $(BUILD)/libuar_ctrl.a

$(BUILD)/libuar_ctrl.a: $(OBJS)
	rm -f $@
	$(AR) rcs $@ $^

$(BUILD)/%.o: %.c uar_ctrl.h uar_ctrl_casadi.h | $(BUILD)
	$(CC) $(ALL_CFLAGS) -c $< -o $@

$(BUILD):
	mkdir -p $@

size: $(OBJS)
	$(SIZE) -t $(OBJS)

clean:
	rm -rf $(BUILD)
"""


def _fill(template: str, values: dict) -> str:
    out = template
    for key, value in values.items():
        out = out.replace(f"@{key}@", str(value))
    left = re.findall(r"@[A-Z0-9_]+@", out)
    if left:
        raise ValueError(f"template placeholders left unfilled: {sorted(set(left))}")
    return out


def _real_literal(value: float, precision: str) -> str:
    """A C literal that is exactly ``value`` rounded to ``precision`` (9 digits round-trip a float, 17 a double)."""
    if precision == "float":
        text = f"{float(np.float32(value)):.9g}"
        return (text if any(c in text for c in ".en") else text + ".0") + "f"
    text = repr(float(value))
    return text if any(c in text for c in ".en") else text + ".0"


def _gains_source(cascade: Cascade, gains: CascadeGains, p: np.ndarray, precision: str, kind: str) -> str:
    o = cascade.options
    G = gains.matrix()
    names = ("wo, wc, b0, (unused)" if kind == "ladrc" else "kp, ki, kd, tf")
    der = ("Lc1, Lc2, Lc3 (discrete observer gain for the loop's period)" if kind == "ladrc"
           else "tf/(tf+h), 1/(tf+h), (unused) (derivative filter)")
    lit = lambda v: _real_literal(v, precision)  # noqa: E731
    rows = []
    for i, c in enumerate(CHANNELS):
        rows.append(f"        {{{', '.join(lit(v) for v in G[i])}}},   /* {c}: {names} */")
    prow = []
    for i, c in enumerate(CHANNELS):
        prow.append(f"        {', '.join(lit(v) for v in p[N_GAIN * i:N_GAIN * (i + 1)])},   /* {c}: {names} */")
    base = 8 * N_GAIN
    for i, c in enumerate(CHANNELS):
        prow.append(f"        {', '.join(lit(v) for v in p[base + 3 * i:base + 3 * (i + 1)])},   /* {c}: {der} */")
    return "\n".join([
        f"/* uar_ctrl_gains.c -- the gains compiled in ({kind}, {precision}); generated by uar_pin.embedded from",
        " * Cascade.params(gains) in Python, do not edit.",
        " * p = [gains of x, y, z, yaw, pitch, roll, eps1, eps2 (4 each), derived constants (3 each)]. */",
        '#include "uar_ctrl.h"',
        "",
        "const uar_ctrl_config_t uar_ctrl_config = {",
        f'    "{kind}",',
        f"    {lit(o.dt)},   /* dt, s */",
        f"    {o.attitude_divider}u, {o.position_divider}u,   /* attitude and position dividers */",
        "    {   /* gains[8][4] */",
        *rows,
        "    },",
        "    {   /* p */",
        *prow,
        "    },",
        "};",
        "",
    ])


def write_embedded(out_dir: str | Path, robot: Robot | None = None, kind: str = "ladrc",
                   gains: CascadeGains | None = None, precision: str = "double",
                   options: CascadeOptions | None = None) -> list[Path]:
    """Write the embedded C library of the cascade to ``out_dir``; return the paths written.

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created); a build folder, git-ignored.
    robot : Robot, optional
        The nominal model (default: the packaged robot, Euler root).
    kind : {"ladrc", "pid"}
    gains : CascadeGains, optional
        Default: :func:`uar_pin.control.default_gains` for ``robot`` and ``kind``.
    precision : {"double", "float"}
        ``uar_real`` and ``casadi_real``.
    options : CascadeOptions, optional
        Rates and limits (its ``kind`` is replaced by ``kind``); default: the tick of 1 ms.

    Raises
    ------
    GainsError
        An unknown kind, or gains of the other kind.
    ValueError
        An unknown precision.
    """
    if precision not in PRECISIONS:
        raise ValueError(f"precision = {precision!r}: expected one of {PRECISIONS}")
    if kind not in ("ladrc", "pid"):
        raise GainsError(f"kind = {kind!r}: expected 'ladrc' or 'pid'")
    robot = robot or load_robot()
    base = options or CascadeOptions()
    opts = CascadeOptions(kind=kind, dt=base.dt, attitude_divider=base.attitude_divider,
                          position_divider=base.position_divider, max_tilt=base.max_tilt)
    cascade = Cascade.build(robot, opts)
    gains = gains or default_gains(robot, kind)
    p = cascade.parameters(gains)
    if not np.all(np.isfinite(p)):
        raise GainsError("the parameter vector of these gains has a non-finite entry")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    functions = embedded_functions(cascade)
    gen = ca.CodeGenerator("uar_ctrl_casadi.c", {"with_header": True, "with_export": False, "casadi_real": precision,
                                                 "casadi_int": "int", "prefix": "uar_ctrl_cg"})
    for f in functions.values():
        gen.add(f)
    with tempfile.TemporaryDirectory() as tmp:
        gen.generate(tmp + os.sep)
        code = (Path(tmp) / "uar_ctrl_casadi.c").read_text()
        header = (Path(tmp) / "uar_ctrl_casadi.h").read_text()
    (out / "uar_ctrl_casadi.c").write_text(_postprocess(code, precision))
    (out / "uar_ctrl_casadi.h").write_text(header)

    fs = list(functions.values())
    case0 = cascade.cases[0]
    dims = {"NY": case0.size1_in(1), "NR": case0.size1_in(2), "NTHRUST": case0.size1_out(1),
            "NTORQUE": case0.size1_out(2)}
    if dims["NR"] == 3 * dims["NY"]:
        r_doc = "references [r (8), dr/dt (8), d2r/dt2 (8)] in the order of q (rates: feed-forward)"
    else:
        r_doc = "references in the order of q"
    idx = cascade.index
    sizes = {"SZ_ARG": max(f.sz_arg() for f in fs), "SZ_RES": max(f.sz_res() for f in fs),
             "SZ_IW": max(1, max(f.sz_iw() for f in fs)), "SZ_W": max(1, max(f.sz_w() for f in fs))}
    layout = "\n".join(f"#define UAR_CTRL_XC_{name.upper()} {sl.start}   /* {sl.stop - sl.start} entries */"
                       for name, sl in idx.items())
    status = "\n".join(f"#define UAR_CTRL_{name} 0x{bit:04x}u" for name, bit in STATUS_BITS.items())
    from ... import __version__
    values = {
        "KIND": kind, "PRECISION": precision, "VERSION": __version__, "CASADI": ca.__version__,
        "PHASH": hashlib.sha256(np.asarray(p, dtype="<f8").tobytes()).hexdigest()[:16],
        "REAL": precision, "IS_FLOAT": int(precision == "float"),
        "OBS_DOC": "[z1, z2, z3] = [y, dy/dt, f] (LADRC)" if kind == "ladrc" else "[integral, filtered derivative, "
                                                                                  "last y] (PID)",
        "GAIN_DOC": "wo, wc (rad/s), b0, unused (LADRC)" if kind == "ladrc" else "kp, ki, kd, tf (PID)",
        "DT_MS": f"{opts.dt * 1e3:g}", "DT_TOL": f"{DT_TOLERANCE:g}", "DT_LIT": repr(float(opts.dt)),
        "DT_TOL_LIT": repr(DT_TOLERANCE), "ATT_DIV": opts.attitude_divider, "POS_DIV": opts.position_divider,
        "NOBS": 8 * N_OBS, "NP": N_PARAM, "NXC": cascade.n_state, "XC_LAYOUT": layout, "STATUS_BITS": status,
        "FAULT_MASK": f"{FAULT_MASK:02X}", "CASE_SHIFT": CASE_SHIFT, **sizes, **dims, "R_DOC": r_doc,
        "ARCH_M7": TARGETS["cortex-m7"], "ARCH_M4F": TARGETS["cortex-m4f"],
        "WARN_FLOAT": " -Wfloat-conversion" if precision == "float" else "",
        "SOURCES": " ".join(SOURCES),
    }
    (out / "uar_ctrl.h").write_text(_fill(_HEADER, values))
    (out / "uar_ctrl.c").write_text(_fill(_SOURCE, values))
    (out / "uar_ctrl_gains.c").write_text(_gains_source(cascade, gains, p, precision, kind))
    (out / "Makefile").write_text(_fill(_MAKEFILE, values))
    return [out / name for name in ("uar_ctrl.h", "uar_ctrl.c", "uar_ctrl_casadi.c", "uar_ctrl_casadi.h",
                                    "uar_ctrl_gains.c", "Makefile")]


# ---------------------------------------------------------------------------------------------------------------
# trace replay (tests, target runs)

HARNESS_DIR = Path(__file__).resolve().parent / "harness"


def write_trace(out_dir: str | Path, y0, Y, R, H, DT) -> list[Path]:
    """Write ``uar_trace.h`` / ``uar_trace.c``: a recorded run for ``codegen/embedded/harness.c`` to replay.

    ``y0`` (8) is the measurement the controller is initialised at; ``Y`` (n, 8), ``R`` (n, nr: the step's ``r``
    input, references and, with feed-forward, their rates and accelerations), ``H``, ``DT`` (n) the
    measurement, reference, horizontal flag and dt of every tick. Values are written as exact double literals
    (``repr``); the float harness rounds them to float, as a float flight stack would its sensor values.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    Y, R = np.asarray(Y, dtype=float), np.asarray(R, dtype=float)
    H, DT = np.asarray(H, dtype=float).ravel(), np.asarray(DT, dtype=float).ravel()
    n = Y.shape[0]
    if R.ndim != 2 or Y.shape != (n, 8) or R.shape[0] != n or H.shape != (n,) or DT.shape != (n,):
        raise ValueError(f"trace shapes Y {Y.shape}, R {R.shape}, H {H.shape}, DT {DT.shape}: expected (n, 8), "
                         f"(n, nr), (n,), (n,)")
    for name, a in (("y0", y0), ("Y", Y), ("R", R), ("H", H), ("DT", DT)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"trace {name} has a non-finite entry")
    r = lambda v: repr(float(v))  # noqa: E731
    rows = lambda A: ",\n".join("    {" + ", ".join(r(v) for v in row) + "}" for row in A)  # noqa: E731
    (out / "uar_trace.h").write_text(
        "/* a recorded closed-loop run for the harness; written by uar_pin.embedded.write_trace */\n"
        "#ifndef UAR_TRACE_H\n#define UAR_TRACE_H\n"
        f"#define UAR_TRACE_N {n}\n"
        f"#define UAR_TRACE_NR {R.shape[1]}\n"
        "extern const double uar_trace_y0[8];\n"
        "extern const double uar_trace_y[UAR_TRACE_N][8];\n"
        "extern const double uar_trace_r[UAR_TRACE_N][UAR_TRACE_NR];\n"
        "extern const double uar_trace_h[UAR_TRACE_N];\n"
        "extern const double uar_trace_dt[UAR_TRACE_N];\n"
        "#endif\n")
    (out / "uar_trace.c").write_text(
        '#include "uar_trace.h"\n'
        f"const double uar_trace_y0[8] = {{{', '.join(r(v) for v in np.ravel(y0))}}};\n"
        f"const double uar_trace_y[UAR_TRACE_N][8] = {{\n{rows(Y)}\n}};\n"
        f"const double uar_trace_r[UAR_TRACE_N][UAR_TRACE_NR] = {{\n{rows(R)}\n}};\n"
        f"const double uar_trace_h[UAR_TRACE_N] = {{{', '.join(r(v) for v in H)}}};\n"
        f"const double uar_trace_dt[UAR_TRACE_N] = {{{', '.join(r(v) for v in DT)}}};\n")
    return [out / "uar_trace.h", out / "uar_trace.c"]


# ---------------------------------------------------------------------------------------------------------------
# float32 error model: discrete stochastic arithmetic on the generated operation sequence

_EXACT = {"OP_NEG": "(-{0})", "OP_FABS": "np.abs({0})", "OP_TWICE": "(2.0 * {0})", "OP_LT": "1.0 * ({0} < {1})",
          "OP_LE": "1.0 * ({0} <= {1})", "OP_EQ": "1.0 * ({0} == {1})", "OP_NE": "1.0 * ({0} != {1})",
          "OP_NOT": "1.0 * ({0} == 0)", "OP_AND": "1.0 * (({0} != 0) & ({1} != 0))",
          "OP_OR": "1.0 * (({0} != 0) | ({1} != 0))", "OP_IF_ELSE_ZERO": "np.where({0} != 0, {1}, 0.0)",
          "OP_FMOD": "np.fmod({0}, {1})", "OP_ASSIGN": "(1.0 * {0})", "OP_FLOOR": "np.floor({0})",
          "OP_CEIL": "np.ceil({0})"}
_ROUNDED = {"OP_ADD": "({0} + {1})", "OP_SUB": "({0} - {1})", "OP_MUL": "({0} * {1})", "OP_DIV": "({0} / {1})",
            "OP_SQ": "({0} * {0})", "OP_SQRT": "np.sqrt({0})", "OP_COS": "np.cos({0})", "OP_SIN": "np.sin({0})",
            "OP_TAN": "np.tan({0})", "OP_EXP": "np.exp({0})", "OP_LOG": "np.log({0})",
            "OP_ATAN2": "np.arctan2({0}, {1})"}


class RoundingModel:
    """``f``'s SX algorithm -- the operation sequence CasADi writes as C, one rounding per statement -- run with
    discrete stochastic arithmetic at float32 (the CESTAC method of Vignes, as in CADNA): every value is a
    float32; every operation whose exact result is not a float32 is rounded up or down at random (a given
    ``s_i = +-1`` per operation and run) instead of to nearest, so it errs by up to 1 ulp (round to nearest: up
    to 1/2 ulp; libm functions: within 1 ulp); exact results stay exact (``x + 0``, comparisons, selections,
    ``fmod``, negation). Operations are evaluated in double and then rounded to float32, which is the float32
    result for + - * and, to within 2^-53 of the exact value, for / and the libm functions.

    Called on float32-valued inputs of shape ``(n_i, K)`` and signs ``s`` of shape ``(n_rounded, K)``: K runs.
    """

    def __init__(self, f: ca.Function):
        names = {getattr(ca, n): n for n in dir(ca) if n.startswith("OP_")}
        tiny = float(np.finfo(np.float32).tiny)
        self.n_out = [f.nnz_out(i) for i in range(f.n_out())]
        lines = [f"def run({', '.join(f'I{i}' for i in range(f.n_in()))}, S, O, _r):"]
        n_rounded = 0
        for k in range(f.n_instructions()):
            name = names.get(f.instruction_id(k), str(f.instruction_id(k)))
            i_in, i_out = f.instruction_input(k), f.instruction_output(k)
            w = [f"w{j}" for j in i_in]
            if name == "OP_INPUT":
                lines.append(f"    w{i_out[0]} = I{i_in[0]}[{i_in[1]}]")
            elif name == "OP_OUTPUT":
                lines.append(f"    O[{i_out[0]}][{i_out[1]}] = w{i_out[0] * 0 + i_in[0]}")
            elif name == "OP_CONST":
                c = f.instruction_constant(k)
                rc = float(np.float32(c))
                lines.append(f"    w{i_out[0]} = {tiny if (c > 0 and rc < tiny) else rc!r}")
            elif name in _EXACT:
                lines.append(f"    w{i_out[0]} = {_EXACT[name].format(*w)}")
            elif name in _ROUNDED:
                lines.append(f"    w{i_out[0]} = _r({_ROUNDED[name].format(*w)}, S[{n_rounded}])")
                n_rounded += 1
            else:
                raise ValueError(f"{f.name()}: operation {name} has no rounding rule in uar_pin.embedded")
        scope = {"np": np}
        exec(compile("\n".join(lines), f"<rounding model of {f.name()}>", "exec"), scope)  # noqa: S102
        self._run = scope["run"]
        self.n_rounded = n_rounded

    @staticmethod
    def _round(v, s):
        v = np.asarray(v, dtype=float)
        with np.errstate(over="ignore", invalid="ignore"):
            f = v.astype(np.float32)
            near = f.astype(float)
            err = v - near
            other = np.nextafter(f, np.where(err > 0, np.float32(np.inf), np.float32(-np.inf))).astype(float)
        return np.where(s * err > 0, other, near)

    def __call__(self, *inputs, s):
        K = s.shape[1]
        out = [np.zeros((n, K)) for n in self.n_out]
        self._run(*[np.broadcast_to(np.asarray(x, dtype=float).reshape(len(x), -1), (len(x), K))
                    for x in inputs], s, out, self._round)
        return out


def rounding_ensemble(cascade: Cascade, p, y0, Y, R, H, n_samples: int = 16, n_coherent: int = 16,
                      seed: int = 0) -> np.ndarray:
    """Replay a trace through the cascade under :class:`RoundingModel`: possible float32 runs of the controller.

    Inputs and parameters are rounded to float32 (as the embedded build receives them). The first
    ``n_samples`` runs draw the rounding directions afresh at every tick (rounding errors uncorrelated in
    time); the next ``n_coherent`` draw them once for the whole run (the same rounding at every tick: the worst
    case for errors that accumulate, as in the observers' disturbance estimates, whose LADRC loop has a pole at
    1). All runs go in one pass.

    Returns
    -------
    ndarray (n_samples + n_coherent, n, 1 + 6 + 2 + 24)
        Per tick: saturated flag, thrust, torque, observer states -- the harness's columns.
    """
    rnd = lambda a: np.asarray(a, dtype=float).astype(np.float32).astype(float)  # noqa: E731
    rng = np.random.default_rng(seed)
    K = n_samples + n_coherent
    models = [RoundingModel(f) for f in cascade.cases]
    init = RoundingModel(cascade.init)
    p32, y032 = rnd(p), rnd(y0)
    Y, R, H = rnd(Y), rnd(R), rnd(np.ravel(H))

    def signs(m, k):
        return rng.choice((-1.0, 1.0), size=(m.n_rounded, k))

    (xc,) = init(y032, p32, s=signs(init, K))
    fixed = [signs(m, n_coherent) for m in models]
    div = cascade.options.attitude_divider
    cnt = cascade.index["counter"].start
    obs = cascade.index["obs"]
    out = np.empty((K, Y.shape[0], 33))
    for t in range(Y.shape[0]):
        counter = xc[cnt, 0]
        which = 0 if counter < 0.5 else (1 if np.fmod(counter, div) < 0.5 else 2)
        m = models[which]
        xc, f, tau, sat = m(xc, Y[t], R[t], [H[t]], p32, s=np.hstack([signs(m, n_samples), fixed[which]]))
        out[:, t, 0] = sat[0]
        out[:, t, 1:7] = f.T
        out[:, t, 7:9] = tau.T
        out[:, t, 9:33] = xc[obs].T
    return out
