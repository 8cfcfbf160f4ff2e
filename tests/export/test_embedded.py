"""The embedded build of the controller: the C library equals the Python controller, on the host and on Cortex-M.

A busy closed-loop run (position steps, Table 4's arm moves, a roll torque disturbance, measurement and input
noise, the position loop switched off at the end) is recorded with :class:`ClosedLoop`; the Python controller
(``cascade.step``, CasADi) is evaluated again over the recorded measurements, references and horizontal flags
to give the reference outputs; ``uar_pin.export.embedded.write_trace`` writes the run as C data and the
package's harness (``uar_pin/export/embedded/harness/harness.c``, copied out of the package data with
``copy_harness``) replays it through the generated library.

* **double** (host, and Cortex-M7 under QEMU): relative 1e-9 as ``assert_rel`` (measured: 0 on the host; the
  target differs from the host only where newlib's sin/cos/tan differ from glibc's in the last bit).
* **float** (host, and Cortex-M4F under QEMU, LADRC): the bound is derived, not tuned. ``RoundingModel`` runs
  the very operation sequence CasADi writes as C with discrete stochastic arithmetic at float32 (the CESTAC
  method): every value a float32, every inexact operation rounded up or down at random (error up to 1 ulp,
  twice round-to-nearest's), exact ones exact; inputs and gains rounded to float as the build receives them.
  Directions drawn afresh every tick give the spread of uncorrelated rounding; directions drawn once per run
  (the same rounding at every tick) are the worst case for accumulation -- and the error does accumulate: it
  is dominated by the observers' disturbance estimates ``z3`` (arm channels: gain ``(1 - beta)^3 / h^2 =
  4.4e3 s^-2`` on the innovation's rounding error), whose LADRC loop has a pole at 1, so a rounding error that
  repeats grows linearly over the trace. The bound per output group is the largest error of the coherent runs
  (an amplification of some 3e3 to 3e4 u, u = 2^-24); the float build must lie below it, and above a tenth of
  the smallest uncorrelated run (it does compute in float).
* **PID in float** is not the Python PID: its anti-windup dead band (1e-9) is below float resolution, so the
  integrators freeze on rounding noise (the model reproduces the 25 % thrust departure; a dead band of 1e-3
  brings it back to 1e-5). ``write_embedded`` warns; the PID is verified in double.
* **faults**: a faulty call injected every 37 ticks is rejected without touching state or outputs, so the
  replay with faults prints exactly the lines of the clean replay.

The numbers (errors, bounds, flash/RAM, instructions per tick) go to ``build/embedded-test/embedded_report.json``
and to the terminal.
"""

from __future__ import annotations

import functools
import json
import os
import re
import shutil
import subprocess
import time
from collections import defaultdict
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import uar_pin
from uar_pin.sim.closedloop import ClosedLoop, W_INDEX
from uar_pin.control import GainsError, default_gains
from uar_pin.control.cascade import Cascade, CascadeOptions
from uar_pin.export.embedded import (CASE_SHIFT, STATUS_BITS, TARGETS, copy_harness, embedded_functions,
                                     rounding_ensemble, write_embedded, write_trace)
from uar_pin.sim.plant import NX
from uar_pin.scenario.trajectory import table4_joint_references

from conftest import REPO, assert_rel

ERRORS: dict[str, float] = {}
REPORT: dict = {}
BUILD = Path(os.environ.get("UAR_EMBEDDED_BUILD", REPO / "build" / "embedded-test"))
N_TICKS = 3000
GROUPS = {"thrust": slice(0, 6), "torque": slice(6, 8), "observer": slice(8, 32)}
MACHINES = {"cortex-m7": ("mps2-an500", "double"), "cortex-m4f": ("mps2-an386", "float")}
QEMU_TIMEOUT = 120
FAULT_MASK = 0xFF
HINT = "install it with `bash .ci/install-debian-packages.sh` (apt-get, as CI does)"


def _run(cmd, timeout=300, **kw):
    run = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout, **kw)
    assert run.returncode == 0, f"{' '.join(map(str, cmd))} failed ({run.returncode}):\n{run.stdout[-3000:]}\n" \
                                f"{run.stderr[-3000:]}"
    return run


def _tool(name):
    path = shutil.which(name)
    if path is None:
        pytest.fail(f"{name} not found: {HINT}")
    return path


# ---------------------------------------------------------------------------------------------------------------
# the recorded run and the Python controller's outputs


@functools.lru_cache(maxsize=None)
def scenario(kind: str) -> dict:
    robot = uar_pin.load_robot()
    loop = ClosedLoop(robot, kind)
    gains = default_gains(robot, kind)
    n, dt = N_TICKS, loop.dt
    rng = np.random.default_rng(20261213)
    t = np.arange(n) * dt
    ref = np.tile([0, 0, 1.0, 0, 0, 0, 0, 0], (n, 1))
    ref[t >= 0.2, 0] = 0.5                     # position steps
    ref[t >= 0.9, 1] = -0.4
    ref[t >= 1.5, 2] = 1.6
    ref[t >= 2.2, 3] = 0.3                     # yaw step
    ref[:, 6:8] = table4_joint_references(5.0 + t * (22.0 / 3.0))     # Table 4's arm moves, 22 s in 3 s
    rate = np.gradient(ref, dt, axis=0)
    rate[:, :6] = 0.0                          # steps: no feed-forward; the arm's cubic: its rate, acceleration
    signals = {"reference": ref}
    if "reference_rate" in W_INDEX:
        signals.update(reference_rate=rate, reference_accel=np.gradient(rate, dt, axis=0))
    tau = np.zeros((n, 8))
    tau[(t >= 0.6) & (t < 1.8), 5] = 0.5       # roll torque disturbance, N m
    W = loop.inputs(n, **signals, tau_D=tau, measurement_noise=rng.normal(0, 1e-3, (n, 8)),
                    input_noise=rng.normal(0, 0.02, (n, 6)), horizontal=np.where(t >= 2.5, 0.0, 1.0))
    res = loop.run(loop.initial_state(gains), W, gains)
    assert not res.diverged, res.message()
    cascade, p = loop.cascade, loop.parameters(gains)
    Y = res.q[:n] + W[:, W_INDEX["measurement_noise"]]
    names = [k for k in ("reference", "reference_rate", "reference_accel") if k in W_INDEX]
    R = np.hstack([W[:, W_INDEX[k]] for k in names])
    assert R.shape[1] == cascade.step.size1_in(2), "the closed loop's references are not the step's r input"
    H = W[:, W_INDEX["horizontal"]].ravel()
    y0 = res.q[0]
    xc = res.xc[0].copy()
    out = np.empty((n, 33))
    nc = cascade.n_state
    for k in range(n):   # the Python controller (CasADi's evaluation of cascade.step) on the recorded inputs
        xn, f, tq, sat = cascade.step(xc, Y[k], R[k], H[k], p)
        xc = np.asarray(xn).ravel()
        out[k] = np.concatenate([[float(sat)], np.asarray(f).ravel(), np.asarray(tq).ravel(), xc[cascade.index["obs"]]])
        if k % 500 == 0:
            assert_rel(xc, res.x[k + 1, NX:NX + nc], rtol=1e-9, what=f"closed loop vs Python, tick {k}")
    DT = dt * (1.0 + 0.05 * np.sin(0.37 * np.arange(n)))      # timer jitter, inside the accepted +-10 %
    trace_dir = BUILD / f"trace-{kind}"
    write_trace(trace_dir, y0, Y, R, H, DT)
    return {"kind": kind, "cascade": cascade, "p": p, "gains": gains, "y0": y0, "Y": Y, "R": R, "H": H,
            "reference": out, "trace": trace_dir, "saturated_ticks": int(out[:, 0].sum())}


@functools.lru_cache(maxsize=None)
def library(kind: str, precision: str) -> Path:
    out = BUILD / f"{kind}-{precision}"
    if out.exists():
        shutil.rmtree(out)
    write_embedded(out, kind=kind, precision=precision)
    return out


@functools.lru_cache(maxsize=None)
def harness(kind: str, precision: str, target: str = "host", sanitize: bool = False) -> Path:
    """Build the library and the harness once per session (make -f harness.mk, copied from the package data)."""
    lib = library(kind, precision)
    out = lib / (f"harness-{target}" + ("-san" if sanitize else ""))
    makefile = copy_harness(out / "src")
    args = ["make", "-s", "-j2", "-f", makefile, f"LIB={lib}", f"TRACE={scenario(kind)['trace']}",
            f"OUT={out}", f"TARGET={target}"]
    if target == "host":
        args.append(f"HOSTCC={shutil.which('gcc') or 'cc'}")
    else:
        _tool("arm-none-eabi-gcc")
        args.append(f"ARCH={TARGETS[target]}")
    if sanitize:
        args.append("SANITIZE=1")
    _run(args)
    return out


def parse(text: str, precision: str):
    """Harness lines -> (status (n,), outputs (n, 32) as float64); checks the end marker."""
    assert "UAR_HARNESS_END 0" in text, f"the harness did not end cleanly:\n{text[-2000:]}"
    rows = [ln.split() for ln in text.splitlines() if ln and ln[0] in "0123456789abcdef" and " " in ln]
    status = np.array([int(r[0], 16) for r in rows])
    utype, ftype = (np.uint64, np.float64) if precision == "double" else (np.uint32, np.float32)
    bits = np.array([[int(x, 16) for x in r[1:]] for r in rows], dtype=utype)
    return status, bits.view(ftype).astype(float)


def run_host(exe: Path, mode: str, env=None) -> str:
    run = _run([exe, mode], timeout=120, env=env)
    assert "runtime error" not in run.stderr and "ERROR: AddressSanitizer" not in run.stderr, run.stderr[-3000:]
    return run.stdout


def run_qemu(elf: Path, machine: str, *args: str) -> subprocess.CompletedProcess:
    """Run ``elf`` under QEMU with semihosting; its stdout is captured through a file.

    (QEMU writes the semihosting ":tt" stream straight to its own stdout; with -nographic that descriptor is
    non-blocking, and a pipe that fills up loses output -- a regular file, and no -nographic, cannot.)
    """
    qemu = _tool("qemu-system-arm")
    cfg = ",".join(["enable=on", "target=native", "arg=harness", *[f"arg={a}" for a in args]])
    cmd = [qemu, "-M", machine, "-display", "none", "-monitor", "none", "-serial", "none",
           "-semihosting-config", cfg, "-kernel", str(elf)]
    log = elf.parent / f"qemu-{'-'.join(args) or 'run'}.out"
    try:
        with open(log, "w") as out:
            run = subprocess.run(cmd, stdout=out, stderr=subprocess.PIPE, text=True, timeout=QEMU_TIMEOUT)
    except subprocess.TimeoutExpired:
        pytest.fail(f"QEMU did not finish in {QEMU_TIMEOUT} s: {' '.join(cmd)}")
    return subprocess.CompletedProcess(cmd, run.returncode, log.read_text(), run.stderr)


def rel_errors(values: np.ndarray, expected: np.ndarray) -> dict[str, float]:
    """Per output group, ``max|a - b| / max(1, max|b|)`` (assert_rel's measure) over the whole trace."""
    return {g: float(np.max(np.abs(values[:, sl] - expected[:, sl]))) / max(1.0, float(np.max(np.abs(expected[:, sl]))))
            for g, sl in GROUPS.items()}


@functools.lru_cache(maxsize=None)
def float_bound(kind: str) -> dict:
    """The float32 error bound per output group from the stochastic-arithmetic runs (module docstring)."""
    s = scenario(kind)
    t0 = time.perf_counter()
    ens = rounding_ensemble(s["cascade"], s["p"], s["y0"], s["Y"], s["R"], s["H"], n_samples=16, n_coherent=16,
                            seed=7)
    ref = s["reference"][:, 1:]
    per = [rel_errors(e[:, 1:], ref) for e in ens]
    out = {"seconds": time.perf_counter() - t0}
    for g in GROUPS:
        ind = np.array([d[g] for d in per[:16]])
        coh = np.array([d[g] for d in per[16:]])
        out[g] = {"bound": float(coh.max()), "uncorrelated_min": float(ind.min()),
                  "uncorrelated_median": float(np.median(ind)), "uncorrelated_max": float(ind.max()),
                  "coherent_median": float(np.median(coh)), "amplification_u": float(coh.max() / 2.0 ** -24)}
    return out


def expected_cases(n: int, cascade: Cascade) -> np.ndarray:
    o = cascade.options
    k = np.arange(n) % o.position_divider
    return np.where(k == 0, 0, np.where(k % o.attitude_divider == 0, 1, 2))


@pytest.fixture(scope="session")
def emb():
    """The recorded runs, the generated libraries and the harness builds, each made once per test session
    (``scenario``, ``library``, ``harness``, ``float_bound`` are cached by their arguments)."""
    BUILD.mkdir(parents=True, exist_ok=True)
    return SimpleNamespace(scenario=scenario, library=library, harness=harness, float_bound=float_bound)


@pytest.fixture(scope="session", autouse=True)
def embedded_report(request):
    """Write the numbers to build/embedded-test/embedded_report.json and the terminal at the end of the session."""
    yield REPORT
    if not REPORT:
        return
    BUILD.mkdir(parents=True, exist_ok=True)
    path = BUILD / "embedded_report.json"
    path.write_text(json.dumps(REPORT, indent=2, sort_keys=True, default=float))
    tr = request.config.pluginmanager.get_plugin("terminalreporter")
    capture = request.config.pluginmanager.get_plugin("capturemanager")
    if tr is None or capture is None:
        return
    with capture.global_and_fixture_disabled():   # to the terminal, not into a captured teardown
        tr.write_line("")
        tr.write_line(f"embedded build, numbers in {path}:")
        for key in sorted(REPORT):
            if isinstance(REPORT[key], dict) and "summary" in REPORT[key]:
                tr.write_line(f"  {key:18s} {REPORT[key]['summary']}")


# ---------------------------------------------------------------------------------------------------------------
# generation


def test_generated_functions_are_the_cascades(rng):
    """The library's functions are cascade.cases and cascade.init renamed: same algorithm, same values."""
    cascade = Cascade.build(uar_pin.load_robot(), CascadeOptions(kind="ladrc"))
    fs = embedded_functions(cascade)
    originals = {"uar_ctrl_cg_position": cascade.cases[0], "uar_ctrl_cg_attitude": cascade.cases[1],
                 "uar_ctrl_cg_hold": cascade.cases[2], "uar_ctrl_cg_init": cascade.init}
    for name, f in originals.items():
        g = fs[name]
        assert g.n_instructions() == f.n_instructions() and g.sz_w() == f.sz_w()
        for _ in range(5):
            args = [rng.normal(size=f.size1_in(i)) for i in range(f.n_in())]
            for a, b in zip(f.call(args), g.call(args)):
                assert np.array_equal(np.asarray(a), np.asarray(b)), name


def test_write_embedded_files_and_errors(tmp_path):
    paths = write_embedded(tmp_path / "e", precision="float", kind="pid")
    assert {p.name for p in paths} == {"uar_ctrl.h", "uar_ctrl.c", "uar_ctrl_casadi.c", "uar_ctrl_casadi.h",
                                       "uar_ctrl_gains.c", "Makefile"}
    header = (tmp_path / "e" / "uar_ctrl.h").read_text()
    assert "typedef float uar_real;" in header and '#define UAR_CTRL_KIND "pid"' in header
    for name, bit in STATUS_BITS.items():
        assert f"#define UAR_CTRL_{name} 0x{bit:04x}u" in header
    gains_c = (tmp_path / "e" / "uar_ctrl_gains.c").read_text()
    assert "/* roll: kp, ki, kd, tf */" in gains_c
    code = (tmp_path / "e" / "uar_ctrl_casadi.c").read_text()
    assert "cosf(" in code and not re.search(r"(?<![\w.])cos\(", code.split("post-processed")[1])
    with pytest.raises(ValueError, match="precision"):
        write_embedded(tmp_path / "x", precision="half")
    with pytest.raises(GainsError):
        write_embedded(tmp_path / "x", kind="ladrc", gains=default_gains(uar_pin.load_robot(), "pid"))


@pytest.mark.parametrize("precision", ["double", "float"])
def test_library_is_strict_c99_without_heap_or_mutable_globals(emb, precision):
    """-std=c99 -pedantic -Wall -Wextra -Werror -Wvla (float: no double arithmetic left) on host and Cortex-M;
    no malloc/free, no .data/.bss, static stack frames only, no direct recursion."""
    lib = emb.library("ladrc", precision)
    flags = (lib / "Makefile").read_text()
    for flag in ("-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-Wvla"):
        assert flag in flags
    if precision == "float":
        assert "-Wfloat-conversion" in flags and "-Wdouble-promotion" in flags
    target = "cortex-m7" if precision == "double" else "cortex-m4f"
    out = emb.harness("ladrc", precision, target)
    objs = sorted((out / "lib").glob("*.o"))
    assert len(objs) == 3
    nm = _run([_tool("arm-none-eabi-nm"), *objs]).stdout
    undefined = {ln.split()[-1] for ln in nm.splitlines() if " U " in ln}
    libm = {"cos", "sin", "tan", "fmod"}
    allowed = {"memcpy", "memset", *(libm if precision == "double" else {f + "f" for f in libm}),
               "uar_ctrl_cg_position", "uar_ctrl_cg_attitude", "uar_ctrl_cg_hold", "uar_ctrl_cg_init",
               "uar_ctrl_config"}
    assert undefined <= allowed, f"unexpected external symbols: {sorted(undefined - allowed)}"
    assert not any(s.startswith("__aeabi_d") for s in undefined), "software double arithmetic in the float build"
    sizes = _run([_tool("arm-none-eabi-size"), *objs]).stdout.splitlines()[1:]
    for row in sizes:
        text, data, bss = (int(x) for x in row.split()[:3])
        assert data == 0 and bss == 0, f"mutable static data in {row.split()[-1]}"
    for su in (out / "lib").glob("*.su"):
        for ln in su.read_text().splitlines():
            assert ln.split()[-1] == "static", f"dynamic stack frame (VLA/alloca): {ln}"
    dump = _run([_tool("arm-none-eabi-objdump"), "-d", *objs]).stdout
    func = None
    for ln in dump.splitlines():
        m = re.match(r"^[0-9a-f]+ <(\w+)>:$", ln)
        if m:
            func = m.group(1)
        elif func and re.search(rf"\bbl\s+[0-9a-f]+ <{func}>", ln):
            pytest.fail(f"{func} calls itself")


# ---------------------------------------------------------------------------------------------------------------
# host


@pytest.mark.parametrize("kind", ["ladrc", "pid", "geometric"])
def test_host_double_equals_the_python_controller(emb, kind):
    s = emb.scenario(kind)
    status, values = parse(run_host(emb.harness(kind, "double") / "harness", "replay"), "double")
    ref = s["reference"]
    assert values.shape == (N_TICKS, 32)
    assert not np.any(status & FAULT_MASK)
    np.testing.assert_array_equal((status >> CASE_SHIFT) & 3, expected_cases(N_TICKS, s["cascade"]))
    np.testing.assert_array_equal((status & STATUS_BITS["SATURATED"]) > 0, ref[:, 0] > 0.5)
    errs = {g: assert_rel(values[:, sl], ref[:, 1:][:, sl], rtol=1e-9, what=f"{kind} double {g}")
            for g, sl in GROUPS.items()}
    for g, e in errs.items():
        ERRORS[f"embedded {kind} host double {g}: C vs Python"] = e
    REPORT[f"host-{kind}-double"] = {"max_rel_error": errs, "saturated_ticks": s["saturated_ticks"],
                                     "summary": "max rel. error vs Python " + ", ".join(f"{g} {e:.1e}" for g, e in
                                                                                          errs.items())}


@pytest.mark.parametrize("kind", ["ladrc", "pid", "geometric"])
def test_host_float_within_the_derived_bound(emb, kind):
    s = emb.scenario(kind)
    status, values = parse(run_host(emb.harness(kind, "float") / "harness", "replay"), "float")
    assert not np.any(status & FAULT_MASK)
    errs = rel_errors(values, s["reference"][:, 1:])
    model = emb.float_bound(kind)
    for g, e in errs.items():
        b = model[g]
        ERRORS[f"embedded {kind} host float {g}: C vs Python"] = e
        assert e <= b["bound"], (f"{kind} float {g}: relative error {e:.3e} above the derived bound {b['bound']:.3e} "
                                 f"(uncorrelated ensemble {b['uncorrelated_min']:.2e}..{b['uncorrelated_max']:.2e})")
        # a float build is off the double reference by at least one float ulp somewhere (the double build: by
        # exactly 0, test_host_double_equals_the_python_controller); the ensemble's minimum is no lower bound --
        # well-damped loops average rounding out (PID thrust: 1.1e-5 measured against an ensemble minimum of 4e-4)
        assert e >= np.finfo(np.float32).eps, f"{kind} float {g}: error {e:.1e}: is this build really float?"
    mismatch = int(np.sum(((status & STATUS_BITS["SATURATED"]) > 0) != (s["reference"][:, 0] > 0.5)))
    REPORT[f"host-{kind}-float"] = {
        "max_rel_error": errs, "bound": {g: model[g]["bound"] for g in GROUPS}, "model": model,
        "saturated_flag_mismatches": mismatch,
        "summary": "max rel. error vs Python " + ", ".join(f"{g} {errs[g]:.1e} (bound {model[g]['bound']:.1e})"
                                                           for g in GROUPS)}


@pytest.mark.parametrize("precision", ["double", "float"])
def test_faults_never_reach_the_outputs(emb, precision):
    """NaN/inf y, r, horizontal and bad dt (every 37 ticks), an overflowing update, a failed init, NULL: rejected
    with the right bit, state and outputs untouched, so the output equals the clean replay line for line."""
    exe = emb.harness("ladrc", precision) / "harness"
    clean = run_host(exe, "replay")
    faulty = run_host(exe, "faults")
    m = re.search(r"FAULTS injected=(\d+) overflow=(\d+) violations=(\d+)", faulty)
    assert m and int(m.group(1)) >= 80 and m.group(2) == "1" and m.group(3) == "0", faulty[-2000:]
    strip = lambda text: [ln for ln in text.splitlines() if not ln.startswith(("UAR_HARNESS", "FAULTS"))]  # noqa
    assert strip(faulty) == strip(clean)


@pytest.mark.parametrize("precision", ["double", "float"])
def test_clean_under_address_and_undefined_behaviour_sanitizers(emb, precision):
    exe = emb.harness("ladrc", precision, sanitize=True) / "harness"
    env = {**os.environ, "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=1", "UBSAN_OPTIONS": "halt_on_error=1"}
    plain = emb.harness("ladrc", precision) / "harness"
    for mode in ("replay", "faults"):
        assert run_host(exe, mode, env=env) == run_host(plain, mode)


# ---------------------------------------------------------------------------------------------------------------
# Cortex-M under QEMU


def count_instructions(elf: Path, machine: str, n: int, workdir: Path):
    """Instructions QEMU executes for ``harness bench n``: total, and per call of uar_ctrl_step with its callees.

    QEMU 7.2 emulates no DWT cycle counter (its registers read 0), so the count comes from QEMU's execution
    trace: ``-singlestep`` makes every translation block one instruction and ``-d exec,nochain`` logs each
    executed block with the symbol it belongs to; a call is the run of lines from the first ``uar_ctrl_step``
    line to the return into the harness (``bench``/``main``/``load``).
    """
    qemu = _tool("qemu-system-arm")
    fifo = workdir / f"exec-{machine}-{n}.fifo"
    if fifo.exists():
        fifo.unlink()
    os.mkfifo(fifo)
    cmd = [qemu, "-M", machine, "-display", "none", "-monitor", "none", "-serial", "none", "-singlestep",
           "-d", "exec,nochain", "-D", str(fifo),
           "-semihosting-config", f"enable=on,target=native,arg=harness,arg=bench,arg={n}", "-kernel", str(elf)]
    out_path = workdir / f"qemu-bench-{n}.out"
    out_file = open(out_path, "w")
    proc = subprocess.Popen(cmd, stdout=out_file, stderr=subprocess.PIPE, text=True)
    cases = {"uar_ctrl_cg_position": "position", "uar_ctrl_cg_attitude": "attitude", "uar_ctrl_cg_hold": "hold"}
    total, calls, inside, count, case = 0, [], False, 0, None
    try:
        with open(fifo, "rb") as log:
            rest = b""
            while chunk := log.read(1 << 20):
                lines = (rest + chunk).split(b"\n")
                rest = lines.pop()
                for line in lines:
                    if not line.startswith(b"Trace"):
                        continue
                    total += 1
                    sym = line.rsplit(b" ", 1)[-1].decode()
                    if not inside:
                        if sym == "uar_ctrl_step":
                            inside, count, case = True, 1, None
                    elif sym in ("bench", "main", "load"):
                        calls.append((case, count))
                        inside = False
                    else:
                        count += 1
                        case = cases.get(sym, case)
        _, err = proc.communicate(timeout=QEMU_TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
        out_file.close()
        fifo.unlink()
    out = out_path.read_text()
    assert proc.returncode == 0 and f"BENCH n={n}" in out, out + err
    return total, calls


@pytest.mark.parametrize("target,kind", [("cortex-m7", "ladrc"), ("cortex-m4f", "ladrc"), ("cortex-m7", "geometric"),
                                         ("cortex-m4f", "geometric")])
def test_cortex_m_under_qemu_equals_the_host(emb, target, kind):
    """M7 (mps2-an500) double and M4F (mps2-an386) float: replay and faults under QEMU, compared with the host
    build; flash/RAM from arm-none-eabi-size; instructions per tick from QEMU's execution trace. LADRC and the
    geometric SE(3) kind on both (the geometric float build: measured 4.5e-7 against the host, below its derived
    bound)."""
    machine, precision = MACHINES[target]
    s = emb.scenario(kind)
    out = emb.harness(kind, precision, target)
    elf, minimal = out / "harness.elf", out / "minimal.elf"

    run = run_qemu(elf, machine, "replay")
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr
    status_t, values_t = parse(run.stdout, precision)
    status_h, values_h = parse(run_host(emb.harness(kind, precision) / "harness", "replay"), precision)
    np.testing.assert_array_equal(status_t, status_h)
    ref = s["reference"][:, 1:]
    vs_host, vs_python = rel_errors(values_t, values_h), rel_errors(values_t, ref)
    if precision == "double":
        for g, sl in GROUPS.items():
            assert_rel(values_t[:, sl], values_h[:, sl], rtol=1e-12, what=f"{target} vs host {g}")
            assert_rel(values_t[:, sl], ref[:, sl], rtol=1e-9, what=f"{target} vs Python {g}")
    else:
        model = emb.float_bound(kind)
        for g in GROUPS:
            assert vs_host[g] <= model[g]["bound"], f"{target} vs host float {g}: {vs_host[g]:.2e}"
            assert vs_python[g] <= model[g]["bound"], f"{target} vs Python {g}: {vs_python[g]:.2e}"
    for g in GROUPS:
        ERRORS[f"embedded {target} {kind} {precision} {g}: target vs host"] = vs_host[g]
    bitwise = float(np.mean(values_t == values_h))
    differs = np.flatnonzero(np.any(values_t != values_h, axis=1))

    run = run_qemu(elf, machine, "faults")
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr
    assert re.search(r"FAULTS injected=\d+ overflow=1 violations=0", run.stdout), run.stdout[-2000:]
    keep = lambda t: [ln for ln in t.splitlines() if not ln.startswith(("UAR_HARNESS", "FAULTS"))]  # noqa: E731
    replay_lines = run_qemu(elf, machine, "replay").stdout
    assert keep(run.stdout) == keep(replay_lines)

    run = run_qemu(minimal, machine)     # the footprint program: 20 hover ticks, exit status = fault bits
    assert run.returncode == 0, f"minimal.elf exit status {run.returncode}: {run.stdout}{run.stderr}"

    # sizes: the library (flash = text incl. constants; RAM = data + bss, must be 0), the footprint program
    size = _tool("arm-none-eabi-size")
    rows = _run([size, *sorted((out / "lib").glob("*.o"))]).stdout.splitlines()[1:]
    lib_text = sum(int(r.split()[0]) for r in rows)
    lib_ram = sum(int(r.split()[1]) + int(r.split()[2]) for r in rows)

    def elf_size(path):
        t, d, b = (int(x) for x in _run([size, path]).stdout.splitlines()[1].split()[:3])
        return {"flash": t + d, "ram": d + b, "text": t, "data": d, "bss": b}

    su = {}
    for f in (out / "lib").glob("*.su"):
        for ln in f.read_text().splitlines():
            parts = ln.split()
            su[parts[0].split(":")[-1]] = int(parts[1])
    stack = su["uar_ctrl_step"] + max(su[f"uar_ctrl_cg_{c}"] for c in ("position", "attitude", "hold"))
    ctx_size = int(re.search(r"sizeof\(uar_ctrl_t\)=(\d+)", replay_lines).group(1))

    # instructions per tick: per call from the execution trace (200 ticks), and the N vs 2N difference
    t0 = time.perf_counter()
    total_n, _ = count_instructions(elf, machine, 100, out)
    total_2n, calls = count_instructions(elf, machine, 200, out)
    seconds = time.perf_counter() - t0
    assert len(calls) == 200
    per_case = defaultdict(list)
    for case, count in calls:
        per_case[case].append(count)
    assert set(per_case) == {"position", "attitude", "hold"}
    mean_call = float(np.mean([c for _, c in calls]))
    per_tick_diff = (total_2n - total_n) / 100.0
    # what the difference adds is the harness loop: loading a tick of the trace (on the M4F: 33 double -> float
    # conversions in software) and the call
    assert 0 <= per_tick_diff - mean_call < 1000, (per_tick_diff, mean_call)

    REPORT[f"{target}-{precision}" + ("" if kind == "ladrc" else f"-{kind}")] = {
        "machine": machine, "qemu": _run([_tool("qemu-system-arm"), "--version"]).stdout.split("\n")[0],
        "compiler": _run([_tool("arm-none-eabi-gcc"), "--version"]).stdout.split("\n")[0],
        "cflags": TARGETS[target] + " -O2 -ffp-contract=off", "max_rel_error_vs_host": vs_host,
        "max_rel_error_vs_python": vs_python, "bitwise_equal_fraction": bitwise,
        "first_tick_differing_from_host": int(differs[0]) if differs.size else None,
        "library_flash_bytes": lib_text, "library_static_ram_bytes": lib_ram, "sizeof_uar_ctrl_t": ctx_size,
        "stack_bytes_step_excluding_libm": stack, "minimal_elf": elf_size(minimal), "harness_elf": elf_size(elf),
        "instructions_per_tick": {
            "mean_over_200_ticks": mean_call,
            **{c: {"min": min(v), "max": max(v), "calls": len(v)} for c, v in sorted(per_case.items())},
            "difference_200_minus_100_ticks_per_tick": per_tick_diff,
            "method": "qemu -singlestep -d exec,nochain: executed instructions of uar_ctrl_step and its callees "
                      "(libm included) per call; the difference includes the harness loop"},
        "count_seconds": seconds,
        "summary": (f"{precision}: vs host {max(vs_host.values()):.1e} (bitwise {100 * bitwise:.2f} %), "
                    f"lib flash {lib_text} B, static RAM {lib_ram} B, ctx {ctx_size} B, stack {stack} B + libm, "
                    f"minimal firmware {elf_size(minimal)['flash']} B flash; instructions/tick mean {mean_call:.0f} "
                    f"(position {max(per_case['position'])}, attitude {max(per_case['attitude'])}, "
                    f"hold {max(per_case['hold'])})"),
    }
