"""Euler-Lagrange dynamics of the aerial robot, Eqs. 10-19, from the energies.

Independent of the recursive algorithms of :mod:`uar_pin.dynamics.twin` and of
Pinocchio: the energies of Eqs. 12-15 are written from the paper's
kinematics (:mod:`uar_pin.dynamics.kinematics`, Eqs. 2-9) and the parameters, and
CasADi's symbolic differentiation gives

* ``M(q)`` as the Hessian of the kinetic energy in ``q_dot`` (and, as a
  check, the explicit sum of Eq. 17),
* ``C(q, q_dot)`` from the Christoffel symbols of M (so ``dM/dt - 2C`` is
  skew symmetric), and ``C q_dot`` by Eq. 18,
* ``G(q) = dU/dq`` (Eq. 19).

Only for the Euler root (``q`` of Eq. 1), where ``v = q_dot`` and the
Christoffel C is the one Pinocchio computes. The payload is a point mass at
the end effector, an input of every function.

Two notes on the paper's formulas: Eq. 13 writes the hub's rotational energy
as ``1/2 dOmega^T T^T T R I_B R^T T dOmega``; the energy is
``1/2 omega^T (R_B I_B R_B^T) omega`` with ``omega = T dOmega`` (one ``T`` too
many in print). Eq. 14 likewise is ``1/2 omega_i^T (R_i I_i R_i^T) omega_i``
with ``R_i`` the world orientation of the axes in which Table 1 gives ``I_i``.
"""

from __future__ import annotations

import casadi as ca

from .kinematics import arm_frames, link_com_positions, rotation_zyx, stacked_matrices
from ..robot.params import VehicleParams

__all__ = ["energies", "lagrange_functions"]


def _vee(W):
    """omega from the skew matrix ``S(omega) = dR/dt R^T``."""
    return ca.vertcat(W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]) / 2


def energies(p: VehicleParams, q, dq, payload_mass):
    """Kinetic and potential energy (J) of hub, links and payload (Eqs. 12-15), and Eq. 17's M.

    The kinetic energy is written from velocities obtained by differentiating
    positions and orientations in time (``dp/dt = dp/dq dq``,
    ``S(omega) = dR/dt R^T``), not from Eq. 9's matrices, so that comparing
    its Hessian with Eq. 17's ``M17`` (built from A1...A4) checks Eq. 9 too.

    Parameters
    ----------
    p : VehicleParams
    q, dq : casadi.SX (8,)
        Coordinates of Eq. 1 and their rates.
    payload_mass : casadi.SX scalar
        Point mass at the end effector, kg.

    Returns
    -------
    K, U, M17
        Kinetic energy (J), potential energy (J), and the mass matrix as the
        sum of Eq. 17.
    """
    g = p.gravity
    e3 = ca.DM([0, 0, 1])
    R = rotation_zyx(q[3], q[4], q[5])
    Theta = q[6:8]

    def kinetic(mass, inertia, position, rotation):
        v = ca.jtimes(position, q, dq)
        omega = _vee(ca.mtimes(ca.jtimes(rotation, q, dq), rotation.T))
        return 0.5 * mass * ca.dot(v, v) + 0.5 * ca.mtimes([omega.T, rotation, inertia, rotation.T, omega])

    A = stacked_matrices(p, q)
    I_B = ca.diag(ca.DM(p.body.inertia))
    K = kinetic(p.body.mass, I_B, q[0:3], R)                                  # Eq. 13
    U = p.body.mass * g * ca.dot(e3, q[0:3])                                  # Eq. 15
    M17 = (p.body.mass * ca.mtimes(A["A1"].T, A["A1"])
           + ca.mtimes([A["A2"].T, R, I_B, R.T, A["A2"]]))                   # Eq. 17
    for link, (R_i_b, pos_b), A3, A4 in zip(p.arm.links, link_com_positions(p, Theta), A["A3"], A["A4"]):
        R_i = ca.mtimes(R, R_i_b)
        I_i = ca.diag(ca.DM(link.inertia))
        position = q[0:3] + ca.mtimes(R, pos_b)                               # Eq. 6
        K += kinetic(link.mass, I_i, position, R_i)                           # Eq. 14
        U += link.mass * g * ca.dot(e3, position)
        M17 += link.mass * ca.mtimes(A3.T, A3) + ca.mtimes([A4.T, R_i, I_i, R_i.T, A4])
    ee = q[0:3] + ca.mtimes(R, arm_frames(p, Theta)[2][1])
    v_ee = ca.jtimes(ee, q, dq)
    K += 0.5 * payload_mass * ca.dot(v_ee, v_ee)
    U += payload_mass * g * ca.dot(e3, ee)
    M17 += payload_mass * ca.mtimes(A["A3_ee"].T, A["A3_ee"])
    return K, U, M17


def lagrange_functions(p: VehicleParams) -> dict[str, ca.Function]:
    """M, C, C q_dot, G and the inverse dynamics from Lagrange's equations (Eqs. 10, 16-19).

    Returns
    -------
    dict of casadi.Function
        ``"M"(q, payload_mass)``, ``"M17"(q, payload_mass)`` (the explicit
        sum of Eq. 17), ``"C"(q, dq, payload_mass)`` (Christoffel),
        ``"Cdq"(q, dq, payload_mass)`` (Eq. 18), ``"G"(q, payload_mass)``,
        ``"K"``/``"U"`` (J) and ``"rnea"(q, dq, ddq, payload_mass)`` =
        ``M ddq + C dq + G`` (Eq. 16).
    """
    q = ca.SX.sym("q", 8)
    dq = ca.SX.sym("dq", 8)
    ddq = ca.SX.sym("ddq", 8)
    mp = ca.SX.sym("payload_mass")
    K, U, M17 = energies(p, q, dq, mp)
    M = ca.hessian(K, dq)[0]
    # Christoffel symbols of the first kind: C_kj = sum_i 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) dq_i
    dM = [ca.jacobian(M[:, j], q) for j in range(8)]  # dM[j][k, i] = dM_kj / dq_i
    C = ca.SX.zeros(8, 8)
    for k in range(8):
        for j in range(8):
            C[k, j] = 0.5 * sum((dM[j][k, i] + dM[i][k, j] - dM[j][i, k]) * dq[i] for i in range(8))
    Mdot = ca.jtimes(M, q, dq)
    Cdq = ca.mtimes(Mdot, dq) - 0.5 * ca.gradient(ca.mtimes([dq.T, M, dq]), q)  # Eq. 18
    G = ca.gradient(U, q)  # Eq. 19
    tau = ca.mtimes(M, ddq) + Cdq + G
    return {
        "M": ca.Function("M_lagrange", [q, mp], [M], ["q", "payload_mass"], ["M"]),
        "M17": ca.Function("M_eq17", [q, mp], [M17], ["q", "payload_mass"], ["M"]),
        "C": ca.Function("C_lagrange", [q, dq, mp], [C], ["q", "dq", "payload_mass"], ["C"]),
        "Cdq": ca.Function("Cdq_lagrange", [q, dq, mp], [Cdq], ["q", "dq", "payload_mass"], ["Cdq"]),
        "G": ca.Function("G_lagrange", [q, mp], [G], ["q", "payload_mass"], ["G"]),
        "K": ca.Function("K", [q, dq, mp], [K], ["q", "dq", "payload_mass"], ["K"]),
        "U": ca.Function("U", [q, mp], [U], ["q", "payload_mass"], ["U"]),
        "rnea": ca.Function("rnea_lagrange", [q, dq, ddq, mp], [tau], ["q", "dq", "ddq", "payload_mass"], ["tau"]),
    }
