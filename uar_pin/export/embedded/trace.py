"""Trace replay on a target: a recorded closed-loop run written as C data, and the harness that replays it.

:func:`write_trace` writes a run (measurements, references, horizontal flags, tick lengths) as
``uar_trace.h`` / ``uar_trace.c``; the harness -- package data in ``harness/``, found with
:mod:`importlib.resources` (:data:`HARNESS_DIR`, :func:`copy_harness`) -- replays it through a library
written by :func:`uar_pin.export.embedded.write_embedded`, on the host or on Cortex-M under QEMU:

=================  ==========================================================================================
``harness.c``      replays the trace: ``replay``, ``faults``, ``bench N``, ``null N``; one line per tick
                   (status, outputs as hex bit patterns)
``harness.mk``     ``make -f harness.mk LIB=... TRACE=... OUT=... [TARGET=host|cortex-m7|cortex-m4f]
                   [SANITIZE=1]``: builds the library and the harness
``startup.c``      bare-metal start-up: vector table, FPU enable, ``.data``/``.bss``, semihosting argv, exit
``mps2.ld``        memory map of QEMU's ``mps2-an500`` (Cortex-M7) / ``mps2-an386`` (Cortex-M4F)
``minimal.c``      the controller alone (no stdio, no trace): the firmware footprint
=================  ==========================================================================================
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["write_trace", "HARNESS_DIR", "HARNESS_FILES", "copy_harness"]

HARNESS_FILES = ("harness.c", "harness.mk", "startup.c", "mps2.ld", "minimal.c")
# the harness folder of the installed package (a pathlib.Path for any installation unpacked on disk, as pip
# makes it; copy_harness works for every loader)
HARNESS_DIR = resources.files(__package__).joinpath("harness")


def copy_harness(out_dir: str | Path) -> Path:
    """Copy the harness files (:data:`HARNESS_FILES`) from the package's data to ``out_dir`` (created).

    Returns
    -------
    Path
        ``out_dir / "harness.mk"``: run ``make -f`` on it (it finds its sources next to itself).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in HARNESS_FILES:
        (out / name).write_bytes(HARNESS_DIR.joinpath(name).read_bytes())
    return out / "harness.mk"


def write_trace(out_dir: str | Path, y0, Y, R, H, DT) -> list[Path]:
    """Write ``uar_trace.h`` / ``uar_trace.c``: a recorded run for the harness (``harness.c``) to replay.

    Values are written as exact double literals (``repr``); the float harness rounds them to float, as a float
    flight stack would its sensor values.

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created).
    y0 : array_like (channels,)
        The measurement the controller is initialised at, the robot's channels in q's order (m, rad).
    Y : array_like (n, channels)
        The measurement of every tick (m, rad).
    R : array_like (n, nr)
        The step's ``r`` input of every tick: references and, with feed-forward, their rates and accelerations.
    H : array_like (n,)
        The horizontal flag of every tick (1: position loop on x and y, 0: altitude hold).
    DT : array_like (n,)
        The measured tick length of every tick, s.

    Returns
    -------
    list of Path
        ``uar_trace.h``, ``uar_trace.c``.

    Raises
    ------
    ValueError
        Shapes that do not match, or a non-finite entry.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    Y, R = np.asarray(Y, dtype=float), np.asarray(R, dtype=float)
    H, DT = np.asarray(H, dtype=float).ravel(), np.asarray(DT, dtype=float).ravel()
    n, nc = Y.shape[0], np.ravel(y0).size          # ticks; the robot's channels
    if R.ndim != 2 or Y.shape != (n, nc) or R.shape[0] != n or H.shape != (n,) or DT.shape != (n,):
        raise ValueError(f"trace shapes y0 ({nc},), Y {Y.shape}, R {R.shape}, H {H.shape}, DT {DT.shape}: expected "
                         f"(n, {nc}), (n, nr), (n,), (n,)")
    for name, a in (("y0", y0), ("Y", Y), ("R", R), ("H", H), ("DT", DT)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"trace {name} has a non-finite entry")
    r = lambda v: repr(float(v))  # noqa: E731
    rows = lambda A: ",\n".join("    {" + ", ".join(r(v) for v in row) + "}" for row in A)  # noqa: E731
    (out / "uar_trace.h").write_text(
        "/* a recorded closed-loop run for the harness; written by uar_pin.export.embedded.write_trace */\n"
        "#ifndef UAR_TRACE_H\n#define UAR_TRACE_H\n"
        f"#define UAR_TRACE_N {n}\n"
        f"#define UAR_TRACE_NR {R.shape[1]}\n"
        f"#define UAR_TRACE_NC {nc}\n"
        "extern const double uar_trace_y0[UAR_TRACE_NC];\n"
        "extern const double uar_trace_y[UAR_TRACE_N][UAR_TRACE_NC];\n"
        "extern const double uar_trace_r[UAR_TRACE_N][UAR_TRACE_NR];\n"
        "extern const double uar_trace_h[UAR_TRACE_N];\n"
        "extern const double uar_trace_dt[UAR_TRACE_N];\n"
        "#endif\n")
    (out / "uar_trace.c").write_text(
        '#include "uar_trace.h"\n'
        f"const double uar_trace_y0[UAR_TRACE_NC] = {{{', '.join(r(v) for v in np.ravel(y0))}}};\n"
        f"const double uar_trace_y[UAR_TRACE_N][UAR_TRACE_NC] = {{\n{rows(Y)}\n}};\n"
        f"const double uar_trace_r[UAR_TRACE_N][UAR_TRACE_NR] = {{\n{rows(R)}\n}};\n"
        f"const double uar_trace_h[UAR_TRACE_N] = {{{', '.join(r(v) for v in H)}}};\n"
        f"const double uar_trace_dt[UAR_TRACE_N] = {{{', '.join(r(v) for v in DT)}}};\n")
    return [out / "uar_trace.h", out / "uar_trace.c"]

