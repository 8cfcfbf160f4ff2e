"""The fused multiply-adds written into the generated C (uar_pin/sim/fma.py): the rewrite's rules on statements,
and the compiled result against CasADi's own evaluation.

Bitwise agreement of the scalar libraries and the lanes, which both fuse, is tests/sim/test_lanes.py's."""

import casadi as ca
import numpy as np

from uar_pin.sim.fma import fuse_multiply_adds, single_assignment
from uar_pin.sim.rollout import CompiledRollout


def test_single_assignment_names_every_value():
    """CasADi reuses a work variable; each assignment gets a name of its own, each read the value it had."""
    body = ["  casadi_real a0, a1;", "  a0=arg[0]? arg[0][0] : 0;", "  a1=(a0*a0);", "  a0=(a1+a0);",
            "  if (res[0]!=0) res[0][0]=a0;", "  return 0;"]
    assert single_assignment(body) == ["  casadi_real s0, s1, s2;", "  s0=arg[0]? arg[0][0] : 0;", "  s1=(s0*s0);",
                                       "  s2=(s1+s0);", "  if (res[0]!=0) res[0][0]=s2;", "  return 0;"]


def test_each_addition_takes_in_a_product_of_its_own():
    """a*b + c, c + a*b -> fma; a*b - c -> fms; c - a*b -> fnma; the first operand when both are products; a
    product with another use stays for it; a product of a value with itself is fused like any other."""
    body = ["casadi_real a0, a1, a2, a3, a4, a5, a6, a7, a8;",
            "a0=arg[0]? arg[0][0] : 0;", "a1=arg[0]? arg[0][1] : 0;", "a2=(a0*a1);",
            "a3=(a2+a0);", "a4=(a1+a2);", "a5=(a2-a1);", "a6=(a1-a2);",
            "a7=(a0*a0);", "a8=(a7+a2);", "a8=sin(a2);", "if (res[0]!=0) res[0][0]=a8;"]
    out = fuse_multiply_adds(body)
    assert out[4:] == ["s3=uar_fma(s0,s1,s0);", "s4=uar_fma(s0,s1,s1);", "s5=uar_fms(s0,s1,s1);",
                       "s6=uar_fnma(s0,s1,s1);", "s7=(s0*s0);", "s8=uar_fma(s0,s0,s2);", "s9=sin(s2);",
                       "if (res[0]!=0) res[0][0]=s9;"]
    assert out[3] == "s2=(s0*s1);"                       # still read by sin


def test_fused_c_is_casadi_to_rounding(rng):
    """A step of sums of products, rolled 500 steps in the compiled (fused) code: within 1e-13 of CasADi's own
    evaluation (two roundings per multiply-add there, one here); the library holds the fused calls."""
    x, u, p = ca.SX.sym("x", 3), ca.SX.sym("u", 1), ca.SX.sym("p", 1)
    A = np.array([[0.9, 0.05, -0.02], [-0.04, 0.95, 0.03], [0.01, -0.02, 0.97]])
    nxt = ca.mtimes(ca.DM(A), x) + 0.01 * u[0] * ca.vertcat(1.0, -0.5, 0.25) - p[0] * x * x[0] * 1e-3
    step = ca.Function("fma_step", [x, u, p], [nxt])
    xb = ca.SX.sym("x", 3)
    bounds = ca.Function("fma_bounds", [xb], [ca.fabs(xb[0]) < 1e6])
    engine = CompiledRollout(step, bounds, "uar_test_fma", lanes=False)
    source = next(engine.library.parent.glob("uar_test_fma.c")).read_text()
    assert source.count("uar_fma(") + source.count("uar_fms(") + source.count("uar_fnma(") >= 6
    x0, U, P = rng.uniform(-1, 1, 3), rng.normal(0, 1, (500, 1)), np.array([0.7])
    X, bad = engine.run(x0, U, P)
    ref = [x0]
    for k in range(500):
        ref.append(np.array(step(ref[-1], U[k], P)).ravel())
    assert bad == -1
    np.testing.assert_allclose(X, np.array(ref), rtol=1e-13, atol=1e-15)
