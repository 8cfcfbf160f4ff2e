"""``integrate`` / ``difference`` against Pinocchio's, and the Euler view against the Euler-root model.

Robots: this project's (free-flyer root) and example-robot-data's hector
quadrotor (free-flyer, no other joint) and solo12 (free-flyer, 12 revolute
joints), plus a hand-built model with every other joint kind. Each check at
N_STATES seeded random states, relative tolerance RTOL (conftest) unless a
test says otherwise; rotation steps |omega| dt are log-uniform from 1e-9 to
3 rad, with exact zeros and steps on both sides of the small-angle threshold.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import uar_pin
from uar_pin.dynamics import integrate as ig
from uar_pin.dynamics.kinematics import rotation_zyx
from uar_pin.dynamics.twin import UnsupportedJointError
from uar_pin.robot.model import reroot_euler
from uar_pin.sim.compile import compile_functions

from conftest import N_STATES, RTOL, assert_rel, erd_urdf, random_configuration

ERRORS: dict[str, float] = {}
UNIT_TOL = 1e-15   # | |quaternion| - 1 | after integrate (a few ulp)


def record(key: str, err: float) -> None:
    ERRORS[key] = max(ERRORS.get(key, 0.0), err)


def _erd_models(path: str):
    urdf = str(erd_urdf(path))
    return pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer()), reroot_euler(pin.buildModelFromUrdf(urdf))


ROBOTS = {
    "uar": lambda: (uar_pin.load_robot(root="freeflyer").model, uar_pin.load_robot(root="euler").model),
    "hector": lambda: _erd_models("hector_description/robots/quadrotor_base.urdf"),
    "solo12": lambda: _erd_models("solo_description/robots/solo12.urdf"),
}


class Symbolic:
    """The module's maps on one model as SX functions (what the plant and the generated C evaluate)."""

    def __init__(self, model: pin.Model):
        q0, q1, v = ca.SX.sym("q0", model.nq), ca.SX.sym("q1", model.nq), ca.SX.sym("v", model.nv)
        self.integrate = ca.Function("ff_integrate", [q0, v], [ig.integrate(model, q0, v)])
        self.difference = ca.Function("ff_difference", [q0, q1], [ig.difference(model, q0, q1)])
        if model.joints[1].shortname() == "JointModelFreeFlyer":
            qe, ve = ig.euler_view(model, q0, v)
            self.euler_view = ca.Function("euler_view", [q0, v], [qe, ve])
            qe_s, ve_s = ca.SX.sym("qe", model.nq - 1), ca.SX.sym("ve", model.nv)
            qf, vf = ig.freeflyer_state(model, qe_s, ve_s)
            self.freeflyer_state = ca.Function("freeflyer_state", [qe_s, ve_s], [qf, vf])
            self.P = ca.Function("P", [qe_s], [ca.jacobian(vf, ve_s)])  # v_ff = P(q_euler) v_euler


@pytest.fixture(scope="module", params=list(ROBOTS))
def robot(request):
    ff, euler = ROBOTS[request.param]()
    return request.param, ff, euler, Symbolic(ff)


def n(x) -> np.ndarray:
    return np.asarray(x, dtype=float).ravel()


def rotation_steps(rng: np.random.Generator, count: int, high: float = 3.0) -> np.ndarray:
    """|omega| dt (rad): an exact zero, both sides of SMALL_ANGLE, then log-uniform from 1e-9 to ``high``."""
    t = ig.SMALL_ANGLE
    fixed = np.array([0.0, 1e-9, t * (1 - 1e-9), t, t * (1 + 1e-9), high])
    return np.concatenate([fixed, 10 ** rng.uniform(-9, np.log10(high), count - fixed.size)])


def random_step(model: pin.Model, rng: np.random.Generator, angle: float) -> np.ndarray:
    """A tangent step: free-flyer linear part ~ N(0, 1) m, rotation vector of norm ``angle`` rad, joints ~ N(0, 1)."""
    v = rng.normal(size=model.nv)
    axis = rng.normal(size=3)
    v[3:6] = angle * axis / np.linalg.norm(axis)
    return v


def test_integrate_matches_pinocchio(robot, rng):
    name, model, _, f = robot
    for angle in rotation_steps(rng, N_STATES):
        q, v = random_configuration(model, rng), random_step(model, rng, angle)
        out = n(f.integrate(q, v))
        record(f"{name}: integrate vs pin.integrate", assert_rel(out, pin.integrate(model, q, v), what="integrate"))
        unit = abs(np.linalg.norm(out[3:7]) - 1.0)
        record(f"{name}: | |quat| - 1 | after integrate", unit)
        assert unit <= UNIT_TOL, f"|quat| - 1 = {unit:.1e} at |omega| dt = {angle:.1e}"


def test_integrate_beyond_pi_keeps_pinocchio_sign(robot, rng):
    """|omega| dt in (pi, 2 pi): the quaternion stays in q0's hemisphere (Pinocchio's sign rule)."""
    name, model, _, f = robot
    for angle in rng.uniform(np.pi + 1e-3, 2 * np.pi - 1e-3, 20):
        q, v = random_configuration(model, rng), random_step(model, rng, angle)
        out = n(f.integrate(q, v))
        assert np.dot(out[3:7], q[3:7]) >= 0
        record(f"{name}: integrate vs pin.integrate, |omega| dt > pi",
               assert_rel(out, pin.integrate(model, q, v), what="integrate beyond pi"))


def test_difference_matches_pinocchio(robot, rng):
    """Far apart (random q0, q1: any relative rotation) and close (q1 = q0 (+) v): equal to pin.difference,
    and ``difference(q0, integrate(q0, v)) = v`` (|omega| dt < pi)."""
    name, model, _, f = robot
    for angle in rotation_steps(rng, N_STATES):
        q0, q1 = random_configuration(model, rng), random_configuration(model, rng)
        record(f"{name}: difference vs pin.difference (far)",
               assert_rel(n(f.difference(q0, q1)), pin.difference(model, q0, q1), what="difference far"))
        v = random_step(model, rng, angle)
        q1 = pin.integrate(model, q0, v)
        d = n(f.difference(q0, q1))
        record(f"{name}: difference vs pin.difference (near)",
               assert_rel(d, pin.difference(model, q0, q1), what="difference near"))
        record(f"{name}: difference(q0, integrate(q0, v)) - v",
               assert_rel(n(f.difference(q0, f.integrate(q0, v))), v, what="round trip"))


def test_integrate_renormalises_a_drifted_quaternion(rng):
    """A quaternion 1e-6 off unit norm (drift) comes back unit, for a zero and a finite step."""
    model = uar_pin.load_robot(root="freeflyer").model
    f = Symbolic(model)
    for angle in (0.0, 1e-9, 0.5):
        q = random_configuration(model, rng)
        q[3:7] *= 1 + 1e-6
        out = n(f.integrate(q, random_step(model, rng, angle)))
        assert abs(np.linalg.norm(out[3:7]) - 1.0) <= UNIT_TOL


def _every_joint_model() -> pin.Model:
    """Free-flyer root, then spherical, unbounded revolute, unaligned revolute and prismatic, translation."""
    m = pin.Model()
    parent = m.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    for name, joint in (("ball", pin.JointModelSpherical()), ("wheel", pin.JointModelRUBZ()),
                        ("hinge", pin.JointModelRevoluteUnaligned(axis)),
                        ("slider", pin.JointModelPrismaticUnaligned(axis)),
                        ("shift", pin.JointModelTranslation()), ("knee", pin.JointModelRX())):
        parent = m.addJoint(parent, joint, pin.SE3(np.eye(3), np.array([0.1, 0.0, 0.0])), name)
        m.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
    m.name = "every-joint"
    return m


def test_every_joint_kind_matches_pinocchio(rng):
    model = _every_joint_model()
    f = Symbolic(model)
    ball = model.joints[model.getJointId("ball")]
    for angle in rotation_steps(rng, N_STATES):
        q0, q1 = random_configuration(model, rng), random_configuration(model, rng)
        v = random_step(model, rng, angle)
        v[ball.idx_v:ball.idx_v + 3] = random_step(model, rng, angle)[3:6]
        record("every joint: integrate vs pin.integrate",
               assert_rel(n(f.integrate(q0, v)), pin.integrate(model, q0, v), what="integrate"))
        record("every joint: difference vs pin.difference",
               assert_rel(n(f.difference(q0, q1)), pin.difference(model, q0, q1), what="difference"))


def test_unsupported_joint_is_named():
    m = pin.Model()
    m.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    m.addJoint(1, pin.JointModelPlanar(), pin.SE3.Identity(), "slider")
    with pytest.raises(UnsupportedJointError, match="'slider' is a JointModelPlanar"):
        ig.integrate(m, pin.neutral(m), np.zeros(m.nv))
    fixed = pin.buildModelFromUrdf(str(erd_urdf("ur_description/urdf/ur5_robot.urdf")))
    with pytest.raises(UnsupportedJointError, match="joint 1 = JointModelRZ: expected a JointModelFreeFlyer root"):
        ig.euler_view(fixed, pin.neutral(fixed), np.zeros(fixed.nv))


def test_zyx_from_quaternion(rng):
    """``rotation_zyx(zyx_from_quaternion(q))`` is q's rotation, for any scale of q; the angles are in range."""
    for _ in range(N_STATES):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        angles = [float(a) for a in ig.zyx_from_quaternion(*(rng.uniform(0.1, 10) * quat))]
        R = np.asarray(rotation_zyx(*angles))
        record("zyx_from_quaternion: Rz Ry Rx vs quaternion matrix",
               assert_rel(R, pin.Quaternion(quat[3], *quat[:3]).matrix(), what="R"))
        assert abs(angles[1]) <= np.pi / 2 and max(abs(angles[0]), abs(angles[2])) <= np.pi
        back = n(ig.quaternion_from_zyx(*angles))
        record("quaternion_from_zyx(zyx_from_quaternion(q)) = +-q",
               assert_rel(np.sign(back @ quat) * back, quat, what="quaternion round trip"))


def _away_from_singularity(model, rng, f):
    """A random free-flyer state with |theta| <= 1.4 rad (ZYX's singularity is at pi/2), and its Euler view."""
    while True:
        q, v = random_configuration(model, rng), rng.normal(size=model.nv)
        qe, ve = (n(x) for x in f.euler_view(q, v))
        if abs(qe[4]) <= 1.4:
            return q, v, qe, ve


def test_euler_view_round_trips(robot, rng):
    """freeflyer_state(euler_view(q, v)) = (+-q, v), and euler_view(freeflyer_state(qe, ve)) = (qe, ve)
    for Euler angles in range (|psi|, |phi| < pi, |theta| < pi/2)."""
    name, model, _, f = robot
    for _ in range(N_STATES):
        q, v, qe, ve = _away_from_singularity(model, rng, f)
        qb, vb = (n(x) for x in f.freeflyer_state(qe, ve))
        qb[3:7] *= np.sign(qb[3:7] @ q[3:7])
        record(f"{name}: freeflyer_state(euler_view(q, v))", max(assert_rel(qb, q, what="q"),
                                                                  assert_rel(vb, v, what="v")))
        qe = np.r_[qe[:3], rng.uniform(-3.1, 3.1), rng.uniform(-1.5, 1.5), rng.uniform(-3.1, 3.1), qe[6:]]
        qf, vf = f.freeflyer_state(qe, ve)
        qe2, ve2 = (n(x) for x in f.euler_view(qf, vf))
        record(f"{name}: euler_view(freeflyer_state(qe, ve))", max(assert_rel(qe2, qe, what="qe"),
                                                                    assert_rel(ve2, ve, what="ve")))


def test_euler_view_is_the_euler_root_model(robot, rng):
    """The Euler-root model at (q_euler, v_euler) places and moves every URDF frame as the free-flyer model at
    (q, v) does, and its mass matrix is ``P^T M_ff P`` with ``v = P v_euler``."""
    name, model, euler, f = robot
    data, edata = model.createData(), euler.createData()
    shared = [fr.name for fr in model.frames if fr.name != "root_joint" and euler.existFrame(fr.name)]
    assert len(shared) >= 2
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for _ in range(N_STATES):
        q, v, qe, ve = _away_from_singularity(model, rng, f)
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        pin.forwardKinematics(euler, edata, qe, ve)
        pin.updateFramePlacements(euler, edata)
        for frame in shared:
            i, k = model.getFrameId(frame), euler.getFrameId(frame)
            record(f"{name}: frame placements, Euler view vs Euler root",
                   assert_rel(edata.oMf[k].homogeneous, data.oMf[i].homogeneous, what=f"oMf {frame}"))
            record(f"{name}: frame velocities (local world-aligned), Euler view vs Euler root",
                   assert_rel(pin.getFrameVelocity(euler, edata, k, LWA).vector,
                              pin.getFrameVelocity(model, data, i, LWA).vector, what=f"velocity {frame}"))
        P = np.asarray(f.P(qe))
        record(f"{name}: v = P v_euler", assert_rel(P @ ve, v, what="P"))
        Mf, Me = pin.crba(model, data, q), pin.crba(euler, edata, qe)
        Mf, Me = np.triu(Mf) + np.triu(Mf, 1).T, np.triu(Me) + np.triu(Me, 1).T
        record(f"{name}: M_euler = P^T M_ff P", assert_rel(P.T @ Mf @ P, Me, what="M"))


def test_compiled_integrate_matches_casadi(rng):
    """integrate and its Jacobian in v, generated as C and compiled: equal to the CasADi evaluation (relative
    1e-12), finite at omega = 0 exactly; the Jacobian at v = 0 equals central differences of pin.integrate
    (step 1e-6, relative 1e-8)."""
    model = uar_pin.load_robot(root="freeflyer").model
    q, v = ca.SX.sym("q", model.nq), ca.SX.sym("v", model.nv)
    out = ig.integrate(model, q, v)
    f = ca.Function("uar_ff_integrate", [q, v], [out])
    J = ca.Function("uar_ff_integrate_dv", [q, v], [ca.densify(ca.jacobian(out, v))])
    compiled = compile_functions([f, J], "test_integrate")
    cf, cJ = compiled["uar_ff_integrate"], compiled["uar_ff_integrate_dv"]
    for angle in rotation_steps(rng, 50):
        q0, dv = random_configuration(model, rng), random_step(model, rng, angle)
        (from_c,) = cf(q0, dv)
        assert np.all(np.isfinite(from_c))
        record("compiled integrate: C vs CasADi", assert_rel(from_c, n(f(q0, dv)), rtol=1e-12, what="C"))
        (jac_c,) = cJ(q0, dv)
        expected = np.asarray(J(q0, dv))
        assert np.all(np.isfinite(jac_c))
        record("compiled integrate_dv: C vs CasADi",
               assert_rel(jac_c.reshape(expected.shape[::-1]).T, expected, rtol=1e-12, what="C Jacobian"))
    h = 1e-6
    for _ in range(10):
        q0 = random_configuration(model, rng)
        (jac_c,) = cJ(q0, np.zeros(model.nv))
        fd = np.column_stack([(pin.integrate(model, q0, h * e) - pin.integrate(model, q0, -h * e)) / (2 * h)
                              for e in np.eye(model.nv)])
        record("integrate_dv at v = 0 vs central differences of pin.integrate",
               assert_rel(jac_c.reshape(fd.shape[::-1]).T, fd, rtol=1e-8, what="Jacobian at 0"))


def _reference_exp_log(q0, v):
    """q0 (+) v and its log back, for a lone free-flyer, from the closed forms in NumPy's long double (no series).

    The forms' own cancellation (``t - sin t``, ``1/t^2 - cot(t/2)/(2t)``) costs ``eps_ld / t^2`` on a coefficient
    that multiplies ``t^2``: about 1e-19 on the result (x86-64's 64-bit mantissa; more where long double is quad).
    """
    L = np.longdouble
    q0, v = q0.astype(L), v.astype(L)

    def mul(a, b):
        return np.r_[a[3] * b[:3] + b[3] * a[:3] + np.cross(a[:3], b[:3]), a[3] * b[3] - a[:3] @ b[:3]]

    def rotate(quat, x):
        uv = 2 * np.cross(quat[:3], x)
        return x + quat[3] * uv + np.cross(quat[:3], uv)

    w, t = v[3:], np.sqrt(v[3:] @ v[3:])
    wxv = np.cross(w, v[:3])
    a = 2 * (np.sin(t / 2) / t) ** 2   # (1 - cos t)/t^2 without its cancellation
    b = (t - np.sin(t)) / t ** 3
    trans = v[:3] + a * wxv + b * np.cross(w, wxv)
    quat = mul(q0[3:], np.r_[np.sin(t / 2) / t * w, np.cos(t / 2)])
    q1 = np.r_[q0[:3] + rotate(q0[3:], trans), quat / np.sqrt(quat @ quat)]
    d = mul(np.r_[-q0[3:6], q0[6]], q1[3:])
    s = np.sqrt(d[:3] @ d[:3])
    t1 = 2 * np.arctan2(s, d[3])
    w1 = t1 / s * d[:3]
    p = rotate(np.r_[-q0[3:6], q0[6]], q1[:3] - q0[:3])
    beta = 1 / t1 ** 2 - d[3] / (2 * t1 * s)
    wxp = np.cross(w1, p)
    return q1.astype(float), np.r_[p - wxp / 2 + beta * np.cross(w1, wxp), w1].astype(float)


def test_small_angles_against_extended_precision(rng):
    """On a lone free-flyer, integrate and difference equal the closed forms evaluated in long double, relative
    1e-14, for |omega| dt from 1e-9 to 3 rad (the Taylor branches are exact to double precision). Pinocchio's
    own error against the same reference is recorded, not asserted."""
    model = pin.Model()
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    f = Symbolic(model)
    for angle in rotation_steps(rng, N_STATES)[1:]:   # the closed forms are 0/0 at exactly zero
        q0, v = random_configuration(model, rng), random_step(model, rng, angle)
        q1_ref, d_ref = _reference_exp_log(q0, v)
        q1 = pin.integrate(model, q0, v)
        record("lone free-flyer: integrate vs long double", assert_rel(n(f.integrate(q0, v)), q1_ref, rtol=1e-14))
        record("lone free-flyer: difference vs long double",
               assert_rel(n(f.difference(q0, q1_ref)), d_ref, rtol=1e-14))
        scale = max(1.0, np.abs(q1_ref).max())
        record("(not asserted) pin.integrate vs long double", np.abs(q1 - q1_ref).max() / scale)
        record("(not asserted) pin.difference vs long double",
               np.abs(pin.difference(model, q0, q1_ref) - d_ref).max() / max(1.0, np.abs(d_ref).max()))


# A C driver compiled into the same library: runs one generated function and reports which IEEE exceptions it
# raised (1 divide-by-zero, 2 invalid, 4 overflow). Both sides of every if_else are evaluated in the generated C,
# so a guard missing in the unused branch shows here even when the selected value is right.
_FP_DRIVER = r"""
#include <fenv.h>
#include <stdlib.h>
#include "test_integrate_fp.h"

typedef int (*fn_t)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);
typedef int (*work_t)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);

static int raised_by(fn_t f, work_t work, const double* a, const double* b, double* out) {
  casadi_int n_arg, n_res, n_iw, n_w;
  work(&n_arg, &n_res, &n_iw, &n_w);
  const casadi_real** arg = malloc(sizeof(casadi_real*) * (n_arg + 2));
  casadi_real** res = malloc(sizeof(casadi_real*) * (n_res + 1));
  casadi_int* iw = malloc(sizeof(casadi_int) * (n_iw + 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (n_w + 1));
  arg[0] = a; arg[1] = b; res[0] = out;
  feclearexcept(FE_ALL_EXCEPT);
  f(arg, res, iw, w, 0);
  int raised = fetestexcept(FE_DIVBYZERO | FE_INVALID | FE_OVERFLOW);
  free(arg); free(res); free(iw); free(w);
  return (raised & FE_DIVBYZERO ? 1 : 0) | (raised & FE_INVALID ? 2 : 0) | (raised & FE_OVERFLOW ? 4 : 0);
}

int fp_integrate(const double* q, const double* v, double* out) {
  return raised_by(fp_ff_integrate, fp_ff_integrate_work, q, v, out);
}
int fp_integrate_dv(const double* q, const double* v, double* out) {
  return raised_by(fp_ff_integrate_dv, fp_ff_integrate_dv_work, q, v, out);
}
int fp_difference(const double* q0, const double* q1, double* out) {
  return raised_by(fp_ff_difference, fp_ff_difference_work, q0, q1, out);
}
int fp_difference_dq1(const double* q0, const double* q1, double* out) {
  return raised_by(fp_ff_difference_dq1, fp_ff_difference_dq1_work, q0, q1, out);
}
"""


def test_generated_c_raises_no_floating_point_exception(rng):
    """At omega = 0 exactly, q1 = q0, a half turn and random states, the generated integrate, difference and their
    Jacobians raise no divide-by-zero, invalid or overflow flag (C99 <fenv.h>), and return finite numbers."""
    import ctypes

    from uar_pin.sim.compile import load_library

    model = uar_pin.load_robot(root="freeflyer").model
    q0, q1, v = ca.SX.sym("q0", model.nq), ca.SX.sym("q1", model.nq), ca.SX.sym("v", model.nv)
    qv, d = ig.integrate(model, q0, v), ig.difference(model, q0, q1)
    functions = [ca.Function("fp_ff_integrate", [q0, v], [qv]),
                 ca.Function("fp_ff_integrate_dv", [q0, v], [ca.densify(ca.jacobian(qv, v))]),
                 ca.Function("fp_ff_difference", [q0, q1], [d]),
                 ca.Function("fp_ff_difference_dq1", [q0, q1], [ca.densify(ca.jacobian(d, q1))])]
    # -O0: every operation of both branches is executed as written (an optimiser may sink a branch's division
    # under the branch, hiding its flag)
    lib, _ = load_library(functions, "test_integrate_fp", extra_source=_FP_DRIVER, flags=("-O0", "-fPIC", "-shared"))
    dptr = ctypes.POINTER(ctypes.c_double)

    def run(name: str, a: np.ndarray, b: np.ndarray, size: int) -> np.ndarray:
        fn = getattr(lib, name)
        fn.argtypes, fn.restype = [dptr, dptr, dptr], ctypes.c_int
        a, b, out = np.ascontiguousarray(a, float), np.ascontiguousarray(b, float), np.empty(size)
        flags = fn(a.ctypes.data_as(dptr), b.ctypes.data_as(dptr), out.ctypes.data_as(dptr))
        assert flags == 0, f"{name}({a}, {b}): raised IEEE flags {flags} (1 divide-by-zero, 2 invalid, 4 overflow)"
        assert np.all(np.isfinite(out)), name
        return out

    half_turn = random_configuration(model, rng)
    half_turn[3:7] = [0.0, 0.0, 0.0, 1.0]
    flipped = half_turn.copy()
    flipped[3:7] = [1.0, 0.0, 0.0, 0.0]   # pi about x from identity: quaternion w = 0
    cases = [(random_configuration(model, rng), np.zeros(model.nv)), (half_turn, flipped)]
    cases += [(random_configuration(model, rng), random_step(model, rng, a)) for a in rotation_steps(rng, 20)]
    for a, b in cases:
        if b.size == model.nv:      # (q, v): integrate, then difference back to it
            q = run("fp_integrate", a, b, model.nq)
            run("fp_integrate_dv", a, b, model.nq * model.nv)
            a, b = a, q
        run("fp_difference", a, b, model.nv)
        run("fp_difference_dq1", a, b, model.nv * model.nq)
        run("fp_difference", a, a, model.nv)
        run("fp_difference_dq1", a, a, model.nv * model.nq)
