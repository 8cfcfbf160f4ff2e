"""The benchmark's accounting: operations of outlined steps, the closed loop's case mix, the machine probe.

No timing is asserted (speed is measured by ``uar bench``, not tested); these check that the numbers the bench
divides by are the right ones.
"""

import re
from importlib import resources

import casadi as ca
import numpy as np
import pytest

from uar_pin import load_robot
from uar_pin.control.gains import default_gains
from uar_pin.jobs.bench import (TRIG_KERNEL_FLOPS, TRIG_KERNEL_FUSED, closed_loop_operations, flops_with_calls,
                                 operation_count)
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
    # the sines' and cosines' fused pairs: at least those of the ode's, at each of its four RK4 stages
    ode_trig_fused = operation_count(loop.plant.ode)["trig_fused"]
    assert ode_trig_fused > 0
    assert out["fused_with_trig_per_step"] >= out["fused_per_step"] + 4 * ode_trig_fused


def test_interleaved_repeats_take_turns_in_a_fresh_order():
    """Every fn runs once a round; the order is drawn afresh each round (seeded: the same orders again), so that no
    fn always runs right after the same other."""
    from uar_pin.jobs.bench import _interleaved

    def orders(seed):
        calls = []
        keys = ["a", "b", ("c", 1), ("d", 2)]             # any dict keys (the bench's batched rows are tuples)
        out = _interleaved({k: (lambda k=k: calls.append(k)) for k in keys}, 12, seed=seed)
        assert set(out) == set(keys) and all(v >= 0 for v in out.values())
        rounds = [tuple(calls[i:i + 4]) for i in range(0, len(calls), 4)]
        assert all(sorted(map(str, r)) == sorted(map(str, keys)) for r in rounds)
        return rounds

    rounds = orders(0)
    assert len(set(rounds)) > 1 and len({r[0] for r in rounds}) > 1
    assert orders(0) == rounds


def test_peak_probe_reports_consistent_units():
    """The probe's numbers fit together: GFLOP/s per core = flops per cycle x clock, the peak = cores x the vector
    rate, and the scalar and vector rates are those of the same operations (a vector op does ``lanes`` of them)."""
    p = measure_peak(lanes=2, repeats=1)
    assert p["lanes"] == 2 and p["cores"] >= 1 and p["ghz"] > 0
    assert p["scalar_gflops_per_core"] == pytest.approx(p["scalar_flops_per_cycle"] * p["ghz"], rel=1e-12)
    assert p["peak_gflops"] == pytest.approx(p["cores"] * p["vector_flops_per_cycle"] * p["ghz"], rel=1e-12)
    assert all(np.isfinite(v) and v > 0 for v in p.values())


def test_trig_flops_count_one_kernel_per_angle():
    """sin x, cos x and sin 2x: x's sine and cosine share one kernel, 2x has a sine alone -- however often each is
    written (the SX graph may hold the same sine twice, the compiled code computes it once)."""
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [ca.sin(x) + ca.cos(x) * ca.sin(2 * x) + ca.sin(x) ** 2])
    assert operation_count(f)["trig_flops"] == TRIG_KERNEL_FLOPS["both"] + TRIG_KERNEL_FLOPS["sin"]
    g = ca.Function("g", [x], [ca.cos(x)])
    assert operation_count(g)["trig_flops"] == TRIG_KERNEL_FLOPS["cos"]
    assert flops_with_calls(g, 0, trig=True) == operation_count(g)["flops"] + TRIG_KERNEL_FLOPS["cos"]
    assert operation_count(f)["trig_fused"] == TRIG_KERNEL_FUSED["both"] + TRIG_KERNEL_FUSED["sin"]
    assert operation_count(g)["trig_fused"] == TRIG_KERNEL_FUSED["cos"]


def test_trig_kernel_flops_are_the_templates_operations():
    """The counts are those of trig.h.in's short path: the quadrant (UAR_QUADRANT, UAR_RINT), ``r * r``, then the
    sine's and the cosine's lines of UAR_SINCOS_KERNEL -- each binary + - * of the C counted, each FMA(a, b, c) two
    flops of which one fused pair (TRIG_KERNEL_FUSED)."""
    text = (resources.files("uar_pin.sim") / "templates" / "trig.h.in").read_text()
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)

    def ops(code: str) -> int:
        return len(re.findall(r"(?<=[\w)]) [-+*] (?=[\w(])", code)) + 2 * code.count("FMA(")

    def macro(name: str) -> str:
        m = re.search(rf"#define {name}\b(.*?)(?<!\\)\n", text, flags=re.S)
        return m.group(1)

    quadrant = ops(macro("UAR_QUADRANT")) + ops(macro("UAR_RINT"))
    kernel = [ln for ln in macro("UAR_SINCOS_KERNEL").split("\\\n")]
    square = sum(ops(ln) for ln in kernel if "T z_ = " in ln)
    is_sine = lambda ln: "ps_ = " in ln or "(s_out) =" in ln                                      # noqa: E731
    is_cosine = lambda ln: any(k in ln for k in ("pc_ = ", "hz_ = ", "w_ = ", "(c_out) ="))     # noqa: E731
    sine = sum(ops(ln) for ln in kernel if is_sine(ln))
    cosine = sum(ops(ln) for ln in kernel if is_cosine(ln))
    assert (quadrant, square, sine, cosine) == (3, 1, 13, 18)
    assert TRIG_KERNEL_FLOPS == {"sin": quadrant + square + sine, "cos": quadrant + square + cosine,
                                 "both": quadrant + square + sine + cosine}
    fused_sine = sum(ln.count("FMA(") for ln in kernel if is_sine(ln))
    fused_cosine = sum(ln.count("FMA(") for ln in kernel if is_cosine(ln))
    assert sum(ln.count("FMA(") for ln in kernel) == fused_sine + fused_cosine     # every FMA on a counted line
    assert TRIG_KERNEL_FUSED == {"sin": fused_sine, "cos": fused_cosine, "both": fused_sine + fused_cosine}


def test_a_timed_rollout_that_stopped_early_is_refused():
    """The bench divides a rollout's time by its steps, so a rollout that left its bounds would look faster than it
    is: the bench refuses it (one line: what, where it stopped, what to change); its open-loop plant workload flies
    20 s to the end (its roll torque a cosine: the sine it had made the roll drift out of bounds at 16 s)."""
    from uar_pin.jobs.bench import BenchError, _ran_to_the_end, allocated_step, plant_workload
    from uar_pin.sim.plant import Plant
    from uar_pin.sim.rollout import CompiledRollout

    _ran_to_the_end("plant", np.array([-1, -1]), 100, 1e-3)
    with pytest.raises(BenchError, match=r"closed loop: a timed rollout left its bounds at step 7 of 100 "
                                         r"\(t = 0\.007 s\).*--steps"):
        _ran_to_the_end("closed loop", np.array([-1, 9, 7]), 100, 1e-3)
    plant = Plant.build(load_robot(), PlantOptions(dt=1e-3))
    engine = CompiledRollout(allocated_step(plant, outlined=True), plant.in_bounds, "uar_bench_plant")
    W = plant_workload(plant, 20_000)
    assert engine.run(plant.hover_state(), W)[1] == -1
    W[:, 1] = 0.05 * np.sin(2 * np.pi * np.arange(len(W)) * 1e-3)
    assert 15_000 < engine.run(plant.hover_state(), W)[1] < 20_000


def test_fused_multiply_adds_are_counted_per_call():
    """h(x) = x*x + 3 x fuses one multiply-add (x*x into the sum); g(x) = h(x) h(2 x) + x calls h twice and fuses
    its own product into its sum: 1 + 2 x 1 per call of g."""
    from uar_pin.jobs.bench import fused_per_call

    x = ca.SX.sym("x")
    h = ca.Function("h", [x], [x * x + 3 * x], {"never_inline": True})
    xm = ca.MX.sym("x")
    g = ca.Function("g", [xm], [h(xm) * h(2 * xm) + xm])
    assert fused_per_call(h) == 1
    assert fused_per_call(g) == 1 + 2 * 1
