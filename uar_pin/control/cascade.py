"""The cascade of Fig. 3 as one CasADi definition: position -> attitude -> allocation, and the arm.

**Rates** (multi-rate, driven by a step counter at the plant rate ``dt``):

* position loop (x, y, z) every ``position_divider`` plant steps -- 100 Hz at
  the default 1 ms step and divider 10;
* attitude loop (yaw, pitch, roll), arm loop (eps1, eps2) and allocation
  every ``attitude_divider`` plant steps -- 500 Hz at divider 2.

Commands are held between updates (zero-order hold), as on a flight
controller.

**Position loop.** Each of x, y, z is a channel whose input is the force on
that coordinate (N). Eq. 22 says that near hover the generalized force on
``[x, y, z]`` is ``N F`` with ``N = [theta c_psi + phi s_psi, theta s_psi -
phi c_psi, 1]``; inverting it gives the total thrust ``F = u_z`` and the
attitude references ``theta_d = (u_x c_psi + u_y s_psi) / F``,
``phi_d = (u_x s_psi - u_y c_psi) / F``, limited to ``max_tilt``. A
``horizontal`` input of 0 switches x and y off (altitude hold only), so that
attitude references come from the reference input alone (Fig. 7).

**Attitude loop.** Yaw, pitch and roll channels output the generalized torque
``u`` on their Euler angle, as in the paper. Eq. 21 maps body torques to these
through ``T^T R_B``; inverting it alone (``tau_B = (T^T R_B)^-1 u``) leaves the
channels coupled through the inertia -- for this hub, whose ``Izz`` is six
times smaller than ``Ixx``, ``M_psi,phi = -Ixx sin(theta)`` is as large as
``M_psi,psi`` at 10-15 deg of pitch, and the decentralized loops then lock
into a limit cycle under combined roll and pitch. The body torque is therefore
``tau_B = I_B W (D u)``: ``D u`` are the Euler accelerations the channels ask
for (``D = diag(b0)`` of the nominal model at hover), ``W = R_B^T T`` turns them
into body angular accelerations, and ``I_B`` (the nominal rotational inertia in
body axes) into torques. At hover this is exactly ``(T^T R_B)^-1 u``; away
from it, the coupling is the nominal model's, and only the mismatch is left
to the observers. The applied torque is mapped back the same way.

**Allocation** (:mod:`uar_pin.control.allocation`) turns ``[F, tau_B]`` into six rotor
thrusts with the flight-stack saturation rule; the wrench the rotors will
actually make is mapped back to each channel's input and fed to its observer
(or to the PID's anti-windup), so nothing winds up. Arm torques are limited
to the joints' effort.

**Observers that know the actuator** (``CascadeOptions.observer_lag``). The
rotors answer a thrust command through a first-order lag (``tau`` per rotor,
30 ms on the paper's robot) that Eq. 24's channel model lacks: the paper's
observers, told the command, lump the lag into ``f`` and the attitude loop
rings at ~5 Hz under a torque step. With the option, the controller runs the
lag's exact discretisation per rotor -- over an attitude period ``h`` with
the command ``f`` held, the thrust goes from ``f0`` to ``f + (f0 - f) a``,
``a = exp(-h/tau)``, averaging ``f + (f0 - f)(tau/h)(1 - a)`` -- and feeds the
observers the wrench of that average (state ``rotor_model``). Analysis with
the lag: :func:`uar_pin.control.stability.lag_discrete_matrix`. Measured on the
paper's robot (0.5 N m roll torque step, default gains): the 5.3 Hz ringing
goes (the loop's slowest pole pair moves from 5.3 Hz with damping 0.04 to
3.5 Hz with 0.59), and the peak roll error grows from 0.67 to 0.91 deg, since
the observer no longer over-reacts with the lag lumped into ``f``; with wc and
wo raised 1.3x and 1.5x the lag-aware loop gives 0.59 deg without ringing.
PID has no observer and is unchanged by the option.

**A hub law** (:attr:`uar_pin.control.kinds.ControllerKind.hub`, the geometric SE(3) kind's
:class:`~uar_pin.control.geometric.GeometricHub`) replaces the position loop's per-channel laws, Eq. 22's
inversion and the attitude channels with its own law at the same rates; what it returns -- the total
thrust and the body torque -- goes to the same allocation, and the channels' commanded and applied inputs
keep their meaning (the position channels' forces, the thrust, the attitude channels' torques mapped back
through the decoupling), so saturation flags, health and metrics read every kind alike. The arm's channels
run the kind's per-channel law as for every kind.

**State** of the controller (flat vector, :attr:`Cascade.index`): per channel
three observer states (LADRC ``z = [y, y', f]``; PID ``[integral, filtered
derivative, last measurement]``), the commanded and the applied input per
channel, the held attitude references, the held actuator commands and the
step counter. The gains (and constants derived from them) are a parameter
vector passed to every step, so one compiled closed loop serves every gain set
(tuning, Monte-Carlo).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .allocation import Allocator, allocator
from ..dynamics.kinematics import body_rate_matrix, body_rate_matrix_inverse
from ..dynamics.twin import Model, crba, gravity_torque
from ..core.ops import clip
from .gains import CHANNELS, LOOPS, CascadeGains, GainsError
from .kinds import N_DER, N_GAIN, N_OBS, HubModel, controller_kind
from .schedule import LoopSchedule

__all__ = ["CascadeOptions", "Cascade", "N_OBS", "N_GAIN", "N_PARAM", "n_param"]


def n_param(n_channels: int) -> int:
    """Length of the parameter vector of a cascade with ``n_channels`` channels: gains, then derived constants."""
    return n_channels * (N_GAIN + N_DER)


N_PARAM = n_param(len(CHANNELS))    # the paper's robot's; a cascade has its own (cascade.n_param)


@dataclass(frozen=True)
class CascadeOptions:
    """Structure and rates of the cascade.

    Attributes
    ----------
    kind : str
        A registered controller kind (:data:`uar_pin.control.kinds.KIND_NAMES`: "ladrc", "pid", "geometric").
    dt : float
        Plant step, s (the controller's clock).
    attitude_divider, position_divider : int
        Attitude/arm and position loops run every that many plant steps.
    max_tilt : float
        Limit on the pitch and roll references of the position loop, rad.
    observer_lag : bool
        Tell the observers the thrust the rotors make, not the one commanded: a model of each rotor's
        first-order lag (``robot.rotors.motor_time_constant``) runs in the controller, and the wrench it
        predicts over each attitude period is the input the hub channels' observers are fed (module
        docstring, "Observers that know the actuator"). Off: the paper's observers, told the command. Only for
        kinds with an observer (LADRC); a kind without one (PID) is unchanged by it.
    """

    kind: str = "ladrc"
    dt: float = 0.001
    attitude_divider: int = 2
    position_divider: int = 10
    max_tilt: float = 0.5
    observer_lag: bool = False

    def __post_init__(self):
        controller_kind(self.kind)
        if self.position_divider % self.attitude_divider:
            raise GainsError(f"position_divider = {self.position_divider}: expected a multiple of "
                             f"attitude_divider = {self.attitude_divider}")

    @property
    def h_attitude(self) -> float:
        return self.dt * self.attitude_divider

    @property
    def h_position(self) -> float:
        return self.dt * self.position_divider

    def period(self, channel: str) -> float:
        return self.h_position if channel in LOOPS["position"] else self.h_attitude


def _layout(NC: int, N_ROTORS: int, N_JOINTS: int, n_rotor_model: int = 0, n_hub: int = 0) -> dict[str, slice]:  # noqa: N803
    """The controller state: per channel the kind's states, commanded and applied inputs; the attitude
    references; the held actuator commands; the rotor-lag model's thrusts (``n_rotor_model``: the rotors with
    :attr:`CascadeOptions.observer_lag`, else none) and the inputs the observers are then told per channel
    (``u_app`` stays what the allocation lets through); a hub law's own states (``n_hub``, the kind's
    ``hub.n_state``: the geometric kind's held force ``F_des``; none for per-channel kinds); the step counter."""
    sizes = [("obs", NC * N_OBS), ("u_cmd", NC), ("u_app", NC), ("ref_att", 2), ("hold", N_ROTORS + N_JOINTS),
             ("rotor_model", n_rotor_model), ("u_obs", NC if n_rotor_model else 0), ("hub", n_hub),
             ("counter", 1)]
    out, k = {}, 0
    for name, n in sizes:
        out[name] = slice(k, k + n)
        k += n
    # the held actuator commands: rotor thrusts, then joint torques
    out["hold_thrust"] = slice(out["hold"].start, out["hold"].start + N_ROTORS)
    out["hold_torque"] = slice(out["hold_thrust"].stop, out["hold"].stop)
    return out


@dataclass(frozen=True)
class Cascade:
    """The controller as CasADi functions; build with ``Cascade.build(robot, options)``.

    Attributes
    ----------
    params : casadi.Function
        ``params(gains[8x4]) -> p``: the parameter vector -- the gains and the
        constants derived from them (observer gains for the loop's period,
        derivative-filter coefficients) -- passed to every step.
    init : casadi.Function
        ``init(y0[NC], p) -> xc0``: the controller state at rest at the
        measured pose ``y0``, hover commands held, observers warm (the z
        channel's disturbance estimate starts at ``-g``, the joints' at their
        gravity torque at ``y0``, so nothing sags at the start).
    step : casadi.Function
        ``step(xc, y[NC], r[3 NC], horizontal, p) -> (xc_next, thrust_cmd[rotors] (N),
        arm_torque[2] (N m), saturated)``, called at every plant step; ``r``
        holds the references (NC), their rates (NC) and accelerations (NC); a
        switch on the step counter runs one of :attr:`cases`.
    cases : tuple of casadi.Function
        The step specialised to "position and attitude update", "attitude
        update" and "hold" (same signature, plain SX: they inline).
    index : dict of slice
        Layout of the controller state.
    hub_model : HubModel
        What a hub law is told of the robot and the loops (:class:`uar_pin.control.kinds.HubModel`).
    """

    robot: object
    options: CascadeOptions
    allocator: Allocator = field(repr=False)
    init: ca.Function = field(repr=False)
    step: ca.Function = field(repr=False)
    index: dict = field(repr=False)
    cases: tuple = field(repr=False, default=())
    params: ca.Function | None = field(repr=False, default=None)
    channels: tuple = field(repr=False, default=CHANNELS)
    n_param: int = field(repr=False, default=N_PARAM)
    hub_model: HubModel | None = field(repr=False, default=None)

    def case_index(self, counter):
        """Which of :attr:`cases` runs at this counter value: 0 position + attitude, 1 attitude, 2 hold
        (the rule of :class:`~uar_pin.control.schedule.LoopSchedule`, a CasADi expression)."""
        return LoopSchedule.of(self.options).case_index(counter)

    @property
    def n_state(self) -> int:
        return self.index["counter"].stop

    @staticmethod
    def build(robot, options: CascadeOptions | None = None) -> "Cascade":
        options = options or CascadeOptions()
        kind = controller_kind(options.kind)
        alloc = allocator(robot)
        channels, loops = robot.channels, robot.loops
        NC, N_ROTORS, N_JOINTS = len(channels), robot.rotors.count, robot.joints.count   # noqa: N806
        POS, ATT, ARM = ([channels.index(c) for c in loops[k]] for k in ("position", "attitude", "arm"))  # noqa: N806
        N_PARAM = n_param(NC)                                                             # noqa: N806
        # the rotor-lag model feeds observers; a kind without one (PID: its anti-windup is told the command) has none
        rotor_model_on = options.observer_lag and kind.disturbance_state is not None
        hub = kind.hub          # a hub law replacing the per-channel position and attitude laws, or None
        idx = _layout(NC, N_ROTORS, N_JOINTS, N_ROTORS if rotor_model_on else 0, hub.n_state if hub else 0)
        # the rotor-lag model (observer_lag): over an attitude period h with the command f held, a first-order
        # lag of time constant tau goes from f0 to f + (f0 - f) a, a = exp(-h/tau), and makes on average
        # f + (f0 - f) c, c = (tau/h)(1 - a) -- the input the observers' ZOH model holds over the period
        tau = np.asarray(robot.rotors.motor_time_constant, dtype=float)
        h_att = options.h_attitude
        lag_a = np.exp(-h_att / np.maximum(tau, 1e-300))
        lag_c = np.where(tau > 0.0, tau / h_att * (1.0 - lag_a), 0.0)
        nominal = robot.nominal
        weight = nominal.weight
        effort = robot.joints.effort
        n_rotors = robot.rotors.count
        f_total_max = robot.rotors.total_thrust_max
        # nominal rotational inertia of the whole robot in body axes at hover, and the attitude channels'
        # nominal b0: M_att(0) = W0^T I_B W0 with W0 the body-rate matrix at zero attitude
        M0 = nominal.M
        W0 = np.asarray(ca.DM(body_rate_matrix(0.0, 0.0, 0.0)))
        I_B = np.linalg.inv(W0).T @ M0[ATT][:, ATT] @ np.linalg.inv(W0)
        D = 1.0 / np.diag(M0[ATT][:, ATT])
        b0_nominal = 1.0 / np.diag(M0)        # for the PID's acceleration feed-forward
        # the arm's joints decoupled the same way through the arm's nominal inertia at the measured configuration,
        # tau = M_arm(eps) (D_arm u): the joint-space inertia of a chain changes as it folds and unfolds (a
        # turret's by orders of magnitude between hanging and stretched out), so each joint's channel sees its
        # b0 = D_arm wherever the arm is. The hub's pose does not enter M_arm.
        M_arm = M0[np.ix_(ARM, ARM)] if ARM else np.zeros((0, 0))
        D_arm = 1.0 / np.diag(M_arm) if ARM else np.zeros(0)
        decouple_arm = bool(ARM)
        hub_model = HubModel(pos=tuple(POS), att=tuple(ATT), weight=float(weight), f_total_max=float(f_total_max),
                             max_tilt=options.max_tilt, inertia=I_B, b0_attitude=D, b0_nominal=b0_nominal,
                             h_position=options.h_position, h_attitude=options.h_attitude)
        arm_model = Model(robot.model) if ARM else None

        arm_inertia_fn = []                    # built on first use, then called: one CRBA graph for every case

        def arm_inertia(eps):
            """M_arm at joint angles ``eps`` (hub at rest at the origin), a CasADi expression."""
            if not arm_inertia_fn:
                e = ca.SX.sym("eps", len(ARM))
                q = ca.vertcat(ca.SX.zeros(robot.model.nq - len(ARM), 1), e)
                arm_inertia_fn.append(ca.Function("M_arm", [e], [crba(arm_model, arm_model.createData(), q)[6:, 6:]]))
            return arm_inertia_fn[0](eps)

        # ---- parameters and initial state ----------------------------------------------
        G = ca.SX.sym("gains", NC, N_GAIN)
        derived = []
        for i, c in enumerate(channels):
            derived += kind.derived(G[i, :], options.period(c))   # e.g. LADRC's observer gain, PID's filter
        params = ca.Function("cascade_params", [G], [ca.vertcat(ca.reshape(G.T, NC * N_GAIN, 1), *derived)],
                             ["gains"], ["p"])
        y0 = ca.SX.sym("y0", NC)
        p = ca.SX.sym("p", N_PARAM)
        gains = ca.reshape(p[0:NC * N_GAIN], N_GAIN, NC)
        # the inputs that hold the robot at rest at y0: the weight on z, the arm's gravity torque on the joints
        gravity = gravity_torque(robot.model, ca.vertcat(0, 0, 0, y0[ATT[0]:]))
        hover_u = [0.0] * NC
        hover_u[channels.index("z")] = weight
        for i in ATT + ARM:            # gravity's torques about the hub (zero for a CoM under the hub) and the joints
            hover_u[i] = gravity[i]
        if decouple_arm:               # the channel inputs whose decoupled torques hold the arm against gravity
            g_arm = ca.vertcat(*[gravity[i] for i in ARM])
            held = ca.solve(arm_inertia(y0[ARM[0]:ARM[-1] + 1]), g_arm) / ca.DM(D_arm)
            for k, i in enumerate(ARM):
                hover_u[i] = held[k]
        held = hover_u          # what each channel's states hold at rest (a hub law may feed some of it forward)
        if hub:
            held, hub0 = hub.rest(hub_model, hover_u)
        obs = []
        for i in range(NC):
            obs += kind.initial(y0[i], held[i], gains[:, i])   # at rest, holding hover_u
        xc = ca.SX.zeros(idx["counter"].stop, 1)
        xc[idx["obs"]] = ca.vertcat(*obs)
        xc[idx["u_cmd"]] = ca.vertcat(*hover_u)
        xc[idx["u_app"]] = ca.vertcat(*hover_u)
        xc[idx["hold"]] = ca.vertcat(*nominal.hover_thrust, *[hover_u[i] for i in ARM])
        if rotor_model_on:
            xc[idx["rotor_model"]] = ca.DM(nominal.hover_thrust)
            xc[idx["u_obs"]] = ca.vertcat(*hover_u)
        if hub:
            xc[idx["hub"]] = ca.vertcat(*hub0)
        init = ca.Function("cascade_init", [y0, p], [xc], ["y0", "p"], ["xc0"])

        # ---- step -------------------------------------------------------------------------
        # Three specialisations -- position and attitude update, attitude update only, hold -- selected by
        # the step counter with a switch, so the generated C computes a loop only at the steps where it runs.
        def build(pos_update: bool, att_update: bool, name: str) -> ca.Function:
            x = ca.SX.sym("xc", idx["counter"].stop)
            y, r_all = ca.SX.sym("y", NC), ca.SX.sym("r", 3 * NC)
            r, r_dot, r_ddot = r_all[0:NC], r_all[NC:2 * NC], r_all[2 * NC:3 * NC]
            horizontal = ca.SX.sym("horizontal")
            p = ca.SX.sym("p", N_PARAM)
            gains = ca.reshape(p[0:NC * N_GAIN], N_GAIN, NC)
            der = ca.reshape(p[NC * N_GAIN:], N_DER, NC)
            obs = ca.reshape(x[idx["obs"]], N_OBS, NC)
            u_cmd, u_app = x[idx["u_cmd"]], x[idx["u_app"]]

            def channel(i, ref, applied, ref_dot=0.0, ref_ddot=0.0):
                """New states and commanded input of channel i (the kind's law); ``applied``: its input of the
                last period; ``ref_dot``, ``ref_ddot``: the reference's rate and acceleration (0 for steps)."""
                return kind.update(obs[:, i], y[i], applied, ref, ref_dot, ref_ddot, gains[:, i], der[:, i],
                                   options.period(channels[i]), u_cmd[i], b0_nominal[i])

            psi, theta, phi = (y[i] for i in ATT)        # yaw, pitch, roll: q's ZYX angles (Eq. 1)
            cps, sps = ca.cos(psi), ca.sin(psi)
            new_obs = [obs[:, i] for i in range(NC)]
            new_cmd = [u_cmd[i] for i in range(NC)]
            new_app = [u_app[i] for i in range(NC)]
            # what the observers are told was applied: u_app, or with the rotor-lag model its own record
            u_in = x[idx["u_obs"]] if rotor_model_on else u_app
            new_in = [u_in[i] for i in range(NC)]
            ref_att = x[idx["ref_att"]]                 # pitch, roll references held from the last position update
            hold = x[idx["hold"]]
            rotor_model = x[idx["rotor_model"]]
            hub_state = x[idx["hub"]]
            saturated = ca.SX(0.0)

            def to_channels(tau):
                """The attitude channels' inputs (yaw, pitch, roll) whose decoupled torque is the body torque
                ``tau`` (3, N m): ``u = D^-1 W^-1 I_B^-1 tau``, the decoupling inverted."""
                return ca.mtimes(body_rate_matrix_inverse(psi, theta, phi),
                                 ca.mtimes(ca.DM(np.linalg.inv(I_B)), tau)) / ca.DM(D)
            ix, iy, iz = POS

            if pos_update and hub:
                states, commands, applied, hub_state = hub.position(hub_model, obs, y, r, r_dot, r_ddot, gains, der,
                                                                    u_cmd, u_in, hub_state)
                for i in POS:
                    new_obs[i], new_cmd[i] = states[i], commands[i]
                for i, a in applied.items():
                    new_app[i] = new_in[i] = a
            elif pos_update:
                # inputs applied over the last period: the thrust the rotors made and, for x and y, the forces it
                # makes at the measured attitude (Eq. 22) -- the attitude loop's lag is then plant to the
                # observer, not an error in what it is told was applied
                F_app = u_in[iz]
                applied = {ix: F_app * (theta * cps + phi * sps), iy: F_app * (theta * sps - phi * cps), iz: F_app}
                u_pos = {}
                for i in POS:
                    new_obs[i], u_pos[i] = channel(i, r[i], applied[i], r_dot[i], r_ddot[i])
                    new_cmd[i] = u_pos[i]
                    new_app[i] = new_in[i] = applied[i]
                F_safe = clip(u_pos[iz], 0.1 * weight, f_total_max)
                theta_d = clip((u_pos[ix] * cps + u_pos[iy] * sps) / F_safe, -options.max_tilt, options.max_tilt)
                phi_d = clip((u_pos[ix] * sps - u_pos[iy] * cps) / F_safe, -options.max_tilt, options.max_tilt)
                ref_att = ca.vertcat(theta_d, phi_d) * horizontal

            if att_update:
                # attitude: references from the position loop plus the reference input
                if hub:        # the hub law: thrust, body torque and the attitude it holds, from its own states
                    states, commands, new_cmd[iz], tau_B, ref_att = hub.attitude(
                        hub_model, obs, y, r, r_dot, r_ddot, gains, der, u_cmd, u_in, hub_state, horizontal, to_channels)
                    for i in ATT:
                        new_obs[i], new_cmd[i] = states[i], commands[i]
                else:
                    iyaw, ipitch, iroll = ATT
                    refs = {iyaw: r[iyaw], ipitch: ref_att[0] + r[ipitch], iroll: ref_att[1] + r[iroll]}
                    u_att = []
                    for i in ATT:
                        new_obs[i], new_cmd[i] = channel(i, refs[i], u_in[i], r_dot[i], r_ddot[i])
                        u_att.append(new_cmd[i])
                    # decoupled through the nominal inertia: tau_B = I_B W D u (module docstring)
                    W = body_rate_matrix(psi, theta, phi)
                    tau_B = ca.mtimes(ca.DM(I_B), ca.mtimes(W, ca.DM(D) * ca.vertcat(*u_att)))
                thrust = clip(new_cmd[iz], 0.0, f_total_max)            # the position loop's held thrust
                f_cmd, alloc_sat = alloc.expression(ca.vertcat(thrust, tau_B))
                def channel_inputs(f, into):
                    """The thrust and the attitude channels' inputs that rotor thrusts ``f`` make, mapped back
                    through the decoupling, written into the list ``into``."""
                    wrench = ca.mtimes(ca.DM(alloc.B), f)
                    u = to_channels(wrench[1:4])
                    for k, i in enumerate(ATT):
                        into[i] = u[k]
                    into[iz] = wrench[0]

                channel_inputs(f_cmd, new_app)                          # the wrench the rotors will make
                if rotor_model_on:     # the observers are told the wrench the lagging rotors make, modelled
                    f_lagged = f_cmd + (rotor_model - f_cmd) * ca.DM(lag_c)      # the average over the period
                    rotor_model = ca.DM(lag_a) * rotor_model + (1.0 - ca.DM(lag_a)) * f_cmd   # at its end
                    channel_inputs(f_lagged, new_in)
                # arm
                arm_tau, arm_sat = [], 0
                for k, i in enumerate(ARM):
                    new_obs[i], new_cmd[i] = channel(i, r[i], u_in[i], r_dot[i], r_ddot[i])
                wanted = [new_cmd[i] for i in ARM]
                if decouple_arm:           # tau = M_arm(eps) D u, then limited; the applied input mapped back the same way
                    M_eps = arm_inertia(y[ARM[0]:ARM[-1] + 1])
                    wanted = ca.vertsplit(ca.mtimes(M_eps, ca.DM(D_arm) * ca.vertcat(*wanted)))
                for k, i in enumerate(ARM):
                    tau = clip(wanted[k], -effort[k], effort[k])
                    arm_tau.append(tau)
                    arm_sat = ca.logic_or(arm_sat, ca.fabs(wanted[k]) > effort[k])
                applied_arm = arm_tau
                if decouple_arm:
                    applied_arm = ca.vertsplit(ca.solve(M_eps, ca.vertcat(*arm_tau)) / ca.DM(D_arm))
                for k, i in enumerate(ARM):
                    new_app[i] = new_in[i] = applied_arm[k]
                hold = ca.vertcat(f_cmd, *arm_tau)
                tilt_sat = ca.logic_or(ca.fabs(ref_att[0]) >= options.max_tilt - 1e-12,
                                       ca.fabs(ref_att[1]) >= options.max_tilt - 1e-12)
                thrust_sat = ca.logic_or(new_cmd[iz] > f_total_max, new_cmd[iz] < 0.0)
                saturated = ca.if_else(ca.logic_or(ca.logic_or(alloc_sat > 0.5, arm_sat),
                                                   ca.logic_or(tilt_sat, thrust_sat)), 1.0, 0.0)

            x_next = ca.vertcat(ca.vertcat(*new_obs), ca.vertcat(*new_cmd), ca.vertcat(*new_app), ref_att, hold,
                                rotor_model, ca.vertcat(*new_in) if rotor_model_on else ca.SX(0, 1), hub_state,
                                ca.fmod(x[idx["counter"]] + 1, options.position_divider))
            return ca.Function(name, [x, y, r_all, horizontal, p], [x_next, hold[0:N_ROTORS], hold[N_ROTORS:], saturated],
                               ["xc", "y", "r", "horizontal", "p"],
                               ["xc_next", "thrust_cmd", "arm_torque", "saturated"])

        cases = (build(True, True, "cascade_step_position"), build(False, True, "cascade_step_attitude"),
                 build(False, False, "cascade_step_hold"))
        switch = ca.Function.conditional("cascade_switch", list(cases[:2]), cases[2])
        xm = ca.MX.sym("xc", idx["counter"].stop)
        ym, rm, hm, pm = ca.MX.sym("y", NC), ca.MX.sym("r", 3 * NC), ca.MX.sym("horizontal"), ca.MX.sym("p", N_PARAM)
        counter = xm[idx["counter"].start]
        which = LoopSchedule.of(options).case_index(counter)
        outs = switch(which, xm, ym, rm, hm, pm)
        step = ca.Function("cascade_step", [xm, ym, rm, hm, pm], outs, ["xc", "y", "r", "horizontal", "p"],
                           ["xc_next", "thrust_cmd", "arm_torque", "saturated"])
        return Cascade(robot=robot, options=options, allocator=alloc, init=init, step=step, index=idx, cases=cases,
                       params=params, channels=channels, n_param=N_PARAM, hub_model=hub_model)

    def parameters(self, gains: CascadeGains) -> np.ndarray:
        """Parameter vector (``n_param``) of ``gains``: the gains and the constants derived from them."""
        if gains.kind != self.options.kind:
            raise GainsError(f"gains of kind {gains.kind!r} for a {self.options.kind!r} cascade")
        return np.asarray(self.params(gains.matrix(self.channels))).ravel()

    def initial_state(self, y0, gains: CascadeGains) -> np.ndarray:
        """Controller state (numeric) at rest at the measured pose ``y0`` (NC) with ``gains``."""
        return np.asarray(self.init(np.asarray(y0, dtype=float), self.parameters(gains))).ravel()

    def observer(self, xc: np.ndarray) -> np.ndarray:
        """Observer states (..., NC, 3) from controller states (..., n): LADRC ``[z1, z2, z3]`` per channel."""
        xc = np.asarray(xc)
        return xc[..., self.index["obs"]].reshape(*xc.shape[:-1], len(self.channels), N_OBS)
