"""The embedded library under random input: 10^6 ticks per build, never a non-finite or out-of-limit command.

A seeded C driver (compiled with the generated library, double and float, LADRC and PID) feeds
``uar_ctrl_step`` measurements, references, the horizontal flag and dt drawn per entry from: the nominal
value plus small noise, a huge finite value (1e30, or FLT_MAX in float), NaN, +inf or -inf; dt also
0, negative, or off the tick. After every tick it checks that every thrust command is finite and within the
rotors' limits, every joint torque finite and within +-effort, and that the status names each fault present
in that tick's inputs (measurement, reference, horizontal, dt) -- and no input fault that was not there.
"""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

import uar_pin
from uar_pin.export.embedded import write_embedded

TICKS = 1_000_000
DRIVER = r"""
#include <math.h>
#include <stdio.h>
#include <stdint.h>
#include <float.h>
#include "uar_ctrl.h"

static uint64_t state = SEED;
static double uniform(void) {                    /* xorshift64*: seeded, the same on every machine */
    state ^= state >> 12; state ^= state << 25; state ^= state >> 27;
    return (double)((state * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0);
}
static int kind_of(double p_bad) { double u = uniform(); return u < p_bad ? 1 + (int)(uniform() * 4.0) : 0; }
static uar_real value(int kind, double nominal, int *bad) {
    switch (kind) {
    case 1: return (uar_real)(uniform() < 0.5 ? HUGE_FINITE : -HUGE_FINITE);   /* finite, not a fault */
    case 2: *bad = 1; return (uar_real)NAN;
    case 3: *bad = 1; return (uar_real)INFINITY;
    case 4: *bad = 1; return (uar_real)-INFINITY;
    default: return (uar_real)(nominal + 0.05 * (uniform() - 0.5));
    }
}

int main(void) {
    static uar_ctrl_t ctx;
    const double y0[UAR_CTRL_NY] = Y0;
    const double fmin[UAR_CTRL_NTHRUST] = FMIN, fmax[UAR_CTRL_NTHRUST] = FMAX, effort[UAR_CTRL_NTORQUE] = EFFORT;
    uar_real y[UAR_CTRL_NY], r[UAR_CTRL_NR], thrust[UAR_CTRL_NTHRUST], torque[UAR_CTRL_NTORQUE], h, dt, yi[UAR_CTRL_NY];
    long k, violations = 0, faults = 0, numeric = 0;
    int i;
    for (i = 0; i < UAR_CTRL_NY; ++i) yi[i] = (uar_real)y0[i];
    if (uar_ctrl_init(&ctx, yi) != 0u) { printf("INIT_FAILED\n"); return 1; }
    for (k = 0; k < TICKS; ++k) {
        int bad_y = 0, bad_r = 0, bad_h = 0, bad_dt = 0;
        unsigned status, expect;
        for (i = 0; i < UAR_CTRL_NY; ++i) y[i] = value(kind_of(0.002), y0[i], &bad_y);
        for (i = 0; i < UAR_CTRL_NR; ++i) r[i] = value(kind_of(0.001), i < UAR_CTRL_NY ? y0[i] : 0.0, &bad_r);
        h = value(kind_of(0.001), 1.0, &bad_h);
        {   double u = uniform();
            if (u < 0.002) { dt = (uar_real)NAN; bad_dt = 1; }
            else if (u < 0.004) { dt = (uar_real)(-UAR_CTRL_DT); bad_dt = 1; }
            else if (u < 0.006) { dt = (uar_real)0; bad_dt = 1; }
            else if (u < 0.008) { dt = (uar_real)(UAR_CTRL_DT * 1.5); bad_dt = 1; }
            else if (u < 0.009) { dt = (uar_real)INFINITY; bad_dt = 1; }
            else dt = (uar_real)(UAR_CTRL_DT * (1.0 + 0.02 * (uniform() - 0.5)));
        }
        status = uar_ctrl_step(&ctx, y, r, h, dt, thrust, torque, 0);
        expect = (bad_y ? UAR_CTRL_FAULT_MEASUREMENT : 0u) | (bad_r ? UAR_CTRL_FAULT_REFERENCE : 0u)
               | (bad_h ? UAR_CTRL_FAULT_HORIZONTAL : 0u) | (bad_dt ? UAR_CTRL_FAULT_DT : 0u);
        const unsigned inputs = UAR_CTRL_FAULT_MEASUREMENT | UAR_CTRL_FAULT_REFERENCE | UAR_CTRL_FAULT_HORIZONTAL
                              | UAR_CTRL_FAULT_DT;
        if ((status & inputs) != expect) {
            if (violations++ < 5) printf("STATUS tick %ld status %04x expected input faults %04x\n", k, status, expect);
        }
        if (status & UAR_CTRL_FAULT_MASK) faults++;
        if (status & UAR_CTRL_FAULT_NUMERIC) numeric++;
        for (i = 0; i < UAR_CTRL_NTHRUST; ++i)
            if (!isfinite((double)thrust[i]) || thrust[i] < fmin[i] - 1e-4 || thrust[i] > fmax[i] + 1e-4) {
                if (violations++ < 5) printf("THRUST tick %ld rotor %d %g\n", k, i, (double)thrust[i]);
            }
        for (i = 0; i < UAR_CTRL_NTORQUE; ++i)
            if (!isfinite((double)torque[i]) || fabs((double)torque[i]) > effort[i] + 1e-4) {
                if (violations++ < 5) printf("TORQUE tick %ld joint %d %g\n", k, i, (double)torque[i]);
            }
    }
    printf("RESULT %ld FAULTS %ld NUMERIC %ld VIOLATIONS %ld\n", (long)TICKS, faults, numeric, violations);
    return violations != 0;
}
"""

ERRORS: dict = {}


def _c_array(values) -> str:
    return "{" + ", ".join(repr(float(v)) for v in values) + "}"


@pytest.mark.parametrize("kind,precision", [("ladrc", "double"), ("ladrc", "float"), ("pid", "double"),
                                            ("pid", "float")])
def test_a_million_random_ticks_never_give_a_bad_command(kind, precision, tmp_path):
    robot = uar_pin.load_robot()
    out = tmp_path / "lib"
    write_embedded(out, robot=robot, kind=kind, precision=precision)
    y0 = np.zeros(len(robot.channels))
    y0[2] = 1.0
    huge = "3.0e38" if precision == "float" else "1.0e30"
    seeds = {("ladrc", "double"): 1, ("ladrc", "float"): 2, ("pid", "double"): 3, ("pid", "float"): 4}
    defines = {"SEED": f"{0x9E3779B97F4A7C15 + seeds[(kind, precision)]}ULL", "TICKS": str(TICKS),
               "Y0": _c_array(y0), "FMIN": _c_array(robot.rotors.thrust_min), "FMAX": _c_array(robot.rotors.thrust_max),
               "EFFORT": _c_array(robot.joints.effort), "HUGE_FINITE": huge}
    (out / "fuzz.c").write_text(DRIVER)
    exe = tmp_path / "fuzz"
    cc = shutil.which("gcc") or "cc"
    files = [str(out / f) for f in ("fuzz.c", "uar_ctrl.c", "uar_ctrl_casadi.c", "uar_ctrl_gains.c")]
    flags = [f"-D{name}={text}" for name, text in defines.items()]
    subprocess.run([cc, "-std=c99", "-O2", "-ffp-contract=off", f"-I{out}", *flags, "-o", str(exe), *files, "-lm"],
                   check=True, capture_output=True, text=True)
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=300)
    last = run.stdout.strip().splitlines()[-1]
    assert run.returncode == 0, run.stdout[-2000:]
    ticks, faults = int(last.split()[1]), int(last.split()[3])
    assert ticks == TICKS and faults > 0.01 * TICKS          # the faults were really exercised
    ERRORS[f"embedded {kind} {precision}: random ticks run (none out of limits)"] = float(ticks)
