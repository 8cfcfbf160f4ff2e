"""Euler-Lagrange dynamics (Eqs. 10-19) against Pinocchio's recursive algorithms.

The Lagrangian model is derived from the energies alone (no recursion, no
Pinocchio); here it meets Pinocchio's crba, computeCoriolisMatrix,
computeGeneralizedGravity and rnea at N_STATES seeded random states, with and
without payload, at relative tolerance RTOL.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import uar_pin
from uar_pin.dynamics.lagrange import lagrange_functions

from conftest import N_STATES, assert_rel, random_configuration

ERRORS: dict[str, float] = {}


@pytest.fixture(scope="module")
def L():
    return lagrange_functions(uar_pin.default_params())


@pytest.mark.parametrize("payload", ["none", "random"])
def test_lagrange_matches_pinocchio(L, payload):
    rng = np.random.default_rng(11 if payload == "none" else 12)
    model0 = uar_pin.load_robot(root="euler").model
    for _ in range(N_STATES):
        mp = 0.0 if payload == "none" else float(rng.uniform(0.0, 0.5))
        model = uar_pin.load_robot(root="euler", payload_mass=mp).model
        data = model.createData()
        q = random_configuration(model0, rng)
        dq, ddq = rng.normal(size=8), rng.normal(size=8)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, data, q, dq)
        checks = {
            "M (Hessian of K)": (L["M"](q, mp), M),
            "M (Eq. 17)": (L["M17"](q, mp), M),
            "C (Christoffel)": (L["C"](q, dq, mp), C),
            "C dq (Eq. 18)": (np.asarray(L["Cdq"](q, dq, mp)).ravel(), C @ dq),
            "G (Eq. 19)": (np.asarray(L["G"](q, mp)).ravel(), pin.computeGeneralizedGravity(model, data, q)),
            "inverse dynamics (Eq. 16)": (np.asarray(L["rnea"](q, dq, ddq, mp)).ravel(), pin.rnea(model, data, q, dq, ddq)),
        }
        for what, (lag, ref) in checks.items():
            key = f"lagrange payload={payload}: {what}"
            ERRORS[key] = max(ERRORS.get(key, 0.0), assert_rel(np.asarray(lag), ref, what=key))


def test_energy_is_consistent(L, rng):
    """K = 1/2 dq^T M dq, and U changes by m_total g dz when the robot is lifted by dz."""
    p = uar_pin.default_params()
    model = uar_pin.load_robot().model
    for _ in range(20):
        q = random_configuration(model, rng)
        dq = rng.normal(size=8)
        K = float(L["K"](q, dq, 0.3))
        assert_rel(K, 0.5 * dq @ np.asarray(L["M"](q, 0.3)) @ dq, what="K")
        lifted = q.copy()
        lifted[2] += 0.5
        dU = float(L["U"](lifted, 0.3)) - float(L["U"](q, 0.3))
        assert_rel(dU, (p.total_mass + 0.3) * p.gravity * 0.5, what="U")


def test_mdot_minus_2c_is_skew(L, rng):
    """The Christoffel C makes dM/dt - 2C skew symmetric (exact symbolic dM/dt)."""
    q = ca.SX.sym("q", 8)
    dq = ca.SX.sym("dq", 8)
    N = ca.jtimes(L["M"](q, 0.3), q, dq) - 2 * L["C"](q, dq, 0.3)
    f = ca.Function("N", [q, dq], [N + N.T])
    model = uar_pin.load_robot().model
    for _ in range(20):
        out = np.asarray(f(random_configuration(model, rng), rng.normal(size=8)))
        assert np.abs(out).max() < 1e-12
