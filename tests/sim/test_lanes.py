"""Lane-parallel batches (uar_pin.sim.lanes): bitwise the scalar rollouts in float64, float32 within a stated
tolerance, a diverging lane stopped on its own, every generated construct translated."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import uar_pin
from uar_pin.control.gains import default_gains
from uar_pin.core import ops
from uar_pin.sim.closedloop import ClosedLoop
from uar_pin.sim.lanes import LaneError, LaneRollout
from uar_pin.sim.plant import PlantOptions
from uar_pin.sim.rollout import CompiledRollout, Simulator

from conftest import REPO

ERRORS: dict[str, float] = {}
ROBOTS = {"paper": None, "x8_arm3": REPO / "urdf" / "x8_arm3.toml"}
# float32 batches against float64, a 5 s closed loop through position, altitude and yaw steps (measured on the
# paper's robot: 4.1e-6 m, 1.7e-6 rad): single precision of a ~1 m state is 6e-8 m per rounding
F32_POSITION_TOL = 2e-5     # m
F32_ANGLE_TOL = 2e-5        # rad


def _robot(name, root="euler"):
    path = ROBOTS[name]
    return uar_pin.load_robot(root=root) if path is None else uar_pin.load_robot(robot_file=path, root=root)


@pytest.fixture(scope="module")
def loops():
    return {}


def _loop(loops, name):
    if name not in loops:
        loops[name] = ClosedLoop(_robot(name), "ladrc", PlantOptions(dt=1e-3))
    return loops[name]


def _scenario(loop, b, n, rng, counters=None):
    """``b`` closed-loop rollouts: reference steps in x, z and yaw, measurement noise, gains scaled by 0.8-1.2."""
    L = loop.plant.layout
    gains = default_gains(loop.plant.robot, "ladrc")
    t = np.arange(n) * loop.dt
    W = []
    for _ in range(b):
        ref = np.tile(L.hover_pose(), (n, 1))
        ref[t >= 0.1 * n * loop.dt, 0] += rng.uniform(-0.5, 0.5)
        ref[t >= 0.3 * n * loop.dt, 2] += rng.uniform(-0.3, 0.3)
        ref[t >= 0.5 * n * loop.dt, 3] += rng.uniform(-0.3, 0.3)
        W.append(loop.inputs(n, reference=ref, measurement_noise=rng.normal(0, 1e-3, (n, L.nq))))
    X0 = np.stack([loop.initial_state(gains)] * b)
    if counters is not None:
        X0[:, L.nx + loop.cascade.index["counter"].start] = counters
    P = np.stack([loop.parameters(gains)] * b) * rng.uniform(0.8, 1.2, (b, loop.cascade.n_param))
    return X0, np.stack(W), P


def _plant_scenario(sim, b, n, rng):
    """``b`` plant rollouts of ``n`` steps from hover: thrust commands swinging at seeded rates, seeded tau_D."""
    t = sim.times(n)
    hover = sim.plant.hover_thrust(0.0)
    U = np.stack([sim.inputs(n, thrust_cmd=hover + 0.3 * np.sin(2 * np.pi * np.outer(t, rng.uniform(0.5, 2.0, len(hover)))),
                             tau_D=rng.normal(0, 0.02, sim.plant.layout.nv)) for _ in range(b)])
    return np.stack([sim.plant.hover_state()] * b), U


def _assert_same(engine, X0, W, P, what, keep="all"):
    Xs, bs = engine.run_batch(X0, W, P, keep=keep, lanes=False)
    Xl, bl = engine.run_batch(X0, W, P, keep=keep, lanes=True)
    assert engine.lane_engine() is not None, engine.lane_error
    np.testing.assert_array_equal(bl, bs, err_msg=f"{what}: first bad states")
    assert np.array_equal(Xl, Xs, equal_nan=True), \
        f"{what}: lanes differ from the scalar loop by {np.nanmax(np.abs(Xl - Xs)):.3e}"
    ERRORS[f"lanes vs scalar, {what}"] = 0.0
    return Xs, bs


@pytest.mark.parametrize("name,root", [("paper", "euler"), ("paper", "freeflyer")])
def test_plant_lanes_bitwise_equal_scalar(name, root, rng):
    """A batch of 7 (not a multiple of the lanes: the last group padded) of excited plant rollouts, both roots."""
    sim = Simulator(_robot(name, root), PlantOptions(dt=1e-3))
    X0, U = _plant_scenario(sim, 7, 400, rng)
    for keep in ("all", "final"):
        X, bad = _assert_same(sim.engine, X0, U, None, f"{name} {root} plant, keep={keep}", keep=keep)
    assert (bad == -1).all() and np.ptp(X[:, 0]) > 0      # every rollout flew, and they differ


@pytest.mark.parametrize("name", list(ROBOTS))
def test_closed_loop_lanes_bitwise_equal_scalar(loops, name, rng):
    """Perturbed gains, noise, steps; rollouts started at different counter phases, so that the lanes of one group
    run different controller cases (position + attitude, attitude, hold) at the same step."""
    loop = _loop(loops, name)
    divider = loop.cascade.options.position_divider
    counters = np.arange(6) % divider
    X0, W, P = _scenario(loop, 6, 600, rng, counters=counters)
    which = {int(loop.case_of(x)) for x in X0}
    assert len(which) == 3, f"the counters {counters} should start lanes in all three cases, got {which}"
    X, bad = _assert_same(loop.engine, X0, W, P, f"{name} closed loop")
    assert (bad == -1).all()
    W1 = W[:1]
    _assert_same(loop.engine, X0, W1, P, f"{name} closed loop, inputs shared by the batch (1, n, nw)")


def test_free_flyer_closed_loop_across_180_degrees_lanes_bitwise_equal_scalar(rng):
    """The free-flyer closed loop holding headings around 180 deg with yaw steps to either side and measurement
    noise, 6 rollouts at different counter phases: the unwrapped yaw (floor in the generated C, the last measured
    angles in the state) runs bitwise alike in lanes and in the scalar loop."""
    loop = ClosedLoop(_robot("paper", "freeflyer"), "ladrc", PlantOptions(dt=1e-3))
    E = loop.plant.layout.euler
    gains = default_gains(loop.plant.robot, "ladrc")
    b, n = 6, 600
    t = np.arange(n) * loop.dt
    q0 = E.hover_pose()
    q0[E.q["psi"]] = np.pi
    W = []
    for _ in range(b):
        ref = np.tile(q0, (n, 1))
        ref[t >= 0.1, E.q["psi"]] += rng.uniform(-0.3, 0.3)
        ref[t >= 0.3, E.q["psi"]] = np.pi + rng.uniform(-0.3, 0.3)
        W.append(loop.inputs(n, reference=ref, measurement_noise=rng.normal(0, 1e-3, (n, E.nq))))
    X0 = np.stack([loop.initial_state(gains, q0=q0)] * b)
    counter = loop.plant.layout.nx + loop.cascade.index["counter"].start
    X0[:, counter] = np.arange(b) % loop.cascade.options.position_divider         # every controller case at once
    P = np.stack([loop.parameters(gains)] * b) * rng.uniform(0.8, 1.2, (b, loop.cascade.n_param))
    X, bad = _assert_same(loop.engine, X0, np.stack(W), P, "paper free-flyer closed loop across 180 deg")
    assert (bad == -1).all()
    view = np.stack([loop.plant.euler_states(x[:, :loop.plant.layout.nx])[0][:, E.q["psi"]] for x in X])
    assert (np.abs(np.diff(view, axis=1)) > np.pi).any(axis=1).sum() >= b // 2      # most of them crossed


def test_one_diverging_lane_stops_alone(loops, rng):
    """A disturbance throws rollout 2 of 5 out of its bounds: its first bad state and the states before it are the
    scalar loop's, and its neighbours in the same group of lanes run on unchanged (bitwise)."""
    loop = _loop(loops, "paper")
    X0, W, P = _scenario(loop, 5, 500, rng)
    W[2, 200:, loop.w_index["tau_D"].start + 3] = 500.0       # N m on yaw: spins it out of its bounds
    for keep in ("all", "final"):
        X, bad = _assert_same(loop.engine, X0, W, P, f"one lane diverges, keep={keep}", keep=keep)
        assert bad[2] > 200 and (np.delete(bad, 2) == -1).all(), bad
    Xs, _ = loop.engine.run_batch(X0, W, P, lanes=True)
    assert np.isnan(Xs[2, bad[2] + 1:]).all() and np.isfinite(Xs[2, :bad[2]]).all()


def test_float32_batches_within_tolerance(loops, rng):
    """float32 vs float64, 5 s closed loop, 8 rollouts: positions within F32_POSITION_TOL, angles F32_ANGLE_TOL."""
    loop = _loop(loops, "paper")
    X0, W, P = _scenario(loop, 8, 5000, rng)
    X64, b64 = loop.engine.run_batch(X0, W, P)
    X32, b32 = loop.engine.run_batch(X0, W, P, dtype=np.float32)
    assert X32.dtype == np.float32 and (b32 == b64).all() and (b64 == -1).all()
    q = loop.plant.layout.state["q"]
    err = np.abs(X32[:, :, q].astype(float) - X64[:, :, q])
    ERRORS["float32 vs float64 lanes: position, m"] = pos = float(err[:, :, :3].max())
    ERRORS["float32 vs float64 lanes: angles and joints, rad"] = ang = float(err[:, :, 3:].max())
    assert pos <= F32_POSITION_TOL and ang <= F32_ANGLE_TOL, (pos, ang)
    assert np.abs(X64[:, -1, :3] - X64[:, 0, :3]).max() > 0.1       # it flew the steps


def test_every_construct_translates_bitwise(rng):
    """A step using every statement the translation knows -- arithmetic, comparisons, logic, selects, the
    branch-free min/max of core/ops, fabs, sqrt, sin/cos (paired), tan, atan2, fmod, exp, log -- lanes vs the
    scalar loop, including rollouts that leave their bounds (NaN from sqrt and log of negatives)."""
    x, u, p = ca.SX.sym("x", 4), ca.SX.sym("u", 2), ca.SX.sym("p", 2)
    s, c = ca.sin(x[0]), ca.cos(x[0])
    gate = ca.logic_and(x[1] < 0.5, ca.logic_or(x[2] >= -1.0, ca.logic_not(x[3] == 0)))
    nxt = ca.vertcat(
        x[0] + 0.01 * (s * c + ca.tan(0.1 * x[1]) + ca.atan2(x[2], 1.0 + ca.fabs(x[3]))),
        ops.clip(x[1] + p[0] * u[0] - 0.2 * ca.sqrt(x[2] ** 2 + 1e-3), -2.0, 2.0),
        ca.if_else(gate, x[2] * 0.99 + u[1], -x[2]) + ca.fmod(x[3], 0.7) * 1e-2,
        ops.maximum(x[3] - 0.01 * ca.exp(-x[0] ** 2), ops.minimum(x[2], -3.0)) + 1e-3 * ca.log(x[1] + 2.1 + p[1]))
    step = ca.Function("constructs_step", [x, u, p], [nxt])
    xb = ca.SX.sym("x", 4)
    bounds = ca.Function("constructs_bounds", [xb], [ca.logic_and(ca.fabs(xb[0]) < 50.0,
                                                                     ca.fabs(xb[2]) + ca.fabs(xb[3]) < 50.0)])
    engine = CompiledRollout(step, bounds, "uar_test_lane_constructs")
    b, n = 9, 300
    X0 = rng.uniform(-1, 1, (b, 4))
    U = rng.normal(0, 0.3, (b, n, 2))
    P = rng.uniform(0.5, 1.5, (b, 2))
    P[4, 1] = -5.0                                    # log of a negative: NaN, guard stops the rollout
    X, bad = _assert_same(engine, X0, U, P, "every construct")
    assert bad[4] >= 0 and (np.delete(bad, 4) == -1).sum() >= 6


def test_sin_cos_beyond_the_polynomial_range_bitwise(rng):
    """Lanes whose sin/cos argument is beyond trig.h.in's range (|x| > 1e5 rad, inf, NaN), mixed with lanes
    within it in the same vector: the out-of-line C library path (lanes.c.in's v_sincos_far) for those lanes
    only -- lanes vs the scalar loop bitwise, 13 rollouts (a partial last group) of 50 steps."""
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 1)
    nxt = ca.vertcat(x[0] + 1e-3 * ca.sin(p[0] * x[0]) + u[0], x[1] + 1e-3 * ca.cos(p[0] * x[1]))
    step = ca.Function("far_trig_step", [x, u, p], [nxt])
    xb = ca.SX.sym("x", 2)
    bounds = ca.Function("far_trig_bounds", [xb], [ca.fabs(xb[0]) + ca.fabs(xb[1]) < 1e300])
    engine = CompiledRollout(step, bounds, "uar_test_lane_far_trig")
    b, n = 13, 50
    X0 = rng.uniform(0.5, 1.5, (b, 2))
    U = rng.normal(0, 1e-3, (b, n, 1))
    P = rng.uniform(-2.0, 2.0, (b, 1))
    P[[1, 5, 12], 0] = [3e5, -7e6, 1e9]             # beyond 1e5 rad
    P[9, 0] = np.inf                                 # sin(inf): NaN, the guard stops the rollout
    X, bad = _assert_same(engine, X0, U, P, "sin/cos beyond the polynomial's range")
    assert bad[9] == 1 and (np.delete(bad, 9) == -1).all()


def test_call_nodes_translate_bitwise_one_copy(rng):
    """A step calling a ``never_inline`` function of two outputs at two stages (one output unused at the first):
    its lane program holds one ``noinline`` copy of the callee, called twice; its scalar and lane rollouts are
    bitwise those of the same step with the callee inlined -- as Plant.outlined_step against Plant.step."""
    from uar_pin.sim.lanes import lane_program

    x, u, p = ca.SX.sym("x", 3), ca.SX.sym("u", 1), ca.SX.sym("p", 1)
    body = [ca.vertcat(x[1] * u[0] - p[0] * x[0], ca.sin(x[0]) * x[2] / (1.0 + x[1] ** 2), x[0] - x[2]),
            ca.sqrt(1.0 + x[2] ** 2)]

    def step(outlined: bool):
        stage = ca.Function(f"call_stage_{outlined}", [x, u, p], body, {"never_inline": outlined})
        k1, _ = stage(x, u, p)
        k2, extra = stage(x + 0.01 * k1, u, p)
        return ca.Function("call_step", [x, u, p], [x + 0.005 * (k1 + k2) + 1e-4 * extra])

    xb = ca.SX.sym("x", 3)
    bounds = ca.Function("call_bounds", [xb], [ca.fabs(xb[0]) + ca.fabs(xb[1]) + ca.fabs(xb[2]) < 1e6])
    source = lane_program("uar_test_calls", [step(True)], None, bounds, 4)
    assert source.count("static void __attribute__((noinline)) lane_call") == 1
    assert source.count("lane_call0(arg+") == 2
    inlined = CompiledRollout(step(False), bounds, "uar_test_calls_inlined", lanes=False)
    outlined = CompiledRollout(step(True), bounds, "uar_test_calls_outlined")
    b, n = 7, 200
    X0 = rng.uniform(-1, 1, (b, 3))
    U = rng.normal(0, 0.5, (b, n, 1))
    P = rng.uniform(0.5, 1.5, (b, 1))
    X, bad = inlined.run_batch(X0, U, P)
    assert (bad == -1).all()
    for lanes in (False, True):
        Xo, bado = outlined.run_batch(X0, U, P, lanes=lanes)
        assert np.array_equal(Xo, X) and np.array_equal(bado, bad), f"lanes={lanes}: {np.abs(Xo - X).max():.3e}"
    assert outlined.lane_engine() is not None, outlined.lane_error
    ERRORS["call nodes (never_inline) vs inlined, scalar and lanes"] = 0.0


@pytest.mark.parametrize("name,root", [("paper", "euler"), ("paper", "freeflyer")])
def test_outlined_plant_step_is_the_inlined_one_bitwise(name, root, rng):
    """Plant.outlined_step (the ode a call at every stage: what the compiled rollouts run) against Plant.step (all
    inlined), scalar loops, 5 excited rollouts of 300 steps: bitwise (x8_arm3: in the closed-loop test below)."""
    sim = Simulator(_robot(name, root), PlantOptions(dt=1e-3))
    inlined = CompiledRollout(sim.plant.step, sim.plant.in_bounds, "uar_test_plant_inlined", lanes=False)
    X0, U = _plant_scenario(sim, 5, 300, rng)
    X, bad = inlined.run_batch(X0, U)
    Xo, bado = sim.engine.run_batch(X0, U, lanes=False)
    assert (bad == -1).all() and np.array_equal(bado, bad)      # every rollout flew the 300 steps
    assert np.array_equal(Xo, X), f"{name} {root}: outlined differs by {np.abs(Xo - X).max():.3e}"
    ERRORS[f"outlined vs inlined plant step, {name} {root}"] = 0.0


def test_outlined_closed_loop_is_the_inlined_one_bitwise(loops, rng, monkeypatch):
    """The closed loop on Plant.outlined_step against the same loop built on Plant.step (all inlined), x8_arm3,
    rollouts through every controller case: bitwise."""
    from dataclasses import replace

    from uar_pin.sim import closedloop
    from uar_pin.sim.plant import Plant

    robot = _robot("x8_arm3")
    outlined = _loop(loops, "x8_arm3")
    build = Plant.build
    monkeypatch.setattr(closedloop.Plant, "build", staticmethod(
        lambda *a, **k: (lambda plant: replace(plant, outlined_step=plant.step))(build(*a, **k))))
    inlined = ClosedLoop(robot, "ladrc", PlantOptions(dt=1e-3))
    assert inlined.plant.outlined_step is inlined.plant.step
    X0, W, P = _scenario(outlined, 3, 400, rng, counters=np.arange(3))
    X, bad = inlined.engine.run_batch(X0, W, P, lanes=False)
    Xo, bado = outlined.engine.run_batch(X0, W, P, lanes=False)
    assert (bad == -1).all() and np.array_equal(bado, bad)
    assert np.array_equal(Xo, X), f"outlined closed loop differs by {np.abs(Xo - X).max():.3e}"
    ERRORS["outlined vs inlined closed loop, x8_arm3"] = 0.0


def test_untranslatable_function_is_refused():
    """An MX function (not expanded) has no lane program: a clear LaneError, never wrong code."""
    x = ca.MX.sym("x", 2)
    f = ca.Function("mx_step", [x, ca.MX.sym("u", 1), ca.MX.sym("p", 0)], [x * 2])
    with pytest.raises(LaneError, match="expected an SX function"):
        LaneRollout("uar_test_lane_mx", [f], None, f, lanes=4)


def test_own_sin_cos_within_two_ulp_of_the_c_library(rng):
    """The steps' sin and cos (templates/trig.h.in, vectorised in the lanes): 32,000 seeded angles up to 1e5 rad
    within 2 ulp of NumPy's (the C library's); beyond its range, inf, NaN and -0 as the C library gives them."""
    from uar_pin.sim.compile import compile_functions

    n = 16
    x = ca.SX.sym("x", n)
    f = ca.Function("uar_test_trig", [x], [ca.vertcat(ca.sin(x), ca.cos(x))])
    trig = compile_functions([f], "uar_test_trig")["uar_test_trig"]
    worst = 0.0
    for scale in (1e-6, 0.8, 4.0, 60.0, 1e5):
        for _ in range(400):                    # 6,400 angles per scale
            X = rng.uniform(-scale, scale, n)
            (out,) = trig(X)
            for got, ref in ((out[:n], np.sin(X)), (out[n:], np.cos(X))):
                worst = max(worst, float(np.max(np.abs(got - ref) / np.spacing(np.abs(ref)))))
    ERRORS["own sin/cos vs the C library, ulp"] = worst
    assert worst <= 2.0, worst
    special = np.zeros(n)
    special[:6] = [-0.0, 0.0, 1e6, -3e7, np.inf, np.nan]
    (out,) = trig(special)
    with np.errstate(invalid="ignore"):                            # sin(inf): NaN, as it should
        np.testing.assert_array_equal(out[:6], np.sin(special[:6]))
        np.testing.assert_array_equal(out[n:n + 6], np.cos(special[:6]))
    assert np.signbit(out[0]) and not np.signbit(out[1])          # sin(-0) = -0


def test_short_path_of_sin_cos_is_the_full_body_bit_for_bit(rng):
    """trig.h.in's short path (the quadrant is 0: the polynomials on x alone) gives the same bits as the full body
    (range reduction, polynomials, quadrant selects) -- what keeps the scalar step, which takes it, and the lanes,
    which do not, bitwise equal. 20,000 seeded angles around the boundary pi/4 and
    within it, and the signed zeros."""
    import ctypes

    from uar_pin.sim.compile import compile_source, trig_header

    source = trig_header() + r"""
void both(const double* x, double* short_s, double* short_c, double* body_s, double* body_c, int* k0, int n) {
    for (int i = 0; i < n; ++i) {
        k0[i] = UAR_QUADRANT(x[i]) == 0.0;
        UAR_SINCOS_KERNEL(double, UAR_SEL_SCALAR, UAR_FMA_SCALAR, x[i], short_s[i], short_c[i]);
        UAR_SINCOS_BODY(double, UAR_SEL_SCALAR, UAR_FMA_SCALAR, x[i], body_s[i], body_c[i]);
    }
}
"""
    lib = ctypes.CDLL(str(compile_source(source, "uar_test_trig_short")))
    x = np.concatenate([rng.uniform(-np.pi / 4, np.pi / 4, 10_000),
                        np.pi / 4 + rng.uniform(-1e-9, 1e-9, 5_000),
                        -np.pi / 4 + rng.uniform(-1e-9, 1e-9, 5_000), [0.0, -0.0]])
    n = len(x)
    outs = [np.empty(n) for _ in range(4)]
    k0 = np.empty(n, dtype=np.int32)
    ptr = lambda a: a.ctypes.data_as(ctypes.c_void_p)   # noqa: E731
    lib.both(ptr(x), *map(ptr, outs), ptr(k0), ctypes.c_int(n))
    short = k0.astype(bool)
    assert 10_000 <= short.sum() < n                    # both sides of the boundary were drawn
    for fast, full in ((outs[0], outs[2]), (outs[1], outs[3])):
        assert np.array_equal(fast[short].view(np.int64), full[short].view(np.int64))
    assert np.signbit(outs[0][-1]) and np.signbit(outs[2][-1])      # sin(-0) = -0 on both paths
