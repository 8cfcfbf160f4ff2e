"""Configuration-space integration and the Euler view of the free-flyer root, as CasADi expressions.

The free-flyer root stores the hub's attitude as a quaternion, so its
configuration ``q`` (nq) and velocity ``v`` (nv = nq - 1) live in different
spaces and ``q + dt v`` is not a configuration. This module writes, over
``casadi`` expressions (SX, MX or DM; NumPy arrays are taken as DM):

* :func:`integrate` -- ``q (+) v``, the twin of ``pinocchio.integrate``:
  per joint the exponential map of its Lie group (SE(3) for the free-flyer,
  SO(3) for a spherical joint, SO(2) for an unbounded revolute joint, plain
  addition for revolute, prismatic and translation joints), with every
  quaternion and unit complex renormalised;
* :func:`difference` -- ``q1 (-) q0``, the twin of ``pinocchio.difference``
  (the log map);
* :func:`zyx_from_quaternion` / :func:`quaternion_from_zyx` -- the ZYX Euler
  angles of a quaternion and back;
* :func:`euler_view` / :func:`freeflyer_state` -- a free-flyer state seen as
  an Euler-root state and back;
* :func:`unwrap_near` -- an angle of that view (yaw and roll wrap at +-pi)
  moved by whole turns next to a previous one: how a sequence of views
  becomes a continuous angle.

Conventions (README, "Conventions"), repeated where they bite:

* free-flyer ``q = [x, y, z, qx, qy, qz, qw, joints]`` -- Pinocchio's
  quaternion order, **w last**; ``v = [v_B, omega_B, joint rates]``, linear
  and angular velocity of the hub in **body** axes (m/s, rad/s);
* Euler root ``q = [x, y, z, psi, theta, phi, joints]`` with
  ``R_B = Rz(psi) Ry(theta) Rx(phi)`` (body to world) and ``v = dq/dt``
  (world linear velocity, Euler rates ``[dpsi, dtheta, dphi]``).

Small angles: the exponential and log maps have removable singularities at a
zero rotation (``sin t / t``, ``(1 - cos t) / t^2``, ...). Below
:data:`SMALL_ANGLE` (rad) each coefficient is its Taylor series, chosen with
``casadi.if_else``; the other branch takes the square root of a guarded
argument, so that neither branch -- nor the Jacobians CasADi derives from
them -- divides by zero or takes ``sqrt(0)``, and the generated C is finite at
``omega = 0`` exactly. The series are kept to the term whose truncation error
at :data:`SMALL_ANGLE` is below 1e-16 relative.

Checked against Pinocchio's numeric ``integrate`` / ``difference`` and the
Euler-root model in ``tests/dynamics/test_integrate.py``.
"""

from __future__ import annotations

from math import factorial

import casadi as ca
import numpy as np
import pinocchio as pin

from . import spatial as sp
from .kinematics import body_rate_matrix, body_rate_matrix_inverse, rotation_zyx
from .twin import UnsupportedJointError, _classify

__all__ = [
    "SMALL_ANGLE",
    "integrate",
    "difference",
    "zyx_from_quaternion",
    "quaternion_from_zyx",
    "euler_view",
    "freeflyer_state",
    "unwrap_near",
]

SMALL_ANGLE = 0.1  # rad: rotation angle below which the exp/log coefficients are their Taylor series

_T2 = SMALL_ANGLE ** 2                 # threshold on |omega|^2 (exp)
_S2 = np.sin(SMALL_ANGLE / 2) ** 2     # threshold on |quaternion vector|^2 = sin^2(t/2) (log)
_TERMS = 6                             # Taylor terms in t^2 (up to t^10): truncation < 1e-19 at SMALL_ANGLE

# Taylor coefficients, in powers of t^2, of the functions of the rotation angle t the maps need
_SIN_HALF_OVER_T = [(-1) ** k / (factorial(2 * k + 1) * 2.0 ** (2 * k + 1)) for k in range(_TERMS)]  # sin(t/2)/t
_COS_HALF = [(-1) ** k / (factorial(2 * k) * 4.0 ** k) for k in range(_TERMS)]                       # cos(t/2)
_T_MINUS_SIN = [(-1) ** k / factorial(2 * k + 3) for k in range(_TERMS)]                            # (t - sin t)/t^3
# (1 - (t/2) cot(t/2)) / t^2 = sum |B_2k+2| t^2k / (2k+2)! = 1/12 + t^2/720 + t^4/30240 + ... (x cot x, x = t/2)
_BERNOULLI = [1 / 6, 1 / 30, 1 / 42, 1 / 30, 5 / 66, 691 / 2730, 7 / 6]  # |B_2|, |B_4|, ...
_LOG_BETA = [_BERNOULLI[k] / factorial(2 * k + 2) for k in range(_TERMS)]
# atan(u)/u = 1 - u^2/3 + u^4/5 - ...
_ATAN_OVER_U = [(-1) ** k / (2 * k + 1) for k in range(_TERMS + 1)]


def _series(coefficients, x2):
    """``sum_k c_k x2^k`` by Horner's rule."""
    out = coefficients[-1]
    for c in reversed(coefficients[:-1]):
        out = c + x2 * out
    return out


def _as_casadi(x, n: int, what: str):
    """A column of ``n`` entries: CasADi passes through (reshaped), anything else becomes a DM."""
    if not isinstance(x, (ca.SX, ca.MX, ca.DM)):
        x = ca.DM(np.asarray(x, dtype=float).reshape(-1, 1))
    if x.numel() != n:
        raise ValueError(f"{what} has {x.numel()} entries: expected {n}")
    return ca.reshape(x, n, 1)


def _quat_mul(a, b):
    """Hamilton product ``a * b`` of quaternions stored ``[x, y, z, w]`` (4x1 each)."""
    av, aw, bv, bw = a[0:3], a[3], b[0:3], b[3]
    return ca.vertcat(aw * bv + bw * av + ca.cross(av, bv), aw * bw - ca.dot(av, bv))


def _quat_conj(a):
    return ca.vertcat(-a[0:3], a[3])


def _normalised(x):
    return x / ca.sqrt(ca.sumsqr(x))


def _exp3(w):
    """Unit quaternion ``[x, y, z, w]`` of the rotation vector ``w`` (rad), and ``t^2 = |w|^2``.

    ``[sin(t/2) w / t, cos(t/2)]``; Taylor series below :data:`SMALL_ANGLE`.
    """
    t2 = ca.sumsqr(w)
    small = t2 < _T2
    t = ca.sqrt(ca.if_else(small, _T2, t2))  # never sqrt(0); the value is used only when not small
    k = ca.if_else(small, _series(_SIN_HALF_OVER_T, t2), ca.sin(t / 2) / t)
    c = ca.if_else(small, _series(_COS_HALF, t2), ca.cos(t / 2))
    return ca.vertcat(k * w, c), small, t, t2, k


def _exp6(nu):
    """``exp6`` of the body twist ``nu = [v; w]`` as (translation 3x1, unit quaternion 4x1).

    Translation ``V(w) v = v + a w x v + b w x (w x v)`` with
    ``a = (1 - cos t)/t^2 = 2 (sin(t/2)/t)^2`` and ``b = (t - sin t)/t^3``.
    """
    v, w = nu[0:3], nu[3:6]
    quat, small, t, t2, k = _exp3(w)
    a = 2 * k * k
    b = ca.if_else(small, _series(_T_MINUS_SIN, t2), (t - ca.sin(t)) / (t * t * t))
    wxv = ca.cross(w, v)
    return v + a * wxv + b * ca.cross(w, wxv), quat


def _log3(quat):
    """Rotation vector (3x1, rad, angle in [0, pi]) of a quaternion ``[x, y, z, w]``, and its angle squared.

    The sign is chosen so that ``w >= 0`` (the shorter rotation); the result is
    invariant to the quaternion's scale.
    """
    sign = ca.if_else(quat[3] >= 0, 1, -1)
    u, c = sign * quat[0:3], sign * quat[3]
    s2 = ca.sumsqr(u)
    small = s2 < _S2 * ca.sumsqr(quat)    # sin^2(t/2) < sin^2(SMALL_ANGLE/2), scale-free
    s = ca.sqrt(ca.if_else(small, 1, s2))  # never sqrt(0)
    theta_large = 2 * ca.atan2(s, c)
    # t / |u| = 2 atan(|u|/c) / |u| = (2/c) atan(x)/x, x = |u|/c; c ~ 1 in the small branch, guarded in the
    # other (where c may be 0: a half turn)
    c_small = ca.if_else(small, c, 1)
    ratio = ca.if_else(small, 2 / c_small * _series(_ATAN_OVER_U, s2 / (c_small * c_small)), theta_large / s)
    t2 = ca.if_else(small, s2 * ratio * ratio, theta_large * theta_large)
    return ratio * u, small, c, s, t2


def _log6(quat, p):
    """``log6`` of the placement (``quat``, ``p``) as the twist ``[v; w]`` (6x1).

    ``v = p - w x p / 2 + beta w x (w x p)``, ``beta = (1 - (t/2) cot(t/2)) / t^2`` (Pinocchio's form).
    """
    w, small, c, s, t2 = _log3(quat)
    t = ca.sqrt(ca.if_else(small, 1, t2))
    beta = ca.if_else(small, _series(_LOG_BETA, t2), 1 / (t * t) - c / (2 * t * s))
    wxp = ca.cross(w, p)
    return ca.vertcat(p - wxp / 2 + beta * ca.cross(w, wxp), w)


def _rotate(quat, x):
    """``R(quat) x`` for a unit quaternion ``[x, y, z, w]`` (Eigen's formula, as Pinocchio applies it)."""
    u, w = quat[0:3], quat[3]
    uv = 2 * ca.cross(u, x)
    return x + w * uv + ca.cross(u, uv)


def _joints(model: pin.Model):
    """The model's joints, classified as the twin classifies them (``twin._classify``: one rule for both)."""
    return [_classify(model.joints[i], i, model.names[i]) for i in range(1, model.njoints)]


def integrate(model: pin.Model, q, v):
    """``q (+) v``: the configuration reached from ``q`` along ``v`` in unit time (``pinocchio.integrate``).

    Parameters
    ----------
    model : pinocchio.Model
        Joints: free-flyer, spherical, revolute, prismatic (aligned or not),
        unbounded revolute, translation.
    q : (nq,) casadi or array
        Configuration; quaternions ``[qx, qy, qz, qw]`` (w last) and unbounded
        revolute ``[cos, sin]`` of unit norm.
    v : (nv,) casadi or array
        Displacement in the tangent space, e.g. ``dt * velocity``: for the
        free-flyer the body twist ``[v_B (m), omega_B (rad)]`` times dt.

    Returns
    -------
    casadi (nq, 1)
        The new configuration (DM for numeric inputs). Free-flyer:
        ``M1 = M0 exp6(v)``, the position ``p0 + R0 V(omega) v_B`` and the
        quaternion ``quat0 * exp3(omega)``, its sign kept in ``quat0``'s
        hemisphere (as Pinocchio does) and renormalised exactly.

    Raises
    ------
    UnsupportedJointError
        A joint type this module does not integrate.
    """
    q = _as_casadi(q, model.nq, "q")
    v = _as_casadi(v, model.nv, "v")
    parts = []
    for j in _joints(model):
        qj, vj = q[j.idx_q:j.idx_q + j.nq], v[j.idx_v:j.idx_v + j.nv]
        if j.kind in ("revolute", "prismatic", "translation"):
            out = qj + vj
        elif j.kind == "revolute_unbounded":
            cv, sv = ca.cos(vj[0]), ca.sin(vj[0])
            out = _normalised(ca.vertcat(cv * qj[0] - sv * qj[1], sv * qj[0] + cv * qj[1]))
        elif j.kind == "spherical":
            out = _quat_step(qj, _exp3(vj)[0])
        elif j.kind == "freeflyer":
            trans, dquat = _exp6(vj)
            out = ca.vertcat(qj[0:3] + _rotate(qj[3:7], trans), _quat_step(qj[3:7], dquat))
        else:  # pragma: no cover - _classify admits only the kinds above
            raise AssertionError(j.kind)
        parts.append((j.idx_q, out))
    return ca.vertcat(*[out for _, out in sorted(parts, key=lambda p: p[0])])


def _quat_step(quat0, dquat):
    """``quat0 * dquat``, in ``quat0``'s hemisphere, renormalised."""
    # dot(quat0, quat0 * dquat) = |quat0|^2 dquat_w: Pinocchio flips the result when it is negative (|omega| > pi)
    dquat = ca.if_else(dquat[3] < 0, -dquat, dquat)
    return _normalised(_quat_mul(quat0, dquat))


def difference(model: pin.Model, q0, q1):
    """``q1 (-) q0``: the velocity that takes ``q0`` to ``q1`` in unit time (``pinocchio.difference``, the log map).

    Parameters
    ----------
    model : pinocchio.Model
        Joints as for :func:`integrate`.
    q0, q1 : (nq,) casadi or array
        Configurations (unit quaternions and unit complexes).

    Returns
    -------
    casadi (nv, 1)
        For the free-flyer ``log6(M0^-1 M1)`` in q0's body axes
        ``[v (m), omega (rad)]``, the rotation angle in ``[0, pi]``; for an
        unbounded revolute joint the angle in ``(-pi, pi]``; otherwise
        ``q1 - q0``.

    Raises
    ------
    UnsupportedJointError
        A joint type this module does not handle.
    """
    q0 = _as_casadi(q0, model.nq, "q0")
    q1 = _as_casadi(q1, model.nq, "q1")
    parts = []
    for j in _joints(model):
        a, b = q0[j.idx_q:j.idx_q + j.nq], q1[j.idx_q:j.idx_q + j.nq]
        if j.kind in ("revolute", "prismatic", "translation"):
            out = b - a
        elif j.kind == "revolute_unbounded":
            out = ca.atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1])
        elif j.kind == "spherical":
            out = _log3(_quat_mul(_quat_conj(a), b))[0]
        elif j.kind == "freeflyer":
            quat0 = a[3:7]
            out = _log6(_quat_mul(_quat_conj(quat0), b[3:7]), _rotate(_quat_conj(quat0), b[0:3] - a[0:3]))
        else:  # pragma: no cover
            raise AssertionError(j.kind)
        parts.append((j.idx_v, out))
    return ca.vertcat(*[out for _, out in sorted(parts, key=lambda p: p[0])])


def zyx_from_quaternion(qx, qy, qz, qw):
    """ZYX Euler angles of a quaternion: ``R = Rz(psi) Ry(theta) Rx(phi)`` (body to world).

    Parameters
    ----------
    qx, qy, qz, qw : casadi or float
        The quaternion, w last; any non-zero scale (the angles are invariant to it).

    Returns
    -------
    (psi, theta, phi) : casadi
        Yaw and roll in ``(-pi, pi]``, pitch in ``[-pi/2, pi/2]``, rad. At
        ``theta = +-pi/2`` (the ZYX singularity) yaw and roll are not
        separable; the formula still returns finite numbers there.
    """
    # entries of |q|^2 R, homogeneous in q (so the angles do not depend on its norm)
    r00 = qw * qw + qx * qx - qy * qy - qz * qz
    r10 = 2 * (qx * qy + qw * qz)
    r20 = 2 * (qx * qz - qw * qy)
    r21 = 2 * (qy * qz + qw * qx)
    r22 = qw * qw - qx * qx - qy * qy + qz * qz
    psi = ca.atan2(r10, r00)
    theta = ca.atan2(-r20, ca.sqrt(r21 * r21 + r22 * r22))
    phi = ca.atan2(r21, r22)
    return psi, theta, phi


def quaternion_from_zyx(psi, theta, phi):
    """Unit quaternion ``[qx, qy, qz, qw]`` (4x1) of ``R = Rz(psi) Ry(theta) Rx(phi)`` (rad): ``qz qy qx``."""
    cy, sy = ca.cos(psi / 2), ca.sin(psi / 2)
    cp, sp_ = ca.cos(theta / 2), ca.sin(theta / 2)
    cr, sr = ca.cos(phi / 2), ca.sin(phi / 2)
    return ca.vertcat(sr * cp * cy - cr * sp_ * sy,
                      cr * sp_ * cy + sr * cp * sy,
                      cr * cp * sy - sr * sp_ * cy,
                      cr * cp * cy + sr * sp_ * sy)


def _require_freeflyer_root(model: pin.Model) -> None:
    if model.njoints < 2 or model.joints[1].shortname() != "JointModelFreeFlyer" or model.joints[1].idx_q != 0:
        first = model.joints[1].shortname() if model.njoints > 1 else "no joint"
        raise UnsupportedJointError(f"{model.name or 'model'}: joint 1 = {first}: expected a JointModelFreeFlyer "
                                    "root (q[0:7] = [x, y, z, qx, qy, qz, qw])")


def euler_view(model: pin.Model, q, v):
    """The Euler-root coordinates of a free-flyer state.

    Parameters
    ----------
    model : pinocchio.Model
        Free-flyer root (joint 1), any other joints.
    q : (nq,) casadi or array
        ``[x, y, z, qx, qy, qz, qw, joints]``, m and a unit quaternion (w last).
    v : (nv,) casadi or array
        ``[v_B (m/s), omega_B (rad/s), joint rates]``, hub velocities in body axes.

    Returns
    -------
    q_euler : casadi (nq - 1, 1)
        ``[x, y, z, psi, theta, phi, joints]`` (:func:`zyx_from_quaternion`).
    v_euler : casadi (nv, 1)
        ``dq_euler/dt = [R_B v_B (world, m/s), [dpsi, dtheta, dphi] (rad/s), joint rates]``;
        the Euler rates are ``(R_B^T T)^-1 omega_B``, singular at ``cos theta = 0``.
    """
    _require_freeflyer_root(model)
    q = _as_casadi(q, model.nq, "q")
    v = _as_casadi(v, model.nv, "v")
    quat = q[3:7]
    psi, theta, phi = zyx_from_quaternion(quat[0], quat[1], quat[2], quat[3])
    R = sp.quaternion_to_matrix(quat[0], quat[1], quat[2], quat[3])
    rates = ca.mtimes(body_rate_matrix_inverse(psi, theta, phi), v[3:6])
    q_euler = ca.vertcat(q[0:3], psi, theta, phi, q[7:])
    v_euler = ca.vertcat(ca.mtimes(R, v[0:3]), rates, v[6:])
    return q_euler, v_euler


def unwrap_near(angle, near, floor=ca.floor):
    """``angle + 2 pi k`` (rad) for the whole number of turns ``k`` that brings it within pi of ``near``.

    Applied at every sample to an angle that wraps (the yaw and roll of :func:`euler_view`, in (-pi, pi]) with
    ``near`` the previous result, it gives the continuous angle -- as ``numpy.unwrap`` does on a whole sequence
    -- as long as the angle turns less than pi per sample. ``k = floor((near - angle) / (2 pi) + 1/2)``, so an
    ``angle`` already within pi of ``near`` comes back unchanged, bit for bit (``k = 0``); halfway, at
    ``|near - angle| = pi`` exactly, ``k`` rounds up.

    Parameters
    ----------
    angle, near : casadi or array
        Same shape (or broadcast), rad.
    floor : callable
        ``casadi.floor`` (default: CasADi expressions, its generated C) or ``numpy.floor`` (arrays): the one
        formula on either side gives the same doubles.
    """
    return angle + (2.0 * np.pi) * floor((near - angle) / (2.0 * np.pi) + 0.5)


def freeflyer_state(model: pin.Model, q_euler, v_euler):
    """The free-flyer state of Euler-root coordinates: the inverse of :func:`euler_view`.

    Parameters
    ----------
    model : pinocchio.Model
        The free-flyer model (joint 1 a free-flyer); ``q_euler`` has ``nq - 1`` entries.
    q_euler : (nq - 1,) casadi or array
        ``[x, y, z, psi, theta, phi, joints]``, m and rad.
    v_euler : (nv,) casadi or array
        ``dq_euler/dt``: world linear velocity (m/s), ``[dpsi, dtheta, dphi]`` (rad/s), joint rates.

    Returns
    -------
    q : casadi (nq, 1)
        ``[x, y, z, qx, qy, qz, qw, joints]`` (:func:`quaternion_from_zyx`).
    v : casadi (nv, 1)
        ``[R_B^T dp/dt, R_B^T T dOmega/dt, joint rates]``: body-axes velocities.
    """
    _require_freeflyer_root(model)
    qe = _as_casadi(q_euler, model.nq - 1, "q_euler")
    ve = _as_casadi(v_euler, model.nv, "v_euler")
    psi, theta, phi = qe[3], qe[4], qe[5]
    R = rotation_zyx(psi, theta, phi)
    q = ca.vertcat(qe[0:3], quaternion_from_zyx(psi, theta, phi), qe[6:])
    v = ca.vertcat(ca.mtimes(R.T, ve[0:3]), ca.mtimes(body_rate_matrix(psi, theta, phi), ve[3:6]), ve[6:])
    return q, v
