"""The CasADi twin against Pinocchio's numeric algorithms.

One check run over (robot, reference) pairs: this project's robot on both
roots (with a random payload mass as the symbolic input), four
example-robot-data robots (a fixed arm with revolute joints, one with
prismatic fingers on an unaligned axis, a free-flying quadrotor and a
free-flying quadruped), to show the twin is a general transcription, and the
four example aerial manipulators under ``urdf/`` (a quadrotor with a 1-joint
arm, a coaxial octorotor with a 3-joint arm, a tilted-rotor hexarotor with a
2-joint arm, a CAD-exported quadrotor with rotated inertias and joint frames),
each read by Pinocchio directly on a free-flyer root.
Each at N_STATES seeded random states, relative tolerance RTOL (conftest).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import uar_pin
from uar_pin.dynamics import twin

from conftest import N_STATES, REPO, assert_rel, erd_urdf, random_configuration

ERRORS: dict[str, float] = {}  # largest relative error per (case, quantity), printed at the end of the run


def record(case: str, what: str, err: float) -> None:
    key = f"{case}: {what}"
    ERRORS[key] = max(ERRORS.get(key, 0.0), err)


@dataclass
class Case:
    name: str
    reference: Callable[[float], pin.Model]  # payload mass (kg) -> numeric model
    subject: object                          # what dynamics_functions receives
    payload: bool


def _erd(path: str, freeflyer: bool) -> Callable[[float], pin.Model]:
    def build(_mp: float) -> pin.Model:
        urdf = str(erd_urdf(path))
        return pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer()) if freeflyer else pin.buildModelFromUrdf(urdf)
    return build


def _example(name: str) -> Callable[[float], pin.Model]:
    def build(_mp: float) -> pin.Model:
        return pin.buildModelFromXML((REPO / "urdf" / name).read_text(), pin.JointModelFreeFlyer())
    return build


CASES = {
    "uar-euler": lambda: Case("uar-euler", lambda mp: uar_pin.load_robot(root="euler", payload_mass=mp).model,
                              uar_pin.load_robot(root="euler"), True),
    "uar-freeflyer": lambda: Case("uar-freeflyer",
                                  lambda mp: uar_pin.load_robot(root="freeflyer", payload_mass=mp).model,
                                  uar_pin.load_robot(root="freeflyer"), True),
    "uar-euler-preloaded": lambda: Case(  # a Robot already carrying 0.3 kg: the input replaces it
        "uar-euler-preloaded", lambda mp: uar_pin.load_robot(root="euler", payload_mass=mp).model,
        uar_pin.load_robot(root="euler", payload_mass=0.3), True),
    "ur5": lambda: Case("ur5", _erd("ur_description/urdf/ur5_robot.urdf", False), None, False),
    "panda": lambda: Case("panda", _erd("panda_description/urdf/panda.urdf", False), None, False),
    "hector": lambda: Case("hector", _erd("hector_description/robots/quadrotor_base.urdf", True), None, False),
    "solo12": lambda: Case("solo12", _erd("solo_description/robots/solo12.urdf", True), None, False),
    "quad_arm1": lambda: Case("quad_arm1", _example("quad_arm1.urdf"), None, False),
    "x8_arm3": lambda: Case("x8_arm3", _example("x8_arm3.urdf"), None, False),
    "hex_tilt_arm2": lambda: Case("hex_tilt_arm2", _example("hex_tilt_arm2.urdf"), None, False),
    "cad_arm": lambda: Case("cad_arm", _example("cad_arm.urdf"), None, False),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    c = CASES[request.param]()
    if c.subject is None:
        c.subject = c.reference(0.0)
    return c


@pytest.fixture(scope="module")
def functions(case):
    return twin.dynamics_functions(case.subject)


def _states(case: Case, seed: int):
    rng = np.random.default_rng(seed)
    model0 = case.reference(0.0)
    for _ in range(N_STATES):
        mp = float(rng.uniform(0.0, 0.5)) if case.payload else 0.0
        yield (mp, random_configuration(model0, rng), rng.normal(size=model0.nv),
               rng.normal(size=model0.nv), rng.normal(size=model0.nv))


def _models_by_payload(case: Case):
    cache: dict[float, pin.Model] = {}

    def get(mp: float) -> pin.Model:
        if mp not in cache:
            cache[mp] = case.reference(mp)
        return cache[mp]
    return get


def test_dynamics_match_pinocchio(case, functions):
    """M (crba), C (computeCoriolisMatrix), G, nle, rnea and aba at seeded random states."""
    model_for = _models_by_payload(case)
    extra = lambda mp: [mp] if case.payload else []  # noqa: E731
    for mp, q, v, a, tau in _states(case, seed=1):
        model = model_for(mp)
        data = model.createData()
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T  # Pinocchio fills the upper triangle
        checks = {
            "M": (functions["M"](q, *extra(mp)), M),
            "C": (functions["C"](q, v, *extra(mp)), pin.computeCoriolisMatrix(model, data, q, v)),
            "G": (functions["G"](q, *extra(mp)), pin.computeGeneralizedGravity(model, data, q)),
            "nle": (functions["nle"](q, v, *extra(mp)), pin.nonLinearEffects(model, data, q, v)),
            "rnea": (functions["rnea"](q, v, a, *extra(mp)), pin.rnea(model, data, q, v, a)),
            "aba": (functions["aba"](q, v, tau, *extra(mp)), pin.aba(model, data, q, v, tau)),
        }
        for what, (sym, ref) in checks.items():
            ref = np.asarray(ref)
            record(case.name, what, assert_rel(np.asarray(sym).reshape(ref.shape), ref, what=f"{case.name} {what}"))


def test_frames_match_pinocchio(case):
    """Placements of every body frame and their Jacobians in LOCAL, WORLD and LOCAL_WORLD_ALIGNED."""
    model = case.reference(0.0)
    cmodel = twin.Model(model)
    q_sym = ca.SX.sym("q", model.nq)
    frames = [i for i, f in enumerate(model.frames) if f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)]
    refs = (pin.LOCAL, pin.WORLD, pin.LOCAL_WORLD_ALIGNED)
    d = cmodel.createData()
    placements = twin.framesForwardKinematics(cmodel, d, q_sym)
    outputs = []
    for fid in frames:
        R, p = placements[fid]
        outputs += [R, p] + [twin.computeFrameJacobian(cmodel, d, q_sym, fid, rf) for rf in refs]
    f = ca.Function("frames", [q_sym], outputs)
    rng = np.random.default_rng(2)
    data = model.createData()
    for _ in range(N_STATES):
        q = random_configuration(model, rng)
        out = f(q)
        pin.framesForwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)
        k = 0
        for fid in frames:
            name = model.frames[fid].name
            record(case.name, "frame rotation", assert_rel(out[k], data.oMf[fid].rotation, what=f"R {name}"))
            record(case.name, "frame position", assert_rel(np.asarray(out[k + 1]).ravel(), data.oMf[fid].translation,
                                                           what=f"p {name}"))
            for j, rf in enumerate(refs):
                ref = pin.getFrameJacobian(model, data, fid, rf)
                record(case.name, f"frame Jacobian {rf.name}", assert_rel(out[k + 2 + j], ref, what=f"J {name} {rf}"))
            k += 5


def test_coriolis_convention(case, functions):
    """dM/dt - 2 C is skew symmetric (Pinocchio's convention), dM/dt along the motion q(t) = q (+) v t."""
    rng = np.random.default_rng(3)
    model = case.reference(0.0)
    extra = [0.2] if case.payload else []
    h = 1e-6
    for _ in range(10):
        q = random_configuration(model, rng)
        v = rng.normal(size=model.nv)
        Mp = np.asarray(functions["M"](pin.integrate(model, q, v * h), *extra))
        Mm = np.asarray(functions["M"](pin.integrate(model, q, -v * h), *extra))
        Mdot = (Mp - Mm) / (2 * h)  # central difference: error O(h^2) ~ 1e-12, rounding ~ 1e-10
        N = Mdot - 2 * np.asarray(functions["C"](q, v, *extra))
        assert_rel(N + N.T, np.zeros_like(N), rtol=1e-6 * max(1.0, np.abs(Mdot).max()), what="Mdot - 2C skew")


def test_unsupported_joint_is_named():
    model = pin.Model()
    model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "slider")
    with pytest.raises(twin.UnsupportedJointError, match="'slider' is a JointModelPlanar"):
        twin.dynamics_functions(model)


def test_plain_model_has_no_payload_input():
    F = twin.dynamics_functions(uar_pin.load_robot().model)
    assert F["aba"].name_in() == ["q", "v", "tau"]
    F = twin.dynamics_functions(uar_pin.load_robot())
    assert F["aba"].name_in() == ["q", "v", "tau", "payload_mass"]
    assert F["M"].name_in() == ["q", "payload_mass"]


def test_frame_functions_match_pinocchio(rng):
    robot = uar_pin.load_robot(root="freeflyer")
    f = twin.frame_functions(robot, "ee", twin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    model, data = robot.model, robot.model.createData()
    fid = robot.ee_frame_id
    for _ in range(N_STATES):
        q = random_configuration(model, rng)
        R, p = f["placement"](q)
        J = f["jacobian"](q)
        pin.framesForwardKinematics(model, data, q)
        assert_rel(R, data.oMf[fid].rotation, what="R ee")
        assert_rel(np.asarray(p).ravel(), data.oMf[fid].translation, what="p ee")
        assert_rel(J, pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED), what="J ee")
    with pytest.raises(ValueError, match="frame 'nope'"):
        twin.frame_functions(robot, "nope")


@pytest.mark.parametrize("robot_file", [None, "quad_arm1.toml", "x8_arm3.toml", "hex_tilt_arm2.toml", "cad_arm.toml"])
def test_euler_root_chain_is_solved_at_once(robot_file):
    """On the Euler root every robot has the massless root chain (x, y, z, yaw, pitch, roll, the hub last) that
    ``aba`` solves in one 6 x 6 step in the hub's frame, and that step is ``pinocchio.aba`` at seeded random
    states, pitch up to +-1.45 rad (S^-1 holds 1 / cos(pitch)), with random generalized forces, relative RTOL."""
    robot = (uar_pin.load_robot(root="euler") if robot_file is None else
             uar_pin.load_robot(robot_file=REPO / "urdf" / robot_file, root="euler"))
    model, data = robot.model, robot.model.createData()
    name = robot_file or "paper"
    cmodel = twin.Model(model)
    assert twin._massless_root_chain(cmodel) == 6
    q, v, tau = ca.SX.sym("q", model.nq), ca.SX.sym("v", model.nv), ca.SX.sym("tau", model.nv)
    f = ca.Function("aba", [q, v, tau], [twin.aba(cmodel, cmodel.createData(), q, v, tau)])
    rng = np.random.default_rng(11)
    for _ in range(N_STATES):
        qn = random_configuration(model, rng)
        qn[4] = rng.uniform(-1.45, 1.45)                                # pitch
        vn, tn = rng.normal(size=model.nv), rng.normal(scale=5.0, size=model.nv)
        ref = pin.aba(model, data, qn, vn, tn)
        record(name, "aba on the Euler root chain", assert_rel(np.asarray(f(qn, vn, tn)).ravel(), ref,
                                                                what=f"{name} aba"))


def test_root_chain_needs_the_six_massless_joints():
    """Fixed-base arms and free-flyer roots keep the joint-by-joint ABA (no massless chain to solve at once)."""
    ur5 = pin.buildModelFromUrdf(str(erd_urdf("ur_description/urdf/ur5_robot.urdf")))
    assert twin._massless_root_chain(twin.Model(ur5)) == 0
    assert twin._massless_root_chain(twin.Model(uar_pin.load_robot(root="freeflyer").model)) == 0


def test_block_solve_of_a_symmetric_positive_definite_six_by_six(rng):
    """``_solve_spd6`` (Schur complement, Cramer 3 x 3 inverses) against ``numpy.linalg.solve`` on seeded random
    SPD matrices of condition up to ~1e4 (a free body's articulated inertia: masses ~1 kg, inertias ~1e-2 kg m^2),
    relative 1e-11."""
    D, b = ca.SX.sym("D", 6, 6), ca.SX.sym("b", 6)
    sym = (D + D.T) / 2
    f = ca.Function("solve", [D, b], [twin._solve_spd6(sym, b)])
    for _ in range(200):
        A = rng.normal(size=(6, 6))
        scale = np.diag(np.concatenate([rng.uniform(0.5, 3.0, 3), rng.uniform(5e-3, 5e-2, 3)]))
        Dn = scale @ (A @ A.T / 6 + np.eye(6)) @ scale
        bn = rng.normal(size=6)
        x = np.asarray(f(Dn, bn)).ravel()
        assert_rel(x, np.linalg.solve(Dn, bn), rtol=1e-11, what="_solve_spd6")


@pytest.mark.parametrize("which", ["paper-euler", "paper-freeflyer", "x8-euler", "ur5"])
def test_aba_with_external_wrenches_matches_pinocchio(which, rng):
    """``aba(..., fext)`` is ``pinocchio.aba(model, data, q, v, tau, fext)`` (wrenches in the joints' frames) at
    seeded random states: wrenches on every joint with a body, and on the Euler root the chain's own massless
    joints too (which make ``aba`` take the joint-by-joint path), relative RTOL."""
    model = {"paper-euler": lambda: uar_pin.load_robot(root="euler").model,
             "paper-freeflyer": lambda: uar_pin.load_robot(root="freeflyer").model,
             "x8-euler": lambda: uar_pin.load_robot(robot_file=REPO / "urdf" / "x8_arm3.toml", root="euler").model,
             "ur5": lambda: pin.buildModelFromUrdf(str(erd_urdf("ur_description/urdf/ur5_robot.urdf")))}[which]()
    data, cmodel = model.createData(), twin.Model(model)
    loaded = [i for i in range(1, model.njoints) if model.inertias[i].mass > 0]
    sets = [loaded] + ([[2, 4] + loaded] if which.endswith("euler") else [])
    q, v, tau = ca.SX.sym("q", model.nq), ca.SX.sym("v", model.nv), ca.SX.sym("tau", model.nv)
    for joints in sets:
        W = {i: ca.SX.sym(f"f{i}", 6) for i in joints}
        f = ca.Function("aba", [q, v, tau, *W.values()], [twin.aba(cmodel, cmodel.createData(), q, v, tau, fext=W)])
        for _ in range(N_STATES // 4):
            qn, vn, tn = random_configuration(model, rng), rng.normal(size=model.nv), rng.normal(size=model.nv)
            wn = {i: rng.normal(scale=3.0, size=6) for i in joints}
            fext = pin.StdVec_Force()
            for i in range(model.njoints):
                fext.append(pin.Force(wn[i]) if i in wn else pin.Force.Zero())
            ref = pin.aba(model, data, qn, vn, tn, fext)
            err = assert_rel(np.asarray(f(qn, vn, tn, *wn.values())).ravel(), ref, what=f"{which} aba with fext")
            record(which, f"aba with fext on {len(joints)} joints", err)


def test_aba_rejects_a_wrench_on_no_joint():
    model = uar_pin.load_robot().model
    cmodel = twin.Model(model)
    with pytest.raises(ValueError, match="fext"):
        twin.aba(cmodel, cmodel.createData(), np.zeros(model.nq), np.zeros(model.nv), np.zeros(model.nv),
                 fext={model.njoints: np.zeros(6)})


def test_three_by_three_inverse_takes_the_transpose_of_a_rotation_only(rng):
    """``_inverse3``: a symbolic rotation's inverse is its transpose (exactly: no arithmetic); a matrix that is not
    one (the Euler-rate matrix) is inverted by cofactors, to 1e-13 of numpy's inverse at seeded angles."""
    from uar_pin.dynamics import spatial as sp

    a, b = ca.SX.sym("a"), ca.SX.sym("b")
    R = ca.mtimes(sp.rotation_about(np.array([0.0, 0.0, 1.0]), ca.cos(a), ca.sin(a)),
                  sp.rotation_about(np.array([0.0, 1.0, 0.0]), ca.cos(b), ca.sin(b)))
    assert ca.is_equal(twin._inverse3(R), R.T, 2)
    E = ca.vertcat(ca.horzcat(-ca.sin(b), 0, 1), ca.horzcat(ca.cos(b) * ca.sin(a), ca.cos(a), 0),
                   ca.horzcat(ca.cos(b) * ca.cos(a), -ca.sin(a), 0))
    f = ca.Function("inv", [a, b], [twin._inverse3(E), E])
    for _ in range(50):
        inv, En = (np.array(m) for m in f(rng.uniform(-np.pi, np.pi), rng.uniform(-1.4, 1.4)))
        assert_rel(inv, np.linalg.inv(En), rtol=1e-13, what="_inverse3")
