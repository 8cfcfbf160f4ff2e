"""The geometric SE(3) controller of Lee, Leok & McClamroch (2010) as a controller kind.

Position and attitude errors are taken on SE(3) -- the rotation matrix and the
body rates, not Euler angles -- the law most multirotor simulators and flight
stacks use as their baseline. It sits in the cascade's hub slot
(:attr:`uar_pin.control.kinds.ControllerKind.hub`), at the same rates, in front
of the same allocation; the arm's joints keep the PID baseline's law.

**Position (every position update, 100 Hz by default).** With ``e_x = x - x_d``
and ``e_v = v - v_d`` in world axes, per axis::

    F_des = -k_x e_x - k_v e_v + k_i int(-e_x) dt + m a_d + m g e3      (N, world)

-- Lee's Eq. (11) with the integral term of Goodarzi, Lee & Lee (2013)
("geometric PID"): this toolkit measures no velocity, and the mission grasps a
0.3 kg bottle; without the integral the hub would sag by ``0.3 g / k_x``, 9 cm at
the paper robot's ``k_x``, and the arm's centre of mass would tilt it for good.
``m g`` is the nominal weight, ``m = 1/b0`` the nominal mass (``M_jj`` of x, y, z),
so on the altitude channel the integral only holds what the model misses.
``F_des`` is held until the next position update.

**Desired attitude and thrust (every attitude update, 500 Hz).**
``b3d = F_des/|F_des|`` with the horizontal part seen in the heading of the yaw
reference ``psi_d``: ``a = F_x cos psi_d + F_y sin psi_d``,
``b = -F_x sin psi_d + F_y cos psi_d``, and ``R_d = Rz(psi_d) Ry(theta_d) Rx(phi_d)``
with ``theta_d = atan2(a, F_z)``, ``phi_d = atan2(-b, sqrt(a^2 + F_z^2))`` --
then ``R_d e3 = b3d`` exactly. This is Lee's construction with the body x axis
taken in the vertical plane of the heading (``b1 = y_c x b3d / |.|``,
``y_c = [-sin psi_d, cos psi_d, 0]``) instead of the projection of
``b1d = [cos psi_d, sin psi_d, 0]``: the yaw reference then means what it means
everywhere else in the toolkit (the ZYX yaw of ``q``), and the tilt limit is the
channels cascade's rule -- ``theta_d`` and ``phi_d`` each limited to
``max_tilt``, with ``F_z`` kept within ``[0.1 weight, F_max]`` for the direction
-- so the tilt saturation flag and the health checks mean the same for every
kind. (Lee's ``b1d`` gives a desired heading off the yaw reference by a
second-order amount when pitch and roll are both nonzero; the two constructions
agree at hover and both are singular only near 90 deg of tilt, which the limit
excludes.) Reference offsets on pitch and roll (``horizontal = 0`` flights, Fig. 7)
add to ``theta_d`` and ``phi_d`` as in the channels cascade. The thrust is Lee's
``f = F_des . R e3`` at the measured attitude.

**Attitude (every attitude update).** ::

    e_R = 1/2 vee(R_d^T R - R^T R_d),   e_W = W - R^T R_d W_d                        (Lee Eqs. 10-11)
    M = I_B (D_b (-k_R e_R - k_W e_W + k_I int(-e_R) dt) + R^T R_d dW_d - W x R^T R_d W_d) + W x I_B W

per body axis (``k_R``, ``k_W``, ``k_I`` from the roll, pitch and yaw channels'
``kp``, ``kd``, ``ki`` for body x, y, z). The gains are the channels' generalized
torques per unit error, like the PID baseline's: ``D_b`` (the attitude channels'
nominal ``b0`` on their body axes) turns them into angular accelerations, which the
full nominal inertia ``I_B`` turns into torque -- Lee's ``-k_R e_R - k_W e_W`` with
``k = I_B D_b k_channel``, equal to diagonal gains when ``I_B`` is diagonal, and
exactly the channels cascade's decoupling ``tau_B = I_B W D u`` at hover.
``W_d = W(psi_d, theta_d, phi_d) r_dot`` and ``dW_d = W(...) r_ddot`` come from the
reference input's rates and accelerations (the position loop's tilt commands are
taken as steps, as the channels cascade takes them): finite differences of
``R_d`` would differentiate the 100 Hz staircase of ``F_des`` into spikes of
``1/h`` through a derivative gain -- the noise Lee's continuous-time analysis does
not have.

**No velocity is measured** (the cascade reads ``q`` only): ``v`` and the Euler
rates come from each channel's filtered derivative of its measurement -- the PID
baseline's filter, ``s/(tf s + 1)`` by backward Euler, ``tf = 1/(10 wc)`` -- and
the body rates are ``W = W(psi, theta, phi) [dpsi, dtheta, dphi]`` (Eq. 5).
The states per channel are the PID's: ``[integral, filtered derivative, last y]``;
on the attitude channels the integral is of ``-e_R`` on the channel's body axis
(roll: x, pitch: y, yaw: z), clamped as the PID's when a limit cut the command.

**Gains per channel** (``kp``, ``ki``, ``kd``, ``tf``, in the channel's input units
as the PID's: N/m, N/(m s), N s/m on x, y, z; N m/rad, N m/(rad s), N m s/rad on
yaw, pitch, roll; the arm's joints N m per rad). The defaults are the PID
baseline's bandwidth rule (:mod:`uar_pin.control.gains`): three poles at ``-wc``
on the nominal channel, ``kp = 3 wc^2/b0`` (``k_x = 3 m wc^2``), ``ki = wc^3/b0``,
``kd = 3 wc/b0``, ``tf = 1/(10 wc)``. Near hover the law is then exactly the
bandwidth-matched PID, channel by channel (:data:`KIND`'s ``update`` is that
linearisation, and it is what ``uar analyze`` and the tuner's factors work on;
``tests/control/test_geometric.py`` checks the hub law's Jacobians against it):
the comparison with the PID isolates what SE(3) changes -- large angles, the
thrust's projection, the coupling of the axes -- not a different tuning.

**The arm**: the PID law on each joint (decoupled through ``M_arm(eps)`` as for
every kind), the comparison's baseline joint controller, with the same gain rows.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..core.ops import clip
from ..dynamics.kinematics import body_rate_matrix, rotation_zyx
from .kinds import ControllerKind, HubModel
from .pid import KIND as PID, PidGains, filtered_rate, integrated

__all__ = ["KIND", "GeometricHub", "vee", "hat", "attitude_errors", "lee_moment", "desired_tilt"]


def hat(w):
    """The skew matrix of a 3-vector: ``hat(w) v = w x v``."""
    return ca.vertcat(ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]), ca.horzcat(-w[1], w[0], 0))


def vee(S):
    """The 3-vector of a skew matrix (the inverse of :func:`hat`)."""
    return ca.vertcat(S[2, 1], S[0, 2], S[1, 0])


def attitude_errors(R, R_d, omega, omega_d):
    """Lee's attitude and rate errors (Eqs. 10-11): ``e_R = 1/2 vee(R_d^T R - R^T R_d)`` (rad) and
    ``e_W = W - R^T R_d W_d`` (rad/s, body axes); ``R``, ``R_d`` body to world."""
    e_R = 0.5 * vee(ca.mtimes(R_d.T, R) - ca.mtimes(R.T, R_d))
    return e_R, omega - ca.mtimes(ca.mtimes(R.T, R_d), omega_d)


def lee_moment(R, R_d, omega, omega_d, domega_d, accel, inertia):
    """Lee's moment (N m, body axes) with the feedback as the angular acceleration ``accel`` (rad/s^2, body):
    ``M = J (accel + R^T R_d dW_d - W x R^T R_d W_d) + W x J W`` (``J = inertia``, kg m^2)."""
    J = ca.DM(inertia)
    RtRd = ca.mtimes(R.T, R_d)
    return ca.mtimes(J, accel + ca.mtimes(RtRd, domega_d) - ca.cross(omega, ca.mtimes(RtRd, omega_d))) \
        + ca.cross(omega, ca.mtimes(J, omega))


def desired_tilt(F, psi_d, weight: float, f_total_max: float, max_tilt: float):
    """Pitch and roll (rad) of ``R_d = Rz(psi_d) Ry(theta_d) Rx(phi_d)`` whose thrust axis is along the force
    ``F`` (3, N, world), each limited to ``max_tilt`` (module docstring); ``F_z`` is taken within
    ``[0.1 weight, f_total_max]`` for the direction."""
    cps, sps = ca.cos(psi_d), ca.sin(psi_d)
    a = F[0] * cps + F[1] * sps
    b = -F[0] * sps + F[1] * cps
    fz = clip(F[2], 0.1 * weight, f_total_max)
    theta = clip(ca.atan2(a, fz), -max_tilt, max_tilt)
    phi = clip(ca.atan2(-b, ca.sqrt(a * a + fz * fz)), -max_tilt, max_tilt)
    return theta, phi


class GeometricHub:
    """The hub law of the geometric kind (module docstring; protocol: ``ControllerKind.hub``).

    Its own states: ``F_des`` (3, N, world), held from one position update to the next.
    """

    n_state = 3

    @staticmethod
    def rest(model: HubModel, hover_u):
        """At rest the weight is fed forward: the altitude channel's integral holds only what is left of it."""
        held = list(hover_u)
        iz = model.pos[2]
        held[iz] = hover_u[iz] - model.weight
        return held, [hover_u[i] for i in model.pos]

    @staticmethod
    def position(model: HubModel, s, y, r, r_dot, r_ddot, g, d, u_cmd, u_in, hub):
        """``F_des`` per world axis: each axis the PID law on ``-e_x`` (its linearisation is the channel's own
        law), the weight fed forward on z.

        What each law is told was applied (its anti-windup): on x and y the force the last thrust made at the
        measured attitude, ``f R e3`` (as the channels cascade tells them Eq. 22's); on z the last ``F_des,z``
        less the thrust a limit cut (commanded ``u_cmd[z]`` minus made ``u_in[z]``) -- not ``f (R e3)_z``,
        which differs from ``F_des,z`` whenever the thrust axis is still turning towards ``F_des`` and would
        freeze the altitude integral through every manoeuvre. (The law uses the pair only for its clamp, whose
        dead band is relative to the applied input: told with the weight, the band stays above float rounding
        of the thrust.) Returns the applied forces of x and y (``u_app``); z's is the thrust, set by the
        attitude update."""
        ix, iy, iz = model.pos
        R = rotation_zyx(*(y[i] for i in model.att))
        force = u_in[iz] * R[:, 2]                    # what the rotors' last thrust made, world axes
        told = {ix: force[0], iy: force[1], iz: hub[2] - (u_cmd[iz] - u_in[iz])}
        feedforward = {ix: 0.0, iy: 0.0, iz: model.weight}
        states, commands = {}, {}
        for k, i in enumerate(model.pos):
            states[i], u = PID.update(s[:, i], y[i], told[i], r[i], r_dot[i], r_ddot[i], g[:, i], d[:, i],
                                      model.h_position, hub[k], model.b0_nominal[i])
            commands[i] = u + feedforward[i]
        return states, commands, {ix: force[0], iy: force[1]}, ca.vertcat(*(commands[i] for i in model.pos))

    @staticmethod
    def attitude(model: HubModel, s, y, r, r_dot, r_ddot, g, d, u_cmd, u_in, hub, horizontal, to_channels):
        """Desired attitude and thrust from the held ``F_des``, then Lee's moment (module docstring)."""
        att = model.att
        iyaw, ipitch, iroll = att
        F = ca.vertcat(hub[0] * horizontal, hub[1] * horizontal, hub[2])
        psi_d = r[iyaw]
        theta_p, phi_p = desired_tilt(F, psi_d, model.weight, model.f_total_max, model.max_tilt)
        ref_att = ca.vertcat(theta_p, phi_p) * horizontal
        euler_d = (psi_d, ref_att[0] + r[ipitch], ref_att[1] + r[iroll])
        euler = [y[i] for i in att]
        R, R_d = rotation_zyx(*euler), rotation_zyx(*euler_d)
        thrust = ca.dot(F, R[:, 2])                                              # f = F_des . R e3
        rates = [filtered_rate(s[:, i], y[i], d[:, i]) for i in att]             # yaw, pitch, roll rates
        omega = ca.mtimes(body_rate_matrix(*euler), ca.vertcat(*rates))          # body rates (Eq. 5)
        W_d = body_rate_matrix(*euler_d)
        omega_d = ca.mtimes(W_d, ca.vertcat(*(r_dot[i] for i in att)))
        domega_d = ca.mtimes(W_d, ca.vertcat(*(r_ddot[i] for i in att)))
        e_R, e_W = attitude_errors(R, R_d, omega, omega_d)
        # the body axes in the attitude channels' order (yaw, pitch, roll) <-> (z, y, x): P = W(0, 0, 0)
        P = np.asarray(ca.DM(body_rate_matrix(0.0, 0.0, 0.0)))
        e_R_ch, e_W_ch = ca.mtimes(ca.DM(P.T), e_R), ca.mtimes(ca.DM(P.T), e_W)
        # conditional integration: the integral holds slow torques (the arm's centre of mass), not an upset --
        # frozen while the attitude error is beyond what the position loop may ask (|e_R| >= sin(max_tilt))
        upset = ca.dot(e_R, e_R) >= np.sin(model.max_tilt) ** 2
        integrals = [ca.if_else(upset, s[0, i], integrated(s[0, i], -e_R_ch[k], u_cmd[i], u_in[i], model.h_attitude))
                     for k, i in enumerate(att)]
        accel_ch = [model.b0_attitude[k] * (-g[0, i] * e_R_ch[k] - g[2, i] * e_W_ch[k] + g[1, i] * integrals[k])
                    for k, i in enumerate(att)]
        accel = ca.mtimes(ca.DM(P), ca.vertcat(*accel_ch))                       # body x, y, z
        tau_B = lee_moment(R, R_d, omega, omega_d, domega_d, accel, model.inertia)
        u = to_channels(tau_B)
        states = {i: ca.vertcat(integrals[k], rates[k], y[i]) for k, i in enumerate(att)}
        commands = {i: u[k] for k, i in enumerate(att)}
        return states, commands, thrust, tau_B, ref_att


KIND = ControllerKind(
    name="geometric",
    title="Geometric SE(3)",
    gains=PidGains,
    units={"kp": "{u} per unit error (k_x on x, y, z; k_R on yaw, pitch, roll: their body axis)",
           "ki": "{u} per unit error s (integral of -e_x, -e_R)",
           "kd": "{u} s per unit error (k_v, k_Omega)", "tf": "s, derivative filter (the velocity estimate)"},
    default=PID.default,
    derived=PID.derived,
    initial=PID.initial,
    update=PID.update,               # the hub law's linearisation at hover; the arm's joint law
    tuning_keys=PID.tuning_keys,
    tuned_gains=PID.tuned_gains,
    factors_to_gains=PID.factors_to_gains,
    default_factor=PID.default_factor,
    factor_bounds=PID.factor_bounds,
    disturbance_state=None,
    state_doc="[integral, filtered derivative, last y] (geometric SE(3): integral of -e_x or -e_R)",
    gain_doc="kp, ki, kd, tf (geometric SE(3): k_x/k_R, integral, k_v/k_Omega, filter)",
    gain_names_doc="kp, ki, kd, tf",
    derived_doc="tf/(tf+h), 1/(tf+h), (unused) (derivative filter)",
    hub=GeometricHub(),
)
