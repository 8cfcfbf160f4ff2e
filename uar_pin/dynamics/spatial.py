"""Spatial algebra over ``casadi.SX`` in Pinocchio's conventions.

* A placement ``M = (R, p)`` maps coordinates in the child frame to the
  parent frame: ``x_parent = R x_child + p`` (Pinocchio's ``SE3``).
* A motion (twist) is a 6-vector ``[v; w]``: linear first, then angular,
  both expressed in one frame, the linear part being the velocity of the point
  at that frame's origin (Pinocchio's ``Motion``).
* A force (wrench) is a 6-vector ``[f; n]`` (Pinocchio's ``Force``).
* A spatial inertia is the 6x6 matrix with ``h = Y v`` (Pinocchio's
  ``Inertia.matrix()``).

Numeric constants enter as NumPy arrays and stay constants in the SX graph,
so CasADi folds them: a joint placement with zero translation costs nothing.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = [
    "skew",
    "rotation_about",
    "quaternion_to_matrix",
    "compose",
    "act_motion",
    "act_inv_motion",
    "act_force",
    "motion_cross",
    "force_cross",
    "motion_cross_matrix",
    "force_cross_matrix",
    "force_transform",
    "inertia_matrix",
    "congruence",
    "symmetric_minus_product",
    "is_constant_zero",
]


def skew(a) -> ca.SX:
    """Cross-product matrix: ``skew(a) @ b == a x b``; ``a`` has 3 entries."""
    return ca.vertcat(
        ca.horzcat(0, -a[2], a[1]),
        ca.horzcat(a[2], 0, -a[0]),
        ca.horzcat(-a[1], a[0], 0),
    )


def rotation_about(axis: np.ndarray, c, s) -> ca.SX:
    """Rotation by the angle with cosine ``c`` and sine ``s`` about the unit ``axis`` (Rodrigues).

    About a coordinate axis (``axis`` = +-e_k, as most URDF joints are, aligned or not) the entries are ``c``,
    ``+-s``, 0 and 1 themselves: Rodrigues' ``1 - (1 - c)`` would cost two operations per diagonal entry and
    round ``c`` on the way."""
    axis = np.asarray(axis, dtype=float)
    k = skew(axis)
    kk = np.outer(axis, axis) - np.eye(3)  # = skew(axis)^2 for a unit axis
    if np.count_nonzero(axis) == 1 and abs(axis[np.flatnonzero(axis)[0]]) == 1.0:
        R = ca.SX.eye(3)
        for i in range(3):
            for j in range(3):
                if i == j and kk[i, i] == -1.0:
                    R[i, i] = c
                elif k[i, j] != 0.0:
                    R[i, j] = k[i, j] * s            # +-s
        return R
    return ca.SX.eye(3) + s * k + (1 - c) * ca.SX(kk)


def quaternion_to_matrix(qx, qy, qz, qw) -> ca.SX:
    """Rotation matrix of a unit quaternion in Pinocchio's (x, y, z, w) order (Eigen's formula)."""
    tx, ty, tz = 2 * qx, 2 * qy, 2 * qz
    twx, twy, twz = tx * qw, ty * qw, tz * qw
    txx, txy, txz = tx * qx, ty * qx, tz * qx
    tyy, tyz, tzz = ty * qy, tz * qy, tz * qz
    return ca.vertcat(
        ca.horzcat(1 - (tyy + tzz), txy - twz, txz + twy),
        ca.horzcat(txy + twz, 1 - (txx + tzz), tyz - twx),
        ca.horzcat(txz - twy, tyz + twx, 1 - (txx + tyy)),
    )


def compose(a, b):
    """Placement product ``a * b`` (frame b expressed through frame a)."""
    Ra, pa = a
    Rb, pb = b
    return (ca.mtimes(Ra, Rb), pa + ca.mtimes(Ra, pb))


def act_motion(M, m) -> ca.SX:
    """``M.act(m)``: a motion in the child frame expressed in the parent frame."""
    R, p = M
    w = ca.mtimes(R, m[3:6])
    return ca.vertcat(ca.mtimes(R, m[0:3]) + ca.cross(p, w), w)


def act_inv_motion(M, m) -> ca.SX:
    """``M.actInv(m)``: a motion in the parent frame expressed in the child frame."""
    R, p = M
    v, w = m[0:3], m[3:6]
    return ca.vertcat(ca.mtimes(R.T, v - ca.cross(p, w)), ca.mtimes(R.T, w))


def act_force(M, f) -> ca.SX:
    """``M.act(f)``: a force in the child frame expressed in the parent frame."""
    R, p = M
    fl = ca.mtimes(R, f[0:3])
    return ca.vertcat(fl, ca.mtimes(R, f[3:6]) + ca.cross(p, fl))


def motion_cross(a, b) -> ca.SX:
    """``a ^ b`` for motions (Pinocchio's ``Motion.cross``)."""
    va, wa = a[0:3], a[3:6]
    vb, wb = b[0:3], b[3:6]
    return ca.vertcat(ca.cross(wa, vb) + ca.cross(va, wb), ca.cross(wa, wb))


def force_cross(a, f) -> ca.SX:
    """``a ^ f``: motion ``a`` acting on force ``f`` (the dual cross product)."""
    va, wa = a[0:3], a[3:6]
    fl, fn = f[0:3], f[3:6]
    return ca.vertcat(ca.cross(wa, fl), ca.cross(wa, fn) + ca.cross(va, fl))


def motion_cross_matrix(a) -> ca.SX:
    """6x6 matrix of ``b -> a ^ b`` on motions."""
    v, w = a[0:3], a[3:6]
    Z = ca.SX.zeros(3, 3)
    return ca.vertcat(ca.horzcat(skew(w), skew(v)), ca.horzcat(Z, skew(w)))


def force_cross_matrix(a) -> ca.SX:
    """6x6 matrix of ``f -> a ^ f`` on forces (``= -motion_cross_matrix(a).T``)."""
    v, w = a[0:3], a[3:6]
    Z = ca.SX.zeros(3, 3)
    return ca.vertcat(ca.horzcat(skew(w), Z), ca.horzcat(skew(v), skew(w)))


def force_transform(M) -> ca.SX:
    """6x6 matrix of ``f -> M.act(f)``; its transpose maps parent motions to child motions."""
    R, p = M
    Z = ca.SX.zeros(3, 3)
    return ca.vertcat(ca.horzcat(R, Z), ca.horzcat(ca.mtimes(skew(p), R), R))


def inertia_matrix(mass, lever, inertia_com) -> np.ndarray:
    """6x6 spatial inertia of a body: ``mass`` (kg), CoM ``lever`` (m), rotational inertia about the CoM (kg m^2)."""
    c = np.asarray(lever, dtype=float)
    C = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    Y = np.zeros((6, 6))
    Y[:3, :3] = mass * np.eye(3)
    Y[:3, 3:] = -mass * C
    Y[3:, :3] = mass * C
    Y[3:, 3:] = np.asarray(inertia_com, dtype=float) - mass * C @ C
    return Y


def is_constant_zero(x) -> bool:
    """True when ``x`` (NumPy or SX) is structurally or numerically zero."""
    if isinstance(x, np.ndarray):
        return not np.any(x)
    x = ca.SX(x)
    return x.nnz() == 0 or (x.is_constant() and not np.any(np.array(ca.DM(x))))


def congruence(X, Y) -> ca.SX:
    """``X Y X^T`` for a symmetric ``Y`` (a spatial inertia moved by a force transform).

    Only the upper triangle is computed and then mirrored: the result is
    symmetric by construction, and the generated code does about a third less
    work than two full products.
    """
    Y = ca.SX(Y)
    n = Y.shape[0]
    XY = ca.mtimes(X, Y)
    out = ca.SX.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            out[i, j] = ca.dot(XY[i, :].T, X[j, :].T)
            if j != i:
                out[j, i] = out[i, j]
    return out


def symmetric_minus_product(Y, U, V) -> ca.SX:
    """``Y - U V`` known to be symmetric (``V = D^-1 U^T`` with a symmetric ``D``): upper triangle, mirrored."""
    n = Y.shape[0]
    out = ca.SX.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            out[i, j] = Y[i, j] - ca.dot(U[i, :].T, V[:, j])
            if j != i:
                out[j, i] = out[i, j]
    return out
