"""Loading the robot: the two roots, the payload, and their agreement."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import uar_pin
from uar_pin.dynamics import kinematics as kin
from uar_pin.robot.model import ModelError

from conftest import N_STATES, REPO, assert_rel, random_configuration

ERRORS: dict[str, float] = {}


def test_euler_root_is_eq1():
    r = uar_pin.load_robot(root="euler")
    assert (r.model.nq, r.model.nv) == (8, 8)
    assert r.coordinate_names == ("x", "y", "z", "psi", "theta", "phi", "eps1", "eps2")
    assert list(r.model.names[1:7]) == ["x", "y", "z", "psi", "theta", "phi"]
    assert [j.shortname() for j in r.model.joints[1:7]] == [
        "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelRZ", "JointModelRY", "JointModelRX"]
    assert r.total_mass == pytest.approx(4.213, abs=1e-12)
    np.testing.assert_array_equal(r.model.gravity.linear, [0, 0, -9.81])


def test_freeflyer_root():
    r = uar_pin.load_robot(root="freeflyer")
    assert (r.model.nq, r.model.nv) == (9, 8)
    assert r.model.joints[1].shortname() == "JointModelFreeFlyer"
    assert r.total_mass == pytest.approx(4.213, abs=1e-12)


def test_file_and_generated_robot_are_the_same():
    a = uar_pin.load_robot()
    b = uar_pin.load_robot(REPO / "urdf" / "uar.urdf")
    assert a.urdf_text == b.urdf_text
    for ia, ib in zip(a.model.inertias, b.model.inertias):
        np.testing.assert_array_equal(ia.matrix(), ib.matrix())


def test_payload_is_a_point_mass_at_the_end_effector():
    r0 = uar_pin.load_robot()
    r = uar_pin.load_robot(payload_mass=0.3)
    assert r.total_mass == pytest.approx(r0.total_mass + 0.3, abs=1e-12)
    q = np.array([0, 0, 1.0, 0.2, -0.1, 0.3, -0.5, 0.4])
    c0 = pin.centerOfMass(r0.model, r0.model.createData(), q)
    c = pin.centerOfMass(r.model, r.model.createData(), q)
    data = r.model.createData()
    pin.framesForwardKinematics(r.model, data, q)
    ee = data.oMf[r.ee_frame_id].translation
    np.testing.assert_allclose(c, (r0.total_mass * c0 + 0.3 * ee) / r.total_mass, rtol=0, atol=1e-14)


def test_bad_arguments():
    with pytest.raises(ModelError, match="root='quaternion': expected one of"):
        uar_pin.load_robot(root="quaternion")
    with pytest.raises(ModelError, match="payload_mass=-0.1: expected a finite mass >= 0 kg"):
        uar_pin.load_robot(payload_mass=-0.1)
    with pytest.raises(ModelError, match="cannot read the URDF"):
        uar_pin.load_robot("/nonexistent/robot.urdf")


def test_euler_and_freeflyer_agree():
    """M_e = P^T M_ff P, G_e = P^T G_ff, and inverse dynamics through the velocity map P (v_ff = P dq)."""
    fe = uar_pin.dynamics_functions(uar_pin.load_robot(root="euler"))
    ff = uar_pin.dynamics_functions(uar_pin.load_robot(root="freeflyer"))
    qs = ca.SX.sym("q", 8)
    dqs = ca.SX.sym("dq", 8)
    P = kin.freeflyer_velocity_map(qs)
    Pdot = ca.Function("Pdot", [qs, dqs], [ca.jtimes(P, qs, dqs)])
    Pf = ca.Function("P", [qs], [P])
    rng = np.random.default_rng(31)
    model = uar_pin.load_robot().model
    for _ in range(N_STATES):
        q = random_configuration(model, rng)
        q[4] = rng.uniform(-1.4, 1.4)  # away from the ZYX singularity
        dq, ddq = rng.normal(size=8), rng.normal(size=8)
        mp = float(rng.uniform(0, 0.5))
        qf = kin.freeflyer_configuration(q)
        Pn = np.asarray(Pf(q))
        Me = np.asarray(fe["M"](q, mp))
        Mf = np.asarray(ff["M"](qf, mp))
        ERRORS["roots: M_euler = P^T M_ff P"] = max(ERRORS.get("roots: M_euler = P^T M_ff P", 0),
                                                    assert_rel(Pn.T @ Mf @ Pn, Me, what="M"))
        Ge = np.asarray(fe["G"](q, mp)).ravel()
        Gf = np.asarray(ff["G"](qf, mp)).ravel()
        ERRORS["roots: G_euler = P^T G_ff"] = max(ERRORS.get("roots: G_euler = P^T G_ff", 0),
                                                  assert_rel(Pn.T @ Gf, Ge, what="G"))
        v, a = Pn @ dq, Pn @ ddq + np.asarray(Pdot(q, dq)) @ dq
        te = np.asarray(fe["rnea"](q, dq, ddq, mp)).ravel()
        tf = np.asarray(ff["rnea"](qf, v, a, mp)).ravel()
        ERRORS["roots: tau_euler = P^T tau_ff"] = max(ERRORS.get("roots: tau_euler = P^T tau_ff", 0),
                                                      assert_rel(Pn.T @ tf, te, what="rnea"))
