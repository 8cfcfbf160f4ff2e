"""The loop-update rule (``uar_pin.control.schedule``): its CasADi, NumPy and C forms agree, and its users use it.

For several divider pairs and every plant step over several periods of the position loop, the case index of
the counter is computed four ways -- the CasADi expression (symbolic, evaluated), NumPy, the C statements
compiled with gcc (in double and in float, with ``-std=c99 -pedantic -Wall -Wextra -Werror``) and the rule
stated from scratch here -- and must be equal (integers: exact). Then the cascade's step runs the case the
rule names and advances its counter as the rule expects, and the embedded library's ``uar_ctrl.c`` holds the
rule's C statements.
"""

from __future__ import annotations

import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest

import uar_pin
from uar_pin.control import GainsError, default_gains
from uar_pin.control.cascade import Cascade, CascadeOptions
from uar_pin.control.schedule import CASES, LoopSchedule
from uar_pin.export.embedded import write_embedded

# (attitude_divider, position_divider): the default, equal dividers, a divider of 1, odd ones
DIVIDERS = [(2, 10), (1, 1), (1, 4), (5, 5), (3, 12), (4, 8), (7, 21)]
N_PERIODS = 4


def _steps(s: LoopSchedule) -> np.ndarray:
    return np.arange(N_PERIODS * s.position_divider + 1)


def _stated(s: LoopSchedule, k: np.ndarray) -> np.ndarray:
    """The rule from its statement: position every position_divider steps, attitude every attitude_divider."""
    return np.where(k % s.position_divider == 0, 0, np.where(k % s.attitude_divider == 0, 1, 2))


def _c_program(schedules, real: str) -> tuple[str, str]:
    """(source, compiler): one C program that prints, per schedule, the C form's case of each of its counters."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        pytest.fail("no C compiler (gcc or cc) on PATH: the C form of the rule cannot be checked")
    funcs, calls = [], []
    for i, s in enumerate(schedules):
        body = s.case_index_c(counter="counter", result="which", real="UAR_R").replace("\n", "\n    ")
        funcs.append(f"static unsigned case_{i}({real} counter)\n{{\n    unsigned which;\n    {body}\n"
                     f"    return which;\n}}\n")
        counters = ", ".join(f"{c}" for c in s.counter(_steps(s)))
        calls.append(f"    {{\n        static const int c[] = {{{counters}}};\n"
                     f"        for (i = 0; i < (int)(sizeof c / sizeof c[0]); ++i) {{\n"
                     f"            printf(\"%u \", case_{i}(({real})c[i]));\n        }}\n"
                     f"        printf(\"\\n\");\n    }}\n")
    program = ("#include <stdio.h>\n"
               f"#define UAR_R(x) (({real})(x))\n" + "\n".join(funcs)
               + "int main(void)\n{\n    int i;\n" + "".join(calls) + "    return 0;\n}\n")
    return program, gcc


@pytest.mark.parametrize("real", ["double", "float"])
def test_casadi_numpy_and_c_forms_agree_on_every_counter(tmp_path, real):
    schedules = [LoopSchedule(a, p) for a, p in DIVIDERS]
    program, gcc = _c_program(schedules, real)
    src, exe = tmp_path / "rule.c", tmp_path / "rule"
    src.write_text(program)
    build = subprocess.run([gcc, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion",
                            "-O2", str(src), "-o", str(exe)], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr + program
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    c_rows = [np.array(line.split(), dtype=int) for line in run.stdout.splitlines()]
    assert len(c_rows) == len(schedules)

    c_sym = ca.SX.sym("counter")
    for s, c_form in zip(schedules, c_rows):
        k = _steps(s)
        counter = s.counter(k)
        assert np.array_equal(counter, k % s.position_divider)
        f = ca.Function("case_index", [c_sym], [s.case_index(c_sym)])   # the symbolic expression, evaluated
        casadi_sx = np.array([int(f(float(c))) for c in counter])
        casadi_dm = np.array([int(s.case_index(float(c))) for c in counter])   # numeric arguments
        numpy_form = s.case_index_numpy(counter)
        expected = _stated(s, k)
        what = f"dividers {s.attitude_divider}/{s.position_divider}"
        for name, got in (("CasADi SX", casadi_sx), ("CasADi DM", casadi_dm), ("NumPy", numpy_form),
                          (f"C {real}", c_form)):
            np.testing.assert_array_equal(got, expected, err_msg=f"{what}: {name}")
        # the position loop runs every position_divider steps, the attitude loop every attitude_divider
        np.testing.assert_array_equal(np.flatnonzero(expected == 0), k[::s.position_divider])
        np.testing.assert_array_equal(np.flatnonzero(expected <= 1), k[::s.attitude_divider])


def test_numpy_form_is_elementwise():
    s = LoopSchedule(2, 10)
    counters = np.arange(10.0).reshape(2, 5)
    got = s.case_index_numpy(counters)
    assert got.shape == (2, 5) and got.dtype.kind == "i"
    np.testing.assert_array_equal(got.ravel(), [0, 2, 1, 2, 1, 2, 1, 2, 1, 2])
    assert len(CASES) == 3 and CASES[0] == "position"


@pytest.mark.parametrize("attitude_divider, position_divider", [(2, 10), (3, 6)])
def test_the_cascade_runs_the_case_of_the_rule(attitude_divider, position_divider, rng):
    """Cascade.case_index and Cascade.step's switch are the rule: each step equals the case the rule names, and
    the counter after step k is the rule's counter(k + 1)."""
    robot = uar_pin.load_robot()
    opts = CascadeOptions(attitude_divider=attitude_divider, position_divider=position_divider)
    cascade = Cascade.build(robot, opts)
    s = LoopSchedule.of(opts)
    p = cascade.parameters(default_gains(robot, "ladrc"))
    y0 = np.array([0, 0, 1.0, 0, 0, 0, 0, 0])
    xc = np.asarray(cascade.init(y0, p)).ravel()
    cnt = cascade.index["counter"].start
    r = np.concatenate([[0.1, -0.1, 1.05, 0.02, 0, 0, 0.1, -0.1], np.zeros(16)])
    for k in range(3 * position_divider):
        counter = xc[cnt]
        assert counter == s.counter(k)
        which = int(s.case_index_numpy(counter))
        assert int(cascade.case_index(counter)) == which
        y = y0 + rng.normal(0, 1e-3, 8)
        out = cascade.step(xc, y, r, 1.0, p)
        ref = cascade.cases[which](xc, y, r, 1.0, p)
        for a, b in zip(out, ref):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=f"step {k}: case {CASES[which]}")
        xc = np.asarray(out[0]).ravel()
    assert xc[cnt] == s.counter(3 * position_divider)


def test_the_embedded_library_holds_the_rules_c_form(tmp_path):
    opts = CascadeOptions(dt=0.002, attitude_divider=3, position_divider=12)
    write_embedded(tmp_path, options=opts)
    code = (tmp_path / "uar_ctrl.c").read_text()
    rule = LoopSchedule.of(opts).case_index_c(divider="UAR_CTRL_ATTITUDE_DIVIDER")
    assert "\n".join("        " + line for line in rule.split("\n")) + "\n" in code
    assert "#define UAR_CTRL_ATTITUDE_DIVIDER 3u" in (tmp_path / "uar_ctrl.h").read_text()


@pytest.mark.parametrize("dividers, match", [((3, 10), "position_divider = 10: expected a multiple of "
                                                       "attitude_divider = 3"),
                                             ((0, 4), "attitude_divider = 0: expected a positive integer"),
                                             ((2, -2), "position_divider = -2: expected a positive integer"),
                                             ((True, 4), "attitude_divider = True: expected a positive integer"),
                                             ((2.0, 4), "attitude_divider = 2.0: expected a positive integer")])
def test_bad_dividers_are_user_errors(dividers, match):
    with pytest.raises(GainsError, match=match):
        LoopSchedule(*dividers)
