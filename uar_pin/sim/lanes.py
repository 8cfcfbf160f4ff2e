"""Lane-parallel rollouts: one call advances ``lanes`` environments, each scalar of the step a SIMD vector.

Batches of rollouts run the same generated instructions on every environment.
This module takes CasADi's scalar C of the step (expanded to one SX
function, whose statements are plain assignments ``a12=(a3*a7);``), turns
every work variable into an ``L``-lane vector of GCC's vector extension
(``__attribute__((vector_size))``) and every statement into the same
operation on all lanes, and compiles it with a time loop
(``templates/lanes.c.in``) that runs ``L`` rollouts at once. The compiler
emits vector instructions for the arithmetic (AVX2: 4 doubles, AVX-512: 8);
math calls (``sin``, ``cos``, ``fmod``, ...) run the C library's scalar
function on each lane. A function the step calls through a call node (kept
``never_inline``: the plant's ode at every RK4 stage, :attr:`uar_pin.sim.plant.Plant.outlined_step`)
becomes one ``noinline`` lane function, called at each stage and shared by
the cases that call it: one copy of its code rather than one per stage and
case (the paper's closed loop: 306 -> 94 KB of machine code, its C compiled
in 10 s rather than 48 s).

**Where the time goes** (paper plant, 8 double lanes, AVX-512, measured with
``objdump`` and timings at 1 and 2 threads; no hardware counters in this VM):
the RK4 step is ~6,400 flops + 64 sin/cos + ~300 selects per environment,
~11,000 zmm-wide instructions per 8 environments, a third of them stack
spills and reloads (~300 live values against 32 registers), at ~1.3 vector
arithmetic instructions per cycle (2.6 GHz). Not the instruction cache (the step's code
shrunk 2.3x with the ode outlined: 1.0-1.03x), not the divider (all 150 divisions
made multiplications: 1.14x), not latency (two independent
vectors interleaved per statement: no change, the closed loop 10 % slower),
not the input gather (broadcasting shared inputs: no change); -O2,
-fschedule-insns, -fno-tree-pre, -fno-trapping-math: no gain. What did pay: the
sin/cos range check as one vector test, the C library's path for far arguments
out of line (lanes.c.in's ``v_sincos_far``): 1.15-1.2x.

**Exactness.** Each lane performs exactly the scalar code's operations in the
same order: ``+ - * /`` and ``sqrt`` are correctly rounded in IEEE arithmetic
whatever the vector width, comparisons and selects are bit operations on the
same values, and math calls are the same library calls -- except ``sin`` and
``cos``, which both the scalar steps and the lanes take from
``templates/trig.h.in`` (selects and arithmetic only, so that they vectorise;
within 2 ulp of the C library's). Every library is compiled with
``-ffp-contract=off -fno-tree-slp-vectorize`` (:data:`uar_pin.sim.compile.DEFAULT_FLAGS`:
no fused multiply-add the compiler might form in one and not the other; the ones the C has are written into it
by :mod:`uar_pin.sim.fma`, the same in both), so in float64 a lane's rollout is *bitwise* the scalar rollout
(tested). In float32
(``dtype=np.float32``) the whole step runs in single precision (a batch's
state and inputs rounded to float on the way in, states returned as float32,
subnormals flushed to zero), ``sin``/``cos`` in double.

**Cases.** A step given as several cases (the closed loop's controller
updates: position + attitude, attitude, hold) with a selector ``case_of(x)``
runs the case of each lane; when the lanes of a group are in different cases
(rare: rollouts started at different counter phases) every present case runs
on the whole group and each lane keeps its own.

**Divergence.** After every step the guard runs on all lanes; a lane that
fails it is recorded (its first bad state, as the scalar driver does) and
stops being advanced: from then on it runs as a copy of a running lane (its
state, inputs and parameters), so it never feeds NaN through the vector
units and never asks for another case. Padding lanes (the last group of a
batch whose size is not a multiple of ``L``) are such copies from the start.
"""

from __future__ import annotations

import ctypes
import re
import threading
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache
from importlib import resources

import casadi as ca
import numpy as np

from ..core.errors import UarError
from .compile import DEFAULT_FLAGS, compile_source, trig_header
from .fma import fuse_multiply_adds

__all__ = ["LaneError", "LaneRollout", "lane_program", "function_bodies", "default_lanes", "LANE_FLAGS", "DTYPES"]

# the scalar libraries' flags: both round alike (bitwise equal), see the module docstring
LANE_FLAGS = DEFAULT_FLAGS
DTYPES = {np.dtype(np.float64): ("double", "long long", ""), np.dtype(np.float32): ("float", "int", "f")}

# C library functions CasADi's SX code calls, by their number of arguments
_UNARY = ("sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh", "exp",
          "log", "log10", "log1p", "expm1", "sqrt", "cbrt", "floor", "ceil", "fabs", "erf", "erfc", "round", "trunc")
_BINARY = ("fmod", "atan2", "pow", "fmin", "fmax", "copysign", "hypot", "remainder")
# CasADi's own helpers that are a C library function in C99 (its generated code: ``return fmax(x, y);``)
_CASADI_MATH = {"casadi_fmax": "fmax", "casadi_fmin": "fmin"}


class LaneError(UarError):
    """A function whose generated C has a statement the lane translation does not know (the scalar path is used)."""


def default_lanes(dtype=np.float64) -> int:
    """Lanes per call for this CPU: one vector register of elements -- AVX-512: 8 doubles (16 floats), AVX: 4 (8),
    else 2 (4), SSE2 (probed from /proc/cpuinfo; the libraries are built with -march=native and the CPU is in their
    cache key). Measured on a 2-core AVX-512 Xeon: 8 double lanes 1.35-1.5x faster per core than 4; 16 (two
    vectors per statement) no faster for the plant, 10 % slower for the closed loop."""
    flags = _cpu_flags()
    width = 64 if "avx512f" in flags else 32 if "avx" in flags else 16
    return width // np.dtype(dtype).itemsize


@lru_cache(maxsize=1)
def _cpu_flags() -> frozenset:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith(("flags", "Features")):
                    return frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return frozenset()


# ---------------------------------------------------------------------------------------------------------------
# the translation of one SX function's C body

_VAR = r"[a-z]\w*"
_NUM = r"[-+]?(?:\d+\.?\d*(?:e[-+]?\d+)?|\.\d+(?:e[-+]?\d+)?)"
_OPERAND = rf"(?:{_VAR}|{_NUM})"
_PATTERNS = [
    (re.compile(rf"^casadi_real ((?:{_VAR}, )*{_VAR});$"), "decl"),
    (re.compile(rf"^({_VAR})=arg\[(\d+)\]\? arg\[\2\]\[(\d+)\] : 0;$"), "input"),
    (re.compile(rf"^if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=({_VAR});$"), "output"),
    (re.compile(rf"^({_VAR})=({_NUM});$"), "const"),
    (re.compile(rf"^({_VAR})=\(({_OPERAND})([-+*/])({_OPERAND})\);$"), "arith"),
    (re.compile(rf"^({_VAR})=\(({_OPERAND})(<|<=|==|!=|>|>=)({_OPERAND})\);$"), "compare"),
    (re.compile(rf"^({_VAR})=\(({_OPERAND})(&&|\|\|)({_OPERAND})\);$"), "logic"),
    (re.compile(rf"^({_VAR})=\(!({_OPERAND})\);$"), "not"),
    (re.compile(rf"^({_VAR})=\(-({_OPERAND})\);$"), "neg"),
    (re.compile(rf"^({_VAR})=\(({_OPERAND})\?({_OPERAND}):0\);$"), "select0"),
    (re.compile(rf"^({_VAR})=\(({_OPERAND})\?({_OPERAND}):({_OPERAND})\);$"), "select"),
    (re.compile(rf"^({_VAR})=({_VAR});$"), "copy"),
    (re.compile(rf"^({_VAR})=(uar_fma|uar_fms|uar_fnma)\(({_OPERAND}),({_OPERAND}),({_OPERAND})\);$"), "fma"),
    (re.compile(rf"^({_VAR})=casadi_sq\(({_OPERAND})\);$"), "sq"),
    (re.compile(rf"^({_VAR})=casadi_fabs\(({_OPERAND})\);$"), "fabs"),
    (re.compile(rf"^({_VAR})=(\w+)\(({_OPERAND})\);$"), "call1"),
    (re.compile(rf"^({_VAR})=(\w+)\(({_OPERAND}),({_OPERAND})\);$"), "call2"),
    (re.compile(r"^return 0;$"), "return"),
]


# the statements of a call node (an SX function calling one kept ``never_inline``, e.g. the plant's ode at every
# RK4 stage): the arguments and results pass through CasADi's work vector ``w`` and the spare ``arg``/``res`` slots
_CALL_PATTERNS = [
    (re.compile(rf"^({_VAR}) = w\[(\d+)\];$"), "wload"),
    (re.compile(rf"^w\[(\d+)\] = ({_OPERAND});$"), "wstore"),
    (re.compile(r"^(arg|res)\[(\d+)\] = \1\[(\d+)\]\? \1\[\3\] \+ (\d+) : 0;$"), "pointer"),
    (re.compile(r"^(arg|res)\[(\d+)\]=w\+(\d+);$"), "wpointer"),
    (re.compile(r"^(arg|res)\[(\d+)\]=0;$"), "null"),
    (re.compile(r"^if \(casadi_f(\d+)\(arg\+(\d+), res\+(\d+), iw, w\+\d+, 0\)\) return 1;$"), "call"),
]


def function_bodies(f: ca.Function) -> dict[int, list[str]]:
    """The statements of ``f``'s generated C, stripped: ``{k: lines of casadi_fk}`` -- 0 is ``f`` itself, the others
    the functions its call nodes call."""
    gen = ca.CodeGenerator("lane_src.c", {"casadi_real": "double", "casadi_int": "long long int"})
    gen.add(f)
    text = gen.dump()
    bodies = {}
    for m in re.finditer(r"^static int casadi_f(\d+)\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, "
                         r"casadi_real\* w, int mem\) \{$", text, flags=re.M):
        body = text[m.end():text.index("\n}\n", m.end())]
        bodies[int(m.group(1))] = [ln.strip() for ln in body.splitlines() if ln.strip()]
    if 0 not in bodies:
        raise LaneError(f"{f.name()}: no generated function found")
    return bodies


def _translate(f: ca.Function, c_name: str, suffix: str, math: set, shared: dict | None = None) -> str:
    """``static void c_name(const vreal** arg, vreal** res)``: ``f``'s statements on vectors of lanes, preceded by
    the functions its call nodes call (one ``noinline`` C function each, shared through ``shared`` -- generated
    text to name -- by every function of a lane program that calls the same one)."""
    if not f.is_a("SXFunction"):
        raise LaneError(f"{f.name()}: expected an SX function (expand it first)")
    bodies = function_bodies(f)
    shared = {} if shared is None else shared
    out, names = [], {}
    # entries a callee reads or writes through one of its arg/res pointers: the room each pointer into w needs
    io = 1 + max((int(n) for k, lines in bodies.items() if k for ln in lines
                  for n in re.findall(r"(?:arg|res)\[\d+\]\[(\d+)\]", ln)), default=0)
    for k in sorted(bodies, reverse=True):          # callees first (CasADi numbers them after their callers)
        if k == 0:
            continue
        text = _translate_body(f, bodies[k], "@CALLEE@", suffix, math, names, f.sz_arg(), f.sz_res(), io,
                               callee=True)
        if text not in shared:
            shared[text] = f"lane_call{len(shared)}"
            out.append("static void __attribute__((noinline)) " + text.replace("@CALLEE@", shared[text]))
        names[k] = shared[text]
    out.append("static void " + _translate_body(f, bodies[0], c_name, suffix, math, names, f.sz_arg(), f.sz_res(),
                                                io))
    return "\n\n".join(out)


def _translate_body(f: ca.Function, lines: list[str], c_name: str, suffix: str, math: set, names: dict,
                    sz_arg: int, sz_res: int, io: int, callee: bool = False) -> str:
    """One generated C function's statements as a lane function ``c_name(const vreal** arg, vreal** res)``;
    ``names``: the lane function of each ``casadi_fk`` it calls; ``sz_arg``, ``sz_res``: CasADi's bounds of the
    arg/res slots; ``io``: the entries behind one arg/res pointer into w; ``callee``: a function called by another,
    whose arg/res pointers may be null (the caller's unused results), as in CasADi's code."""
    def op(s: str) -> str:         # a literal is cast to the lane type (float literals for float32)
        return s if re.fullmatch(_VAR, s) else f"(({suffix and 'float' or 'double'}){s})"

    calls = any(p.match(ln) for ln in lines for p, _ in _CALL_PATTERNS)
    out = [f"{c_name}(const vreal** arg{'_in' if calls else ''}, vreal** res{'_in' if calls else ''}) {{"]
    if calls:   # CasADi's spare arg/res slots and the work vector the calls' values pass through
        sizes = [int(n) for ln in lines for n in re.findall(r"\bw(?:\[|\+)(\d+)", ln)]
        out += [f"  const vreal* arg[{sz_arg}];", f"  vreal* res[{sz_res}];",
                f"  vreal w[{max(sizes, default=0) + io}];",
                f"  for (int i = 0; i < {f.n_in()}; ++i) arg[i] = arg_in[i];",
                f"  for (int i = 0; i < {f.n_out()}; ++i) res[i] = res_in[i];"]
    lines = fuse_multiply_adds(lines)        # the scalar library's fused products (uar_pin.sim.fma)
    starts, ends = _pair_sincos(lines)
    if starts:
        out.append("  vreal " + ", ".join(f"sc{k}" for k in range(len(starts))) + ";")
    for i, line in enumerate(lines):
        if i in starts:            # sin(x) with a later cos(x) of the same x: one sincos for both (as GCC does)
            k, var, x, is_sin = starts[i]
            out.append(f"  v_sincos({x}, &{var}, &sc{k});" if is_sin else f"  v_sincos({x}, &sc{k}, &{var});")
            continue
        if i in ends:
            k, cos_var = ends[i]
            out.append(f"  {cos_var}=sc{k};")
            continue
        for pattern, kind in _PATTERNS + _CALL_PATTERNS:
            m = pattern.match(line)
            if m:
                break
        else:
            raise LaneError(f"{f.name()}: generated statement {line!r} has no lane translation")
        g = m.groups()
        if kind == "decl":
            stmt = f"vreal {g[0]};"
        elif kind == "input":
            stmt = (f"{g[0]}=arg[{g[1]}] ? arg[{g[1]}][{g[2]}] : v_splat(0);" if callee else
                    f"{g[0]}=arg[{g[1]}][{g[2]}];")
        elif kind == "output":
            stmt = f"{'if (res[' + g[0] + ']) ' if callee else ''}res[{g[0]}][{g[1]}]={g[2]};"
        elif kind == "const":
            stmt = f"{g[0]}=v_splat({op(g[1])});"
        elif kind == "arith":
            stmt = f"{g[0]}=({op(g[1])}{g[2]}{op(g[3])});"
            if not re.fullmatch(_VAR, g[1]) and not re.fullmatch(_VAR, g[3]):
                stmt = f"{g[0]}=v_splat({op(g[1])}{g[2]}{op(g[3])});"
        elif kind == "compare":
            stmt = f"{g[0]}=v_truth({_vec(g[1], op)}{g[2]}{_vec(g[3], op)});"
        elif kind == "logic":
            stmt = f"{g[0]}={'v_and' if g[2] == '&&' else 'v_or'}({_vec(g[1], op)},{_vec(g[3], op)});"
        elif kind == "not":
            stmt = f"{g[0]}=v_not({_vec(g[1], op)});"
        elif kind == "neg":
            stmt = f"{g[0]}=(-{_vec(g[1], op)});"
        elif kind == "select0":
            stmt = f"{g[0]}=v_select({_vec(g[1], op)},{_vec(g[2], op)},v_splat(0));"
        elif kind == "select":
            stmt = f"{g[0]}=v_select({_vec(g[1], op)},{_vec(g[2], op)},{_vec(g[3], op)});"
        elif kind == "copy":
            stmt = f"{g[0]}={g[1]};"
        elif kind == "fma":        # fused by uar_pin.sim.fma, as in the scalar library
            stmt = f"{g[0]}=v_{g[1][4:]}({_vec(g[2], op)},{_vec(g[3], op)},{_vec(g[4], op)});"
        elif kind == "sq":
            a = _vec(g[1], op)
            stmt = f"{g[0]}=({a}*{a});"
        elif kind == "fabs":
            math.add(("fabs", 1))
            stmt = f"{g[0]}=v_fabs({_vec(g[1], op)});"
        elif kind == "call1":
            if g[1] not in _UNARY:
                raise LaneError(f"{f.name()}: generated call {line!r}: expected one of {_UNARY}")
            if g[1] not in ("sin", "cos"):         # those two: the template's v_sin, v_cos (trig.h.in)
                math.add((g[1], 1))
            stmt = f"{g[0]}=v_{g[1]}({_vec(g[2], op)});"
        elif kind == "call2":
            g = (*g[:1], _CASADI_MATH.get(g[1], g[1]), *g[2:])
            if g[1] not in _BINARY:
                raise LaneError(f"{f.name()}: generated call {line!r}: expected one of {_BINARY}")
            math.add((g[1], 2))
            stmt = f"{g[0]}=v_{g[1]}({_vec(g[2], op)},{_vec(g[3], op)});"
        elif kind == "wload":
            stmt = f"{g[0]}=w[{g[1]}];"
        elif kind == "wstore":
            stmt = f"w[{g[0]}]={_vec(g[1], op)};"
        elif kind == "pointer":
            stmt = f"{g[0]}[{g[1]}]={g[0]}[{g[2]}]+{g[3]};"
        elif kind == "wpointer":
            stmt = f"{g[0]}[{g[1]}]=w+{g[2]};"
        elif kind == "null":
            stmt = f"{g[0]}[{g[1]}]=0;"
        elif kind == "call":
            if int(g[0]) not in names:
                raise LaneError(f"{f.name()}: generated call {line!r} to a function not generated")
            stmt = f"{names[int(g[0])]}(arg+{g[1]}, res+{g[2]});"
        else:   # return
            stmt = None
        if stmt:
            out.append("  " + stmt)
    out.append("}")
    return "\n".join(out)


_TRIG = re.compile(rf"^({_VAR})=(sin|cos)\(({_VAR})\);$")
_ASSIGNED = re.compile(rf"^({_VAR})=")


def _pair_sincos(lines: list[str]) -> tuple[dict, dict]:
    """Pairs of ``s=sin(x)`` and ``c=cos(x)`` (either first) of the same value of x (x not assigned in between):
    ``({i: (k, first_var, x, first_is_sin)}, {j: (k, second_var)})`` by statement index, k numbering the pairs."""
    starts, ends = {}, {}
    for i, line in enumerate(lines):
        m = _TRIG.match(line)
        if not m or i in ends or m.group(1) == m.group(3):
            continue
        x, other = m.group(3), "cos" if m.group(2) == "sin" else "sin"
        for j in range(i + 1, len(lines)):
            c = _TRIG.match(lines[j])
            if c and c.group(2) == other and c.group(3) == x and j not in ends:
                k = len(starts)
                starts[i], ends[j] = (k, m.group(1), x, m.group(2) == "sin"), (k, c.group(1))
                break
            a = _ASSIGNED.match(lines[j])
            if a and a.group(1) == x:
                break
    return starts, ends


def _vec(x: str, op) -> str:
    return x if re.fullmatch(_VAR, x) else f"v_splat({op(x)})"


def lane_program(name: str, cases, case_of, bounds, lanes: int, dtype=np.float64) -> str:
    """C source of ``{name}_lanes`` (``templates/lanes.c.in``) over the SX functions given.

    Parameters
    ----------
    name : str
        Prefix of the exported symbol.
    cases : sequence of casadi.Function
        ``case(x[nx], w[nw], p[np]) -> x_next`` each (SX); one case: the step itself.
    case_of : casadi.Function or None
        ``case_of(x) -> k``, the index of the case that runs on state ``x`` (out of range: the last); ``None``
        with one case.
    bounds : casadi.Function
        ``bounds(x_next) -> 1.0`` when the state is acceptable.
    lanes : int
        Environments per call (the vector width in elements).
    dtype : numpy dtype
        ``float64`` or ``float32``: the precision of the whole step.

    Raises
    ------
    LaneError
        A statement the translation does not know (the caller keeps the scalar rollout).
    """
    dtype = np.dtype(dtype)
    if dtype not in DTYPES:
        raise LaneError(f"dtype={dtype}: expected float64 or float32")
    if lanes < 1 or lanes & (lanes - 1):
        raise LaneError(f"lanes={lanes!r}: expected a power of two >= 1")
    if len(cases) > 1 and case_of is None:
        raise LaneError(f"{name}: {len(cases)} cases need a case_of selector")
    real, maskint, suffix = DTYPES[dtype]
    math: set = set()
    shared: dict = {}                  # the functions the cases' call nodes call, one copy each
    functions = [_translate(c, f"lane_case{k}", suffix, math, shared) for k, c in enumerate(cases)]
    functions.append(_translate(bounds, "lane_bounds", suffix, math, shared))
    if len(cases) > 1:
        functions.append(_translate(case_of, "lane_case_of", suffix, math, shared))
    dispatch = ["static inline void run_case(int k, const vreal** arg, vreal** res) {", "  switch (k) {"]
    dispatch += [f"  case {k}: lane_case{k}(arg, res); break;" for k in range(len(cases) - 1)]
    dispatch += [f"  default: lane_case{len(cases) - 1}(arg, res); break;", "  }", "}"]
    fn = (lambda base: base + "f") if suffix else (lambda base: base)
    math_lines = [{1: "V_UNARY", 2: "V_BINARY"}[n] + f"(v_{m}, {fn(m)})" for m, n in sorted(math)]
    splat = "static inline vreal v_splat(real c) { vreal r; for (int l = 0; l < LANES; ++l) r[l] = c; return r; }"
    template = resources.files(__package__).joinpath("templates/lanes.c.in").read_text()
    fields = {"NAME": name, "REAL": real, "MASKINT": maskint, "LANES": str(lanes),
              "SPLAT_ONE": "{" + ", ".join(["1"] * lanes) + "}", "MATH": "\n".join([splat, *math_lines]),
              "FUNCTIONS": "\n\n".join(functions + ["\n".join(dispatch)]),
              "NX": str(cases[0].size1_in(0)), "NW": str(cases[0].size1_in(1)),
              "NP": str(cases[0].size1_in(2)), "NCASES": str(len(cases)),
              "CASE_OF": "lane_case_of" if len(cases) > 1 else "", "BOUNDS": "lane_bounds", "TRIG": trig_header(),
              "FLUSH_DENORMALS": "1" if suffix and _cpu_flags() & {"sse", "sse2"} else "0"}
    return re.sub(r"@([A-Z_0-9]+)@", lambda m: fields[m.group(1)], template)


class LaneRollout:
    """Batches of rollouts ``lanes`` at a time in compiled vector code (module docstring).

    Parameters
    ----------
    name : str
        Library name in the compile cache.
    cases, case_of, bounds :
        As :func:`lane_program` (SX functions of the step ``(x, w, p) -> x_next``, its selector, the guard).
    lanes : int, optional
        Environments per call (default :func:`default_lanes`).
    dtype : numpy dtype
        ``float64`` (bitwise the scalar rollouts) or ``float32``.
    """

    def __init__(self, name: str, cases, case_of, bounds, lanes: int | None = None, dtype=np.float64):
        self.dtype = np.dtype(dtype)
        self.lanes = int(lanes or default_lanes(self.dtype))
        self.nx, self.nw, self.np = (cases[0].size1_in(i) for i in range(3))
        suffix = "" if self.dtype == np.float64 else "_f32"
        lib_name = f"{name}_lanes{self.lanes}{suffix}"
        source = lane_program(lib_name, cases, case_of, bounds, self.lanes, self.dtype)
        self.library = compile_source(source, lib_name, flags=LANE_FLAGS)
        lib = ctypes.CDLL(str(self.library))
        self._fn = getattr(lib, f"{lib_name}_lanes")
        dptr = ctypes.POINTER(ctypes.c_double)
        ll = ctypes.c_longlong
        self._fn.argtypes = [dptr, dptr, ll, dptr, ll, ll, ll, ll, ctypes.c_int, ctypes.c_void_p,
                             ctypes.POINTER(ll), ll, ctypes.c_void_p]
        self._fn.restype = None
        self._pools: dict = {}
        self._pools_lock = threading.Lock()

    def run_range(self, X0: np.ndarray, W: np.ndarray, w_stride: int, P: np.ndarray, p_stride: int, n: int,
                  i0: int, i1: int, keep_all: bool, states: np.ndarray, bad: np.ndarray,
                  trace: tuple[int, np.ndarray] | None = None) -> None:
        """Rollouts ``i0 .. i1 - 1`` of a batch into ``states`` and ``bad`` (the driver's contract, lanes.c.in).

        ``X0`` (b, nx), ``W`` and ``P`` float64 C-contiguous (rollout i's inputs at ``W.flat[i * w_stride]``, its
        parameters at ``P.flat[i * p_stride]``); ``states`` of :attr:`dtype`, (b, n + 1, nx) or (b, nx);
        ``bad`` (b,) int64; ``trace``: ``(col, T)``, T of :attr:`dtype` C-contiguous (b, n), filled with entry
        ``col`` of state ``k + 1`` at every step ``k`` a rollout takes (the rest of its row is left as it was).
        """
        dptr = ctypes.POINTER(ctypes.c_double)
        col, T = trace if trace is not None else (0, None)
        self._fn(X0.ctypes.data_as(dptr), W.ctypes.data_as(dptr), w_stride, P.ctypes.data_as(dptr), p_stride, n,
                 i0, i1, int(keep_all), states.ctypes.data, bad.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong)),
                 int(col), None if T is None else T.ctypes.data)

    def run(self, X0: np.ndarray, W: np.ndarray, w_stride: int, P: np.ndarray, p_stride: int, n: int,
            keep_all: bool, states: np.ndarray, bad: np.ndarray, workers: int,
            trace: tuple[int, np.ndarray] | None = None) -> None:
        """All rollouts of a batch (``b = len(X0)``) on ``workers`` threads, into ``states``, ``bad`` and
        ``trace`` (:meth:`run_range`'s arrays): whole groups of lanes per task, several tasks per thread when the batch is
        large (rollouts that stop early leave a thread idle otherwise)."""
        b = X0.shape[0]
        groups = -(-b // self.lanes)
        tasks_per_thread = 4 if groups >= 16 * workers else 1
        per = -(-groups // (tasks_per_thread * max(1, min(workers, groups)))) * self.lanes
        ranges = [(a, min(a + per, b)) for a in range(0, b, per)]

        def part(r):
            self.run_range(X0, W, w_stride, P, p_stride, n, r[0], r[1], keep_all, states, bad, trace)

        if len(ranges) == 1 or workers == 1:
            for r in ranges:
                part(r)
        else:
            list(self.pool(workers).map(part, ranges))

    def pool(self, workers: int) -> ThreadPoolExecutor:
        """This engine's ``workers`` threads (kept: starting threads costs ~10 ms a call, the tuner calls thousands
        of times); also for work around the rollouts (a Monte-Carlo batch's inputs)."""
        with self._pools_lock:
            if workers not in self._pools:
                self._pools[workers] = ThreadPoolExecutor(workers, thread_name_prefix="uar-lanes")
            return self._pools[workers]
