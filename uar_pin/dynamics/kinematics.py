"""The paper's kinematics, Eqs. 2-9, written from the parameters (no Pinocchio).

Conventions (README, "Conventions"):

* World frame {I}: z up, gravity along -z. Body frame {B}: x forward, y left,
  z up, origin at the hub's CoM.
* ``q = [x, y, z, psi, theta, phi, eps1, eps2]`` (Eq. 1). Attitude is ZYX:
  ``R_B = Rz(psi) Ry(theta) Rx(phi)`` maps body to world coordinates.
* Eq. 4 writes ``omega = T dOmega/dt`` with ``Omega = [phi, theta, psi]``; this
  module's ``T`` multiplies the rates in *q's* order ``[dpsi, dtheta, dphi]``
  (the paper's matrix with its columns reversed), so that ``A2 q_dot`` works
  with q as Eq. 1 orders it.
* The arm is standard DH (Table 2) from DH frame 0, placed in the body frame by
  ``arm.base_position`` and ``arm.base_rpy_deg``; link i's inertia is given in
  DH frame i.

All functions accept NumPy or CasADi (SX/MX) arguments and return CasADi
expressions.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..robot.params import VehicleParams

__all__ = [
    "rot_x",
    "rot_y",
    "rot_z",
    "rotation_zyx",
    "euler_rate_matrix",
    "body_rate_matrix",
    "body_rate_matrix_inverse",
    "dh_transform",
    "arm_frames",
    "link_com_positions",
    "arm_jacobians",
    "stacked_matrices",
    "freeflyer_configuration",
    "freeflyer_velocity_map",
]


def rot_x(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def rot_y(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def rot_z(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def rotation_zyx(psi, theta, phi):
    """``R_B`` of Eqs. 2-3: body to world, ZYX Euler angles (rad)."""
    return ca.mtimes([rot_z(psi), rot_y(theta), rot_x(phi)])


def euler_rate_matrix(psi, theta, phi):
    """``T`` of Eq. 4 in q's order: ``omega_world = T @ [dpsi, dtheta, dphi]`` (rad/s).

    Columns: ``e_z``, ``Rz(psi) e_y``, ``Rz(psi) Ry(theta) e_x``.
    """
    cps, sps = ca.cos(psi), ca.sin(psi)
    cth, sth = ca.cos(theta), ca.sin(theta)
    return ca.vertcat(
        ca.horzcat(0, -sps, cps * cth),
        ca.horzcat(0, cps, sps * cth),
        ca.horzcat(1, 0, -sth),
    )


def body_rate_matrix(psi, theta, phi):
    """``R_B^T T`` of Eq. 5: ``omega_body = R_B^T T @ [dpsi, dtheta, dphi]``."""
    return ca.mtimes(rotation_zyx(psi, theta, phi).T, euler_rate_matrix(psi, theta, phi))


def body_rate_matrix_inverse(psi, theta, phi):
    """``(R_B^T T)^-1``: Euler rates ``[dpsi, dtheta, dphi]`` from the body rates ``[p, q, r]``.

    Closed form (singular where ``cos theta = 0``)::

        [[0, s_phi / c_theta, c_phi / c_theta],
         [0, c_phi,          -s_phi          ],
         [1, s_phi t_theta,   c_phi t_theta  ]]
    """
    sph, cph = ca.sin(phi), ca.cos(phi)
    cth, tth = ca.cos(theta), ca.tan(theta)
    return ca.vertcat(
        ca.horzcat(0, sph / cth, cph / cth),
        ca.horzcat(0, cph, -sph),
        ca.horzcat(1, sph * tth, cph * tth),
    )


def dh_transform(a, alpha, d, theta):
    """Standard DH step ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` as (R, p): frame i in frame i-1."""
    R = ca.mtimes(rot_z(theta), rot_x(alpha))
    p = ca.vertcat(a * ca.cos(theta), a * ca.sin(theta), d)
    return R, p


def arm_frames(p: VehicleParams, Theta):
    """Body-frame placements of DH frames 0, 1, 2 at joint angles ``Theta = [eps1, eps2]`` (rad).

    Returns
    -------
    list of (R, p)
        ``[(R_0, p_0), (R_1, p_1), (R_2, p_2)]``, rotation and origin of DH
        frame k in body coordinates; frame 2 is the end effector.
    """
    arm = p.arm
    rpy = np.radians(arm.base_rpy_deg)
    R = rotation_zyx(rpy[2], rpy[1], rpy[0])  # URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)
    o = ca.DM(arm.base_position)
    frames = [(R, o)]
    for k, link in enumerate(arm.links):
        Rk, pk = dh_transform(link.dh_a, link.dh_alpha, link.dh_d, Theta[k])
        o = o + ca.mtimes(R, pk)
        R = ca.mtimes(R, Rk)
        frames.append((R, o))
    return frames


def link_com_positions(p: VehicleParams, Theta):
    """``^B p_i`` of Eq. 6: CoM of links 1 and 2 in body coordinates (m), and their DH-frame rotations.

    Returns
    -------
    list of (R_i, p_i)
        For link i = 1, 2: rotation of DH frame i (the inertia's axes) and
        the CoM position, both in body coordinates.
    """
    frames = arm_frames(p, Theta)
    out = []
    for k, link in enumerate(p.arm.links):
        (_, o_prev), (R_i, o_i) = frames[k], frames[k + 1]
        out.append((R_i, o_prev + link.com_fraction * (o_i - o_prev)))
    return out


def arm_jacobians(p: VehicleParams, Theta, point: str = "com"):
    """``J_P(Theta)`` and ``J_O(Theta)`` of Eq. 7, in body coordinates.

    Parameters
    ----------
    p : VehicleParams
    Theta : (2,) array or casadi
        Joint angles [eps1, eps2], rad.
    point : {"com", "ee"}
        Jacobians of the link CoMs (two pairs) or of the end effector (one pair,
        the frame of link 2).

    Returns
    -------
    list of (J_P (3x2), J_O (3x2))
        ``^B dp_i/dt = J_P dTheta/dt`` and ``^B omega_i = J_O dTheta/dt``.
    """
    th = ca.SX.sym("Theta", 2)
    frames = arm_frames(p, th)
    z = [ca.mtimes(R, ca.DM([0, 0, 1])) for R, _ in frames]
    if point == "com":
        positions = [pc for _, pc in link_com_positions(p, th)]
        links = [1, 2]
    elif point == "ee":
        positions = [frames[2][1]]
        links = [2]
    else:
        raise ValueError(f"point={point!r}: expected 'com' or 'ee'")
    out = []
    for link, pos in zip(links, positions):
        JP = ca.jacobian(pos, th)
        JO = ca.horzcat(*[z[k] if k < link else ca.DM.zeros(3, 1) for k in range(2)])
        f = ca.Function("J", [th], [JP, JO])
        out.append(tuple(f(Theta)))
    return out


def stacked_matrices(p: VehicleParams, q):
    """``A1``, ``A2`` and, per point, ``A3``, ``A4`` of Eq. 9 (each 3 x 8).

    ``dp/dt = A1 q_dot``, ``omega = A2 q_dot`` (world), and for link i's CoM
    ``^I dp_i/dt = A3_i q_dot``, ``^I omega_i = A4_i q_dot``.

    Returns
    -------
    dict
        ``"A1"``, ``"A2"``, ``"A3"`` (list for links 1, 2), ``"A4"`` (list),
        ``"A3_ee"`` and ``"A4_ee"`` (the end effector, where the payload sits).
    """
    q = _casadi(q)
    psi, theta, phi = q[3], q[4], q[5]
    Theta = q[6:8]
    R = rotation_zyx(psi, theta, phi)
    T = euler_rate_matrix(psi, theta, phi)
    Z32 = ca.DM.zeros(3, 2)
    Z33 = ca.DM.zeros(3, 3)
    I3 = ca.DM.eye(3)

    def rows(pos_b, JP, JO):
        lin = ca.horzcat(I3, -ca.mtimes(_skew(ca.mtimes(R, pos_b)), T), ca.mtimes(R, JP))
        ang = ca.horzcat(Z33, T, ca.mtimes(R, JO))
        return lin, ang

    out = {"A1": ca.horzcat(I3, Z33, Z32), "A2": ca.horzcat(Z33, T, Z32), "A3": [], "A4": []}
    for (_, pos_b), (JP, JO) in zip(link_com_positions(p, Theta), arm_jacobians(p, Theta, "com")):
        lin, ang = rows(pos_b, JP, JO)
        out["A3"].append(lin)
        out["A4"].append(ang)
    (JP, JO), = arm_jacobians(p, Theta, "ee")
    out["A3_ee"], out["A4_ee"] = rows(arm_frames(p, Theta)[2][1], JP, JO)
    return out


def _skew(a):
    """``S(a)`` of Eq. 8: ``S(a) b = a x b``."""
    return ca.vertcat(ca.horzcat(0, -a[2], a[1]), ca.horzcat(a[2], 0, -a[0]), ca.horzcat(-a[1], a[0], 0))


def freeflyer_configuration(q_euler) -> np.ndarray:
    """The free-flyer ``q`` (nq = 9, quaternion x, y, z, w) of the same pose as an Euler-root ``q``."""
    import pinocchio as pin

    q_euler = np.asarray(q_euler, dtype=float)
    R = np.array(ca.DM(rotation_zyx(*q_euler[3:6])))
    quat = pin.Quaternion(R).coeffs()  # x, y, z, w
    return np.concatenate([q_euler[0:3], quat, q_euler[6:8]])


def freeflyer_velocity_map(q_euler):
    """``P`` with ``v_freeflyer = P q_dot_euler`` (8 x 8).

    The free-flyer velocity is ``[R_B^T dp/dt, R_B^T T dOmega/dt, dTheta/dt]``:
    linear and angular velocity in body axes. Hence ``M_euler = P^T M_ff P``
    and ``G_euler = P^T G_ff``.
    """
    q = _casadi(q_euler)
    psi, theta, phi = q[3], q[4], q[5]
    return ca.diagcat(rotation_zyx(psi, theta, phi).T, body_rate_matrix(psi, theta, phi), ca.DM.eye(2))


def _casadi(x):
    """CasADi arguments pass through; numbers become a DM column."""
    return x if isinstance(x, (ca.SX, ca.MX, ca.DM)) else ca.DM(np.asarray(x, dtype=float).reshape(-1, 1))
