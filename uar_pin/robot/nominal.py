"""The controller's nominal model of a robot, and its arm joints -- computed once, at load time.

The nominal model is the robot level at hover with the arm at zero (the
neutral pose of the Euler root, ``q = 0`` but for the position, which nothing
depends on): the mass matrix ``M`` (Pinocchio's ``crba``), the generalized
gravity ``G`` (``computeGeneralizedGravity``), the weight, the hover thrusts
and each channel's ``b0`` -- the gain from the channel's input to its
coordinate's acceleration that the LESO assumes (Eq. 24). Today's rule is the
inverse diagonal of ``M`` at hover, ``b0_j = 1 / M_jj`` (the channels are
decoupled at hover for the paper's robot; the attitude loop decouples the
rest through the nominal inertia, see :mod:`uar_pin.control.cascade`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

__all__ = ["ArmJoints", "NominalModel", "nominal_model"]


@dataclass(frozen=True)
class ArmJoints:
    """The arm's joints, in chain order from the hub.

    Attributes
    ----------
    names : tuple of str
        URDF joint names.
    coordinates : tuple of str
        Their coordinates' names in q (the channels of the arm loop).
    lower, upper : ndarray (m,)
        Position limits, rad.
    effort : ndarray (m,)
        Torque limits, N m.
    velocity : ndarray (m,)
        Speed limits, rad/s.
    limit_stiffness : float
        N m/rad, the one-sided spring acting beyond a limit (the plant's joint stops).
    limit_damping : float
        N m s/rad, the damper acting with it.
    """

    names: tuple
    coordinates: tuple
    lower: np.ndarray
    upper: np.ndarray
    effort: np.ndarray
    velocity: np.ndarray
    limit_stiffness: float
    limit_damping: float

    @property
    def count(self) -> int:
        """Number of arm joints."""
        return len(self.names)


@dataclass(frozen=True)
class NominalModel:
    """The robot at hover (level, arm at zero) as the controller models it.

    Attributes
    ----------
    M : ndarray (nv, nv)
        Mass matrix at hover on the Euler root (kg, kg m, kg m^2 by coordinate).
    gravity_torque : ndarray (nv,)
        Generalized gravity ``G`` at hover (N on x, y, z; N m on the angles and joints).
    weight : float
        Weight of the vehicle without payload, N.
    hover_thrust : ndarray (n_rotors,)
        Per-rotor thrust that holds the weight, N: the least-norm thrusts whose collective thrust is the
        weight and whose torques vanish (equal shares on a flat, symmetric layout).
    b0 : dict
        Per channel, the input-to-acceleration gain of Eq. 24 (1/kg or 1/(kg m^2)): ``1 / M_jj`` (:func:`_b0`).
    euler_model : pinocchio.Model
        The Euler-root model it was taken from (:meth:`mass_matrix` at other poses and payloads).
    """

    M: np.ndarray = field(repr=False)
    gravity_torque: np.ndarray = field(repr=False)
    weight: float
    hover_thrust: np.ndarray
    b0: dict
    euler_model: pin.Model | None = field(default=None, repr=False, compare=False)

    def mass_matrix(self, joints, payload_mass: float = 0.0, payload_frame: str | None = None) -> np.ndarray:
        """M (nv, nv) on the Euler root with the hub level at the origin, the arm at ``joints`` (rad) and an
        extra point mass ``payload_mass`` (kg) held at ``payload_frame``."""
        from .model import payload_inertia

        model = pin.Model(self.euler_model)
        if payload_mass > 0.0:
            joint, inertia = payload_inertia(model, payload_frame, payload_mass)
            model.inertias[joint] = model.inertias[joint] + inertia
        q = pin.neutral(model)
        q[6:] = np.asarray(joints, dtype=float)
        M = pin.crba(model, model.createData(), q)
        return np.triu(M) + np.triu(M, 1).T


def nominal_model(euler_model: pin.Model, channels, weight: float, rotors, source: str = "") -> NominalModel:
    """The :class:`NominalModel` of a robot from its Euler-root Pinocchio model.

    Parameters
    ----------
    euler_model : pinocchio.Model
        The robot on the Euler root (``q = [x, y, z, psi, theta, phi, joints]``), payload included.
    channels : sequence of str
        The channel of each coordinate, in q's order.
    weight : float
        Weight without payload, N.
    rotors : RotorSet
        Its mixer gives the hover thrusts: equal shares when they make ``[F, tau] = [weight, gravity's torque]``
        (a symmetric layout), else the least-norm thrusts that do.
    source : str
        Named in errors.

    Raises
    ------
    ModelError
        A rotor layout whose mixer cannot make every component of ``[F, tau_x, tau_y, tau_z]``, hover thrusts
        outside the rotors' limits, or a mass matrix that is not positive definite at hover.
    """
    from .model import ModelError

    data = euler_model.createData()
    q0 = pin.neutral(euler_model)
    M = pin.crba(euler_model, data, q0)
    M = np.triu(M) + np.triu(M, 1).T
    eig = np.linalg.eigvalsh(M)
    if not eig.min() > 1e-12 * max(1.0, eig.max()):
        weakest = channels[int(np.argmin(np.diag(M)))]
        raise ModelError(f"{source}: the mass matrix at hover has eigenvalue {eig.min():.3g}: expected it positive "
                         f"definite (a joint moving no mass? the smallest diagonal entry is {weakest}'s)")
    G = np.array(pin.computeGeneralizedGravity(euler_model, data, q0))
    B = rotors.mixer
    sv = np.linalg.svd(B, compute_uv=False)
    if len(sv) < 4 or sv[-1] < 1e-9 * sv[0]:
        _, _, vt = np.linalg.svd(B.T)
        lost = ["F", "tau_x", "tau_y", "tau_z"][int(np.argmax(np.abs(vt[-1])))]
        same = len(set(rotors.spin.tolist())) == 1
        why = " (every rotor spins the same way, so nothing makes a yaw torque)" if same and lost == "tau_z" else ""
        raise ModelError(f"{source}: the rotor layout's mixer has rank {int(np.sum(sv > 1e-9 * sv[0]))}: expected 4, "
                         f"so that thrust and all three torques can be commanded; it cannot make {lost}{why}")
    # the collective thrust holds the weight, the torques hold gravity's about the hub's origin (zero when the
    # CoM is below or above it): G on phi, theta, psi are the torques about body x, y, z at hover
    i = {c: k for k, c in enumerate(channels)}
    target = np.array([weight, G[i["roll"]], G[i["pitch"]], G[i["yaw"]]])
    equal = np.full(B.shape[1], weight / B[0].sum())          # equal shares: exact on a symmetric layout
    hover = equal if np.allclose(B @ equal, target, rtol=0, atol=1e-12 * weight) else np.linalg.pinv(B) @ target
    if not np.allclose(B @ hover, target, rtol=0, atol=1e-9 * weight):
        raise ModelError(f"{source}: the rotors cannot hold the robot at hover (the mixer makes "
                         f"{np.round(B @ hover, 4).tolist()} of {np.round(target, 4).tolist()})")
    lo, hi = rotors.thrust_min, rotors.thrust_max
    if np.any(hover < lo) or np.any(hover > hi):
        k = int(np.argmax(np.maximum(hover - hi, lo - hover)))
        raise ModelError(f"{source}: rotor {rotors.names[k]} must make {hover[k]:.3f} N to hover (weight "
                         f"{weight:.2f} N): expected within its limits [{lo[k]:g}, {hi[k]:g}] N")
    return NominalModel(M=M, gravity_torque=G, weight=float(weight), hover_thrust=hover,
                        b0=_b0(M, channels), euler_model=euler_model)


def _b0(M: np.ndarray, channels) -> dict:
    """``b0`` per channel (Eq. 24): ``1/M_jj``, the acceleration a unit input on coordinate ``j`` makes with the
    others held. The cascade makes it exact on the attitude and arm channels: it turns the accelerations the
    channels ask for (``b0 u``) into torques through the nominal inertia of hub and arm together
    (:mod:`uar_pin.control.cascade`), so each of those channels sees ``b0`` whatever its coupling to the others."""
    return {c: float(1.0 / M[i, i]) for i, c in enumerate(channels)}
