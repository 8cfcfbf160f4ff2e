"""The machine's own speed limits, measured: clock, and floating-point operations per cycle, scalar and vector.

``uar bench`` states how far the generated steps are from what the processor can do. An assumed peak (the
nominal ``cpu MHz`` times the lanes times two for a fused multiply-add) is wrong twice on a cloud machine: the
clock runs above or below its nominal value, and the generated code has no fused multiply-adds (it is built with
``-ffp-contract=off``, :data:`uar_pin.sim.compile.DEFAULT_FLAGS`, so that the lanes and the scalar loop round
alike). So this module measures, in one small C library compiled with the same flags:

* the **clock**: a chain of dependent integer additions, one per cycle on every processor that matters here;
* **scalar throughput**: 8 independent chains of multiplications and 8 of additions, interleaved, in plain
  ``double`` (the generated steps are about half multiplications) -- the most separate floating-point operations
  per cycle the core sustains, since nothing waits on anything else: an upper bound for any scalar code;
* **vector throughput**: the same in the lane-parallel code's vector type (:func:`uar_pin.sim.lanes.default_lanes`
  doubles per vector).

Each is the best of a few runs of ~0.1 s (a busy host only ever slows a probe down; an upper bound takes the
fastest). From them: the fastest a step of ``n`` floating-point operations could
run on one core (``n / (scalar ops per cycle x clock)``), which bounds any scalar rollout, and the batched peak.
"""

from __future__ import annotations

import ctypes
import os

import numpy as np

__all__ = ["measure_peak", "PEAK_SOURCE"]

PEAK_SOURCE = r"""
/* uar-pin's machine-limit probe (uar_pin/jobs/peak.py). Compiled with the generated steps' flags. */
#include <time.h>
typedef double vdouble __attribute__((vector_size({width})));

static double now(void) {{ struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }}

/* n dependent integer additions of a register: one cycle each. The empty asms keep x in a register and the chain
   intact, and y opaque (an addition of a known constant is folded away at rename on some cores: seen, 2 per cycle). */
double uar_peak_clock(long long n) {{
    long long x = 0, y = 1;
    __asm__ volatile("" : "+r"(y));
    double t0 = now();
    for (long long i = 0; i < n; i += 4) {{
        x += y; __asm__ volatile("" : "+r"(x) : "r"(y));
        x += y; __asm__ volatile("" : "+r"(x) : "r"(y));
        x += y; __asm__ volatile("" : "+r"(x) : "r"(y));
        x += y; __asm__ volatile("" : "+r"(x) : "r"(y));
    }}
    double t = now() - t0;
    __asm__ volatile("" : : "r"(x));
    return t;
}}

/* 8 independent chains of multiplications (a = a * m) and 8 of additions (b = b + c) of type T, interleaved:
   the most separate (unfused) multiplies and adds per cycle the core sustains, nothing waiting on anything else
   (8 chains cover a multiplier's latency on two ports). Returns the seconds for n rounds (16 n operations on T);
   m and c keep every value normal and bounded over the rounds run. */
#define CHAINS(T, NAME, SPLAT)                                                                      \
double NAME(long long n, double m_, double c_) {{                                                   \
    T m = SPLAT(m_), c = SPLAT(c_);                                                                 \
    T a0 = SPLAT(1.0), a1 = SPLAT(1.1), a2 = SPLAT(1.2), a3 = SPLAT(1.3), a4 = SPLAT(1.4), a5 = SPLAT(1.5),  \
      a6 = SPLAT(1.6), a7 = SPLAT(1.7), b0 = SPLAT(0.0), b1 = SPLAT(0.1), b2 = SPLAT(0.2), b3 = SPLAT(0.3),  \
      b4 = SPLAT(0.4), b5 = SPLAT(0.5), b6 = SPLAT(0.6), b7 = SPLAT(0.7);                           \
    double t0 = now();                                                                              \
    for (long long i = 0; i < n; ++i) {{                                                            \
        a0 = a0 * m; b0 = b0 + c; a1 = a1 * m; b1 = b1 + c; a2 = a2 * m; b2 = b2 + c;               \
        a3 = a3 * m; b3 = b3 + c; a4 = a4 * m; b4 = b4 + c; a5 = a5 * m; b5 = b5 + c;               \
        a6 = a6 * m; b6 = b6 + c; a7 = a7 * m; b7 = b7 + c;                                         \
    }}                                                                                              \
    double t = now() - t0;                                                                          \
    T s = ((a0 + a1) + (a2 + a3)) + ((a4 + a5) + (a6 + a7)) + ((b0 + b1) + (b2 + b3))              \
        + ((b4 + b5) + (b6 + b7));                                                                  \
    volatile double sink = *(double*)&s; (void)sink;                                                \
    return t;                                                                                       \
}}
#define SPLAT_SCALAR(v) (v)
#define SPLAT_VECTOR(v) ((vdouble){{0}} + (v))
CHAINS(double, uar_peak_scalar, SPLAT_SCALAR)
CHAINS(vdouble, uar_peak_vector, SPLAT_VECTOR)
"""


def measure_peak(lanes: int | None = None, repeats: int = 5) -> dict:
    """The clock and the separate (unfused) multiply/add throughput of this machine, measured.

    Parameters
    ----------
    lanes : int, optional
        Doubles per vector (default :func:`uar_pin.sim.lanes.default_lanes`, the lane-parallel code's width).
    repeats : int
        Runs of each probe; the best is reported.

    Returns
    -------
    dict
        ``ghz`` (the measured clock of one busy core), ``scalar_flops_per_cycle``,
        ``vector_flops_per_cycle`` (double operations: vector instructions x lanes), ``lanes``, ``cores``,
        ``scalar_gflops_per_core`` and ``peak_gflops`` (all cores, vectors) -- for the unfused multiplies and adds
        the generated code is made of.
    """
    from ..sim.compile import DEFAULT_FLAGS, compile_source
    from ..sim.lanes import default_lanes

    lanes = int(lanes or default_lanes(np.float64))
    library = compile_source(PEAK_SOURCE.format(width=8 * lanes), f"uar_peak_probe{lanes}", flags=DEFAULT_FLAGS)
    lib = ctypes.CDLL(str(library))
    for name, args in (("uar_peak_clock", [ctypes.c_longlong]),
                       ("uar_peak_scalar", [ctypes.c_longlong, ctypes.c_double, ctypes.c_double]),
                       ("uar_peak_vector", [ctypes.c_longlong, ctypes.c_double, ctypes.c_double])):
        getattr(lib, name).argtypes = args
        getattr(lib, name).restype = ctypes.c_double
    n_clock, n_fp = 200_000_000, 4_000_000
    m, c = 0.9999999, 1e-7                               # a falls by e^-0.4, b rises by 0.4: normal, bounded
    clock, scalar, vector = [], [], []
    lib.uar_peak_clock(n_clock // 10)                    # wake the core to its running clock
    for _ in range(repeats):
        clock.append(n_clock / lib.uar_peak_clock(n_clock) / 1e9)
        scalar.append(16 * n_fp / lib.uar_peak_scalar(n_fp, m, c) / 1e9)
        vector.append(16 * n_fp * lanes / lib.uar_peak_vector(n_fp, m, c) / 1e9)
    # the best of the runs: another job on the core can only slow a probe down, and a bound must not be low
    ghz = max(clock)
    scalar_gflops, vector_gflops = max(scalar), max(vector)
    cores = os.cpu_count() or 1
    return {"ghz": ghz, "lanes": lanes, "cores": cores,
            "scalar_flops_per_cycle": scalar_gflops / ghz, "vector_flops_per_cycle": vector_gflops / ghz,
            "scalar_gflops_per_core": scalar_gflops, "peak_gflops": cores * vector_gflops}
