"""The benchmark's accounting: operations of outlined steps, the closed loop's case mix, the machine probe.

No timing is asserted (speed is measured by ``uar bench``, not tested); these check that the numbers the bench
divides by are the right ones.
"""

import casadi as ca
import numpy as np
import pytest

from uar_pin import load_robot
from uar_pin.control.gains import default_gains
from uar_pin.jobs.bench import closed_loop_operations, flops_with_calls, operation_count
from uar_pin.jobs.peak import measure_peak
from uar_pin.sim.closedloop import ClosedLoop
from uar_pin.sim.plant import PlantOptions


def test_calls_are_counted_at_the_callee():
    """g(x) = h(x) * h(2 x) + x with h kept as a call: twice h's operations, plus the three of g's own."""
    x = ca.SX.sym("x")
    h = ca.Function("h", [x], [x * x + 3 * x], {"never_inline": True})            # 3 flops
    xm = ca.MX.sym("x")
    g = ca.Function("g", [xm], [h(xm) * h(2 * xm) + xm])
    assert operation_count(h)["flops"] == 3
    assert flops_with_calls(g, 3) == 2 * 3 + 3
    assert flops_with_calls(h, 10 ** 9) == 3                                            # no call in h


@pytest.fixture(scope="module")
def paper_loop():
    robot = load_robot()
    return robot, ClosedLoop(robot, "ladrc", PlantOptions(dt=1e-3))


def test_closed_loop_case_mix_follows_the_dividers(paper_loop):
    """Over a rollout the position + attitude case runs once per position period, the attitude-only case at the
    other attitude updates, the hold case at the steps between; the mean is weighted by those fractions."""
    robot, loop = paper_loop
    gains = default_gains(robot, "ladrc")
    n = 40 * loop.cascade.options.position_divider
    X, bad = loop.engine.run(loop.initial_state(gains), loop.inputs(n), loop.parameters(gains))
    assert bad == -1
    out = closed_loop_operations(loop, X)
    ad, pd = loop.cascade.options.attitude_divider, loop.cascade.options.position_divider
    assert out["case_fractions"] == pytest.approx([1 / pd, 1 / ad - 1 / pd, 1 - 1 / ad], abs=1e-12)
    per_case = out["flops_per_case"]
    assert per_case[0] > per_case[1] > per_case[2] > 4 * out["ode_flops"]    # more control work, then the plant
    assert out["flops_per_step"] == pytest.approx(np.dot(out["case_fractions"], per_case), rel=1e-12)


def test_peak_probe_reports_consistent_units():
    """The probe's numbers fit together: GFLOP/s per core = flops per cycle x clock, the peak = cores x the vector
    rate, and the scalar and vector rates are those of the same operations (a vector op does ``lanes`` of them)."""
    p = measure_peak(lanes=2, repeats=1)
    assert p["lanes"] == 2 and p["cores"] >= 1 and p["ghz"] > 0
    assert p["scalar_gflops_per_core"] == pytest.approx(p["scalar_flops_per_cycle"] * p["ghz"], rel=1e-12)
    assert p["peak_gflops"] == pytest.approx(p["cores"] * p["vector_flops_per_cycle"] * p["ghz"], rel=1e-12)
    assert all(np.isfinite(v) and v > 0 for v in p.values())
