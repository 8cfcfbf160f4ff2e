"""The embedded controller library for robots other than the paper's: generated, built for the host and for
Cortex-M targets, and equal to the Python controller on a recorded closed-loop trace.

The library's sizes (channels, rotors, joints, the state and parameter vectors) come from the robot
(``uar_ctrl.h``'s ``UAR_CTRL_N*``). The host build is loaded with ctypes and driven tick by tick with the
measurements and references of a compiled closed-loop run (a step on every hub channel and the arm moving);
its commands equal the CasADi cascade's (``Cascade.step``) at a relative 1e-12.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess

import numpy as np
import pytest

import uar_pin
from conftest import REPO, assert_rel
from uar_pin.control.gains import default_gains
from uar_pin.export.embedded import write_embedded
from uar_pin.sim.closedloop import ClosedLoop
from uar_pin.sim.plant import PlantOptions

ROBOTS = ("quad_arm1", "x8_arm3", "hex_tilt_arm2", "cad_arm")
N_TICKS = 1500
ERRORS: dict = {}
SHIM = """#include <stddef.h>
#include "uar_ctrl.h"
size_t uar_ctrl_size(void) { return sizeof(uar_ctrl_t); }
"""


def _trace(robot, loop, gains):
    """Measurements, references (with rates and accelerations) and the horizontal flag of a closed-loop run."""
    n = N_TICKS
    x0 = loop.initial_state(gains)
    nc = len(robot.channels)
    ref = np.tile(x0[:nc], (n, 1))
    for k, c in enumerate(("x", "y", "z", "yaw")):
        ref[200 + 200 * k:, robot.channels.index(c)] += 0.2
    for k, c in enumerate(robot.loops["arm"]):
        ref[300 + 100 * k:, robot.channels.index(c)] += 0.15
    W = loop.inputs(n, reference=ref)
    res = loop.run(x0, W, gains)
    assert not res.diverged
    w = loop.w_index
    refs = np.hstack([W[:, w["reference"]], W[:, w["reference_rate"]], W[:, w["reference_accel"]]])
    return res.q[:n], refs, W[:, w["horizontal"]][:, 0], x0[:nc]


@pytest.mark.parametrize("name", ROBOTS)
def test_host_build_equals_the_python_controller(name, tmp_path):
    robot = uar_pin.load_robot(robot_file=REPO / "urdf" / f"{name}.toml")
    loop = ClosedLoop(robot, "ladrc", PlantOptions(dt=1e-3))
    gains = default_gains(robot, "ladrc")
    out = tmp_path / "lib"
    write_embedded(out, robot=robot, kind="ladrc", precision="double", gains=gains)
    header = (out / "uar_ctrl.h").read_text()
    nc, nr, nj = len(robot.channels), robot.rotors.count, robot.joints.count
    for key, value in (("NY", nc), ("NR", 3 * nc), ("NTHRUST", nr), ("NTORQUE", nj)):
        assert f"#define UAR_CTRL_{key} {value}\n" in header
    (out / "shim.c").write_text(SHIM)
    so = tmp_path / "libuar_ctrl.so"
    sources = [str(out / f) for f in ("uar_ctrl.c", "uar_ctrl_casadi.c", "uar_ctrl_gains.c", "shim.c")]
    cc = shutil.which("gcc") or "cc"
    subprocess.run([cc, "-std=c99", "-O2", "-ffp-contract=off", "-shared", "-fPIC", "-o", str(so), *sources, "-lm"],
                   check=True, capture_output=True, text=True)
    lib = ctypes.CDLL(str(so))
    lib.uar_ctrl_size.restype = ctypes.c_size_t
    ctx = ctypes.create_string_buffer(lib.uar_ctrl_size())
    dbl = ctypes.POINTER(ctypes.c_double)
    lib.uar_ctrl_init.argtypes = [ctypes.c_void_p, dbl]
    lib.uar_ctrl_step.argtypes = [ctypes.c_void_p, dbl, dbl, ctypes.c_double, ctypes.c_double, dbl, dbl, dbl]
    as_c = lambda a: np.ascontiguousarray(a, dtype=float).ctypes.data_as(dbl)  # noqa: E731

    Y, R, H, y0 = _trace(robot, loop, gains)
    assert lib.uar_ctrl_init(ctx, as_c(y0)) == 0
    cascade = loop.cascade
    p = cascade.parameters(gains)
    xc = cascade.initial_state(y0, gains)
    thrust, torque = np.zeros(nr), np.zeros(nj)
    C, P = [], []
    for k in range(N_TICKS):
        lib.uar_ctrl_step(ctx, as_c(Y[k]), as_c(R[k]), float(H[k]), loop.dt,
                          thrust.ctypes.data_as(dbl), torque.ctypes.data_as(dbl), None)
        xc_next, f, tau, _ = cascade.step(xc, Y[k], R[k], H[k], p)
        xc = np.asarray(xc_next).ravel()
        C.append(np.concatenate([thrust, torque]))
        P.append(np.concatenate([np.asarray(f).ravel(), np.asarray(tau).ravel()]))
    err = assert_rel(np.array(C), np.array(P), rtol=1e-12, what=f"{name}: embedded C vs Python")
    ERRORS[f"embedded {name}: host double vs the Python controller"] = err


@pytest.mark.parametrize("name,target,precision", [("x8_arm3", "cortex-m7", "double"),
                                                   ("cad_arm", "cortex-m4f", "float")])
def test_cortex_m_build(name, target, precision, tmp_path):
    """The library of another robot builds for a flight controller (the cross toolchain of the test set-up)."""
    robot = uar_pin.load_robot(robot_file=REPO / "urdf" / f"{name}.toml")
    out = tmp_path / "lib"
    write_embedded(out, robot=robot, kind="ladrc", precision=precision)
    run = subprocess.run(["make", "-s", "-C", str(out), f"TARGET={target}"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-2000:]
    assert (out / "build" / target / "libuar_ctrl.a").stat().st_size > 1000
