"""Generate C from CasADi functions, compile it once, load it back.

The compiled library lives in a cache folder keyed by a hash of everything
that determines the machine code: the functions themselves (CasADi's
serialisation, which holds every folded constant of the model, the
parameters and the options), the CasADi version, the compiler and its flags.
A second call with the same inputs loads the cached library without running
the compiler.

Cache folder: ``$UAR_PIN_CACHE`` if set, else ``$XDG_CACHE_HOME/uar-pin``,
else ``~/.cache/uar-pin``. Compiler: ``$CC`` if set, else ``gcc``, else ``cc``.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import re
import platform
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path
from typing import Sequence

import casadi as ca
import numpy as np

from ..core.errors import UarError
__all__ = ["CompileError", "CFunction", "cache_dir", "find_compiler", "compile_functions", "load_library",
           "generate_c", "DEFAULT_FLAGS", "compile_source", "trig_header"]

# -march=native: 2-2.5x on the RK4 step (vector units); safe because the cache key holds the CPU.
# No -ffast-math: it would let the compiler assume no NaN, and the divergence guard tests for NaN.
# -ffp-contract=off: no fused multiply-adds the compiler forms in one library and not in another, so that the scalar
# and the lane-parallel rollouts (uar_pin.sim.lanes) round alike (with GCC's default contraction they differ by
# ~4e-15 after 300 steps: tried). The fused multiply-adds are written into the C instead, the same ones in both
# (uar_pin.sim.fma: 1.075x the scalar closed loop, 1.085x its lanes; GCC's own contraction measured 1.16x).
# -fno-semantic-interposition: CasADi's helpers (casadi_sq, casadi_fabs) are exported functions, which -fPIC would
# otherwise call through the PLT, never inlined.
# -fno-tree-slp-vectorize: GCC 12's straight-line vectoriser still fuses add/sub pairs of products into vfmsubadd
# under -ffp-contract=off (seen in the closed loop's MX code: one ulp apart from the same code without it); the
# lane-parallel code is vector code by construction and does not need it.
DEFAULT_FLAGS = ("-O3", "-march=native", "-fPIC", "-shared", "-fno-math-errno", "-ffp-contract=off",
                 "-fno-tree-slp-vectorize", "-fno-semantic-interposition")


class CompileError(UarError):
    """No C compiler, or the compiler rejected the generated code."""


def cache_dir() -> Path:
    """The folder compiled libraries are kept in (created on demand)."""
    if os.environ.get("UAR_PIN_CACHE"):
        return Path(os.environ["UAR_PIN_CACHE"])
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "uar-pin"


def find_compiler() -> str:
    """Path of the C compiler: ``$CC``, ``gcc`` or ``cc``.

    Raises
    ------
    CompileError
        When none is on PATH, saying how to get one.
    """
    for name in (os.environ.get("CC"), "gcc", "cc"):
        if name and shutil.which(name):
            return shutil.which(name)
    raise CompileError("no C compiler found (looked for $CC, gcc, cc): install one, e.g. "
                       "`apt-get install gcc`, or set CC to its path")


def _compiler_version(cc: str) -> str:
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30).stdout.splitlines()[0]
    except (OSError, IndexError, subprocess.TimeoutExpired):
        return cc


def _cpu_identity() -> str:
    """Processor model and feature flags (compiled code with -march=native is only valid on the same kind)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.processor() or platform.machine()
    lines = [ln for ln in text.splitlines() if ln.startswith(("model name", "flags", "Features", "CPU part"))]
    return platform.machine() + "".join(sorted(set(lines)))


def generate_c(functions: Sequence[ca.Function], name: str, folder: Path, *, with_header: bool = True,
               options: dict | None = None) -> Path:
    """Write ``folder/name.c`` (and ``name.h``) holding ``functions``; return the .c path."""
    opts = {"with_header": with_header, "casadi_real": "double", "casadi_int": "long long int"}
    opts.update(options or {})
    gen = ca.CodeGenerator(f"{name}.c", opts)
    for f in functions:
        gen.add(f)
    folder.mkdir(parents=True, exist_ok=True)
    gen.generate(str(folder) + os.sep)
    return folder / f"{name}.c"


class CFunction:
    """A compiled CasADi function called straight through ``ctypes`` on NumPy buffers.

    ``casadi.external`` converts every argument to a ``DM`` element by element,
    which for a 1000-step rollout costs more than the rollout itself; this
    wrapper hands the generated C its arrays without a copy and releases the
    GIL while it runs, so Python threads run rollouts on all cores.

    Inputs and outputs must be dense. Shapes follow CasADi's column-major
    layout: an ``(r, c)`` CasADi matrix is a C-contiguous NumPy array of shape
    ``(c, r)`` (for a vector, simply ``(r,)``).
    """

    def __init__(self, library: Path, f: ca.Function):
        self.name = f.name()
        self.library = library
        lib = ctypes.CDLL(str(library))
        self._fn = getattr(lib, self.name)
        dptr = ctypes.POINTER(ctypes.c_double)
        self._fn.argtypes = [ctypes.POINTER(dptr), ctypes.POINTER(dptr), ctypes.POINTER(ctypes.c_longlong),
                             dptr, ctypes.c_int]
        self._fn.restype = ctypes.c_int
        work = getattr(lib, f"{self.name}_work")
        sizes = [ctypes.c_longlong() for _ in range(4)]
        work(*[ctypes.byref(x) for x in sizes])
        self.sz_arg, self.sz_res, self.sz_iw, self.sz_w = (int(x.value) for x in sizes)
        for kind, n, sp in (("input", f.n_in(), f.sparsity_in), ("output", f.n_out(), f.sparsity_out)):
            for i in range(n):
                if not sp(i).is_dense():
                    raise CompileError(f"{self.name}: {kind} {i} is sparse: expected dense inputs and outputs")
        self.in_sizes = [f.numel_in(i) for i in range(f.n_in())]
        self._local = threading.local()
        self.out_shapes = [(f.size2_out(i), f.size1_out(i)) if f.size2_out(i) > 1 else (f.size1_out(i),)
                           for i in range(f.n_out())]

    def _work(self):
        """This thread's work arrays (allocated once: a fresh 200 kB array per call costs page faults)."""
        local = self._local
        if not hasattr(local, "w"):
            local.iw = np.empty(max(self.sz_iw, 1), dtype=np.int64)
            local.w = np.empty(max(self.sz_w, 1))
            local.ptrs = (local.iw.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong)),
                          local.w.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
        return local.ptrs

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        """Evaluate on float64 arrays (any shape with the right number of elements, C order)."""
        if len(args) != len(self.in_sizes):
            raise TypeError(f"{self.name} takes {len(self.in_sizes)} inputs, got {len(args)}")
        dptr = ctypes.POINTER(ctypes.c_double)
        keep = [np.ascontiguousarray(a, dtype=np.float64) for a in args]
        for k, (a, n) in enumerate(zip(keep, self.in_sizes)):
            if a.size != n:
                raise ValueError(f"{self.name}: input {k} has {a.size} elements: expected {n}")
        outs = [np.empty(shape) for shape in self.out_shapes]
        arg = (dptr * max(self.sz_arg, 1))(*[a.ctypes.data_as(dptr) for a in keep])
        res = (dptr * max(self.sz_res, 1))(*[o.ctypes.data_as(dptr) for o in outs])
        iw, w = self._work()
        status = self._fn(arg, res, iw, w, 0)
        if status != 0:
            raise RuntimeError(f"{self.name} returned status {status}")
        return outs


def compile_functions(functions: Sequence[ca.Function], name: str, *, flags: Sequence[str] = DEFAULT_FLAGS,
                      extra_source: str = "", verbose: bool = False) -> dict[str, CFunction]:
    """Compile ``functions`` into one shared library (cached) and load them.

    Parameters
    ----------
    functions : sequence of casadi.Function
        Functions to generate; their names must be distinct C identifiers.
    name : str
        Base name of the library (a readable prefix of the cache entry).
    flags : sequence of str
        Compiler flags; part of the cache key.
    extra_source : str
        Hand-written C compiled into the same library (e.g. a rollout driver
        that calls the generated functions); part of the cache key.
    verbose : bool
        Print when the compiler runs.

    Returns
    -------
    dict of CFunction
        The compiled functions by name, called on NumPy arrays
        (``casadi.external(name, str(f.library))`` gives a CasADi view of the
        same code).

    Raises
    ------
    CompileError
        No compiler, or compilation failed (the compiler's message is kept).
    """
    cc = find_compiler()
    key = _cache_key(cc, flags, name, ca.__version__, extra_source, trig_header(), _fusion_identity(),
                     *(f.serialize() for f in functions))

    def write(tmp: Path) -> list[Path]:
        sources = [generate_c(functions, name, tmp, with_header=True)]
        _use_own_trig(sources[0])
        _fuse(sources[0])
        if extra_source:
            sources.append(tmp / f"{name}_driver.c")
            sources[-1].write_text(extra_source)
        return sources

    library = _build(name, key, write, cc, flags, verbose)
    return {f.name(): CFunction(library, f) for f in functions}


def trig_header() -> str:
    """The C of the steps' ``sin`` and ``cos`` (``templates/trig.h.in``): the same operations in the scalar
    libraries and in the lane-parallel ones (:mod:`uar_pin.sim.lanes`), where they vectorise."""
    from importlib import resources

    return resources.files(__package__).joinpath("templates/trig.h.in").read_text()


def _use_own_trig(source: Path) -> None:
    """Make the generated ``source`` call :func:`trig_header`'s ``uar_sin``/``uar_cos`` for ``sin``/``cos``."""
    text = source.read_text()
    head = "#include <math.h>\n"
    at = text.index(head) + len(head)
    source.write_text(text[:at] + trig_header() + "#define sin(x) uar_sin(x)\n#define cos(x) uar_cos(x)\n"
                      + text[at:])


def _fusion_identity() -> str:
    """What :func:`_fuse` does to the generated C, for the cache key (the functions' serialisation does not show
    it): the code of the fusion itself."""
    import inspect

    from . import fma

    return inspect.getsource(fma) + inspect.getsource(_fuse)


_SX_DECLARATION = re.compile(r"^\s*casadi_real (?:a\d+, )*a\d+;$")
_ADDRESS = re.compile(r"(?<!&)&(?!&)")             # an address taken (not the logical and, &&)


def _fuse(source: Path) -> None:
    """Fuse the products of ``source``'s SX functions into their additions (:mod:`uar_pin.sim.fma`), as the lane
    translation does to the same statements: a function whose locals are all CasADi's SX work variables and whose
    body takes no address (an MX function's may, and a callee may then write a local the statements do not show)."""
    from .fma import SCALAR_FMA, fuse_multiply_adds

    text = source.read_text()
    head = "#include <math.h>\n"
    at = text.index(head) + len(head)
    text = text[:at] + SCALAR_FMA + text[at:]
    out, pos = [], 0
    for m in re.finditer(r"^static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, "
                         r"casadi_real\* w, int mem\) \{\n", text, flags=re.M):
        end = text.index("\n}\n", m.end())
        body = text[m.end():end].split("\n")
        declarations = [ln for ln in body if ln.lstrip().startswith("casadi_real ")]
        if declarations and all(_SX_DECLARATION.match(ln) for ln in declarations) \
                and not _ADDRESS.search(text[m.end():end]):
            out += [text[pos:m.end()], "\n".join(fuse_multiply_adds(body))]
            pos = end
    source.write_text("".join(out) + text[pos:])


def _cache_key(cc: str, flags: Sequence[str], name: str, *parts: str) -> str:
    """The cache entry of a library: a hash of the compiler, its flags, the name, the CPU and ``parts``."""
    key = hashlib.sha256()
    for part in (_compiler_version(cc), " ".join(flags), name, _cpu_identity(), *parts):
        key.update(part.encode())
    return key.hexdigest()[:20]


def _build(name: str, digest: str, write, cc: str, flags: Sequence[str], verbose: bool) -> Path:
    """The library ``name`` of cache entry ``digest``: compiled from the sources ``write(folder)`` returns,
    unless the cache holds it already. Returns its path."""
    folder = cache_dir() / f"{name}-{digest}"
    library = folder / f"{name}.so"
    if library.exists():
        return library
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        sources = write(Path(tmp))
        built = Path(tmp) / f"{name}.so"
        if verbose:
            size = sum(s.stat().st_size for s in sources) / 1e6
            print(f"compiling {name} ({size:.1f} MB of C) with {cc} ...", flush=True)
        run = subprocess.run([cc, *flags, "-I", tmp, *map(str, sources), "-o", str(built), "-lm"], capture_output=True,
                             text=True)
        if run.returncode != 0:
            raise CompileError(f"{cc} failed on the generated {sources[0].name}: {run.stderr.strip()[:2000]}")
        for produced in Path(tmp).glob(f"{name}*.[ch]"):
            shutil.copy(produced, folder / produced.name)
        os.replace(built, library)  # atomic: a concurrent reader never sees half a library
    return library


def compile_source(source: str, name: str, *, flags: Sequence[str] = DEFAULT_FLAGS, verbose: bool = False) -> Path:
    """Compile one C ``source`` (text) into the shared library ``name`` (cached by the text, compiler, flags and
    CPU, as :func:`compile_functions`); return the library's path (load it with ``ctypes.CDLL``).

    Raises
    ------
    CompileError
        No compiler, or compilation failed (the compiler's message is kept).
    """
    cc = find_compiler()
    key = _cache_key(cc, flags, name, source)

    def write(tmp: Path) -> list[Path]:
        path = tmp / f"{name}.c"
        path.write_text(source)
        return [path]

    return _build(name, key, write, cc, flags, verbose)


def load_library(functions: Sequence[ca.Function], name: str, **kwargs) -> tuple[ctypes.CDLL, dict[str, CFunction]]:
    """:func:`compile_functions`, also returning the library itself (for symbols of ``extra_source``)."""
    compiled = compile_functions(functions, name, **kwargs)
    library = next(iter(compiled.values())).library
    return ctypes.CDLL(str(library)), compiled
