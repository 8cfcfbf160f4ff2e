"""The plant: rigid-body dynamics + rotor actuation + payload + disturbances, one CasADi definition.

Everything is sized from the robot (:class:`PlantLayout`, ``plant.layout``;
the paper's robot: nq = 8, six rotors, two joints, nx = nu = 22). State ``x``
(``layout.state``): ``q`` (nq = 6 + joints, Eq. 1), ``v = dq/dt`` (nq), and the
rotor thrusts ``f`` (N) that the first-order motor lag integrates.

Input ``u`` per step (``layout.input``), held over the step:

* ``thrust_cmd`` (rotors, N): rotor thrust commands, clipped to each rotor's
  ``[thrust_min, thrust_max]`` (the rotors cannot do more);
* ``arm_torque`` (joints, N m): joint torques;
* ``tau_D`` (nq): the external generalized disturbance of Eq. 10, in the
  units of each coordinate (N on x, y, z; N m on psi, theta, phi and the joints);
* ``wind`` (3, N): a force on the hub's centre of mass, world axes;
* ``payload_mass`` (kg): the point mass held at ``ee`` (0 before a grasp);
* ``mass_scale``, ``inertia_scale`` (1): the true vehicle against the
  parameters -- every body's mass and rotational inertia multiplied by these
  (1 for the nominal robot), so that robustness studies need no recompile.

Generalized forces are **exact at any attitude**: the rotors' body wrench
(``robot.rotors.wrench``, :mod:`uar_pin.robot.rotors`) is mapped through the hub's
body-frame Jacobian, ``tau = J_B^T w_B`` (DESIGN.md). The paper's small-angle
map of Eqs. 21-22 is :func:`paper_generalized_force`; it is what the
controller inverts, and a test shows the two agree to first order near hover.

Joint limits are enforced physically by a one-sided spring-damper acting only
beyond a limit, ``tau = -k (q - q_lim) - d dq`` with ``arm.limit_stiffness``
and ``arm.limit_damping`` (20 N m/rad and 0.5 N m s/rad: with joint 2's
effective inertia of ~1e-3 kg m^2 a contact mode of ~144 rad/s, i.e.
omega h = 0.14 at the 1 ms step, well inside RK4's accurate range).

Integration is fixed-step RK4 (default) or semi-implicit Euler, both
generated from the CasADi twin. The plant uses the Euler root (the paper's
coordinates); ZYX angles are singular at pitch +-90 deg, which a rollout
treats as divergence (``max_pitch_deg``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..core.errors import UarError
from ..dynamics import twin
from ..core.ops import clip
from ..dynamics.kinematics import euler_rate_matrix, rotation_zyx
from ..robot.model import EULER_COORDINATES, Robot, payload_inertia
from ..robot.urdf import ARM_JOINT_NAMES, ROTOR_NAMES

__all__ = [
    "PlantError",
    "PlantOptions",
    "Plant",
    "STATE_INDEX",
    "INPUT_INDEX",
    "NX",
    "NU",
    "INPUT_DEFAULTS",
    "Q_INDEX",
    "PlantLayout",
    "PAPER_LAYOUT",
    "layout",
    "HOVER_HEIGHT",
    "hover_pose",
    "paper_generalized_force",
]



def layout(sizes) -> tuple[dict, int]:
    """``({name: slice}, total)`` of consecutive blocks ``[(name, size), ...]`` of a flat vector."""
    index, k = {}, 0
    for name, n in sizes:
        index[name] = slice(k, k + n)
        k += n
    return index, k


HOVER_HEIGHT = 1.0   # m: the hover start -- level, arm at zero, at this height -- where every run begins unless told


@dataclass(frozen=True)
class PlantLayout:
    """Where everything sits in the plant's state and input vectors, sized from a robot's counts.

    Attributes
    ----------
    nq : int
        Coordinates of the Euler root: 6 + joints (``v = dq/dt`` has as many).
    n_rotors, n_joints : int
    state : dict of slice
        ``q``, ``v``, ``thrust`` in the state ``x`` (``nx`` entries).
    input : dict of slice
        ``thrust_cmd`` (rotors), ``arm_torque`` (joints), ``tau_D`` (nq), ``wind`` (3), ``payload_mass``,
        ``mass_scale``, ``inertia_scale`` in the input ``u`` (``nu`` entries).
    q : dict
        Blocks of q (and v): ``position`` (x, y, z), ``attitude`` (psi, theta, phi), ``tilt`` (theta, phi),
        ``joints``; and the indices ``psi``, ``theta``, ``phi``.
    """

    nq: int
    n_rotors: int
    n_joints: int
    state: dict = field(repr=False)
    nx: int = field(repr=False)
    input: dict = field(repr=False)
    nu: int = field(repr=False)
    q: dict = field(repr=False)

    @staticmethod
    def sized(n_rotors: int, n_joints: int) -> "PlantLayout":
        nq = 6 + n_joints
        state, nx = layout([("q", nq), ("v", nq), ("thrust", n_rotors)])
        inp, nu = layout([("thrust_cmd", n_rotors), ("arm_torque", n_joints), ("tau_D", nq), ("wind", 3),
                          ("payload_mass", 1), ("mass_scale", 1), ("inertia_scale", 1)])
        q = {"position": slice(0, 3), "attitude": slice(3, 6), "joints": slice(6, nq), "tilt": slice(4, 6),
             "psi": 3, "theta": 4, "phi": 5}
        return PlantLayout(nq=nq, n_rotors=n_rotors, n_joints=n_joints, state=state, nx=nx, input=inp, nu=nu, q=q)

    @staticmethod
    def of(robot: Robot) -> "PlantLayout":
        """The layout of ``robot``'s plant (Euler root)."""
        return PlantLayout.sized(robot.rotors.count, robot.joints.count)

    def hover_pose(self) -> np.ndarray:
        """q (nq) of the hover start: level, arm at zero, at :data:`HOVER_HEIGHT` above the origin."""
        q = np.zeros(self.nq)
        q[self.q["position"].start + 2] = HOVER_HEIGHT
        return q


# the paper's robot's layout (nq = nv = 8, six rotors, two joints), from its names in uar_pin.robot; code that is
# handed a robot or a plant uses that one's layout (plant.layout), never these
PAPER_LAYOUT = PlantLayout.sized(len(ROTOR_NAMES), len(ARM_JOINT_NAMES))
STATE_INDEX, NX, INPUT_INDEX, NU, Q_INDEX = (PAPER_LAYOUT.state, PAPER_LAYOUT.nx, PAPER_LAYOUT.input, PAPER_LAYOUT.nu,
                                             PAPER_LAYOUT.q)


def hover_pose(layout: PlantLayout | None = None) -> np.ndarray:
    """q of the hover start (:meth:`PlantLayout.hover_pose`; the paper's robot by default)."""
    return (layout or PAPER_LAYOUT).hover_pose()


INPUT_DEFAULTS = {"mass_scale": 1.0, "inertia_scale": 1.0}  # every other input defaults to 0
INTEGRATORS = ("rk4", "semi_implicit_euler")


class PlantError(UarError):
    """Invalid plant options or a robot the plant cannot simulate."""


@dataclass(frozen=True)
class PlantOptions:
    """Numerical options of the plant (physical constants live in the parameter file).

    Attributes
    ----------
    dt : float
        Plant step, s.
    integrator : {"rk4", "semi_implicit_euler"}
        Fixed-step scheme; inputs are held over the step.
    motor_lag : bool
        First-order lag of ``rotors.motor_time_constant`` between thrust
        command and thrust; off: the thrust is the (clipped) command.
    joint_limits : bool
        The spring-damper beyond the arm's limits.
    gravity : bool
        Gravity on (off for the conservation tests).
    max_position : float
        m; a rollout is diverged when |x|, |y| or |z| exceeds it.
    max_speed : float
        m/s, on each of dx, dy, dz.
    max_rate : float
        rad/s, on each Euler-angle and joint rate.
    max_pitch_deg : float
        deg, on |pitch| (theta): ZYX Euler angles are singular at 90 deg.
        Roll and yaw are free (a flip is a mission failure, not a numerical one).
    """

    dt: float = 0.001
    integrator: str = "rk4"
    motor_lag: bool = True
    joint_limits: bool = True
    gravity: bool = True
    max_position: float = 1e3
    max_speed: float = 100.0
    max_rate: float = 100.0
    max_pitch_deg: float = 85.0

    def __post_init__(self):
        if self.integrator not in INTEGRATORS:
            raise PlantError(f"integrator={self.integrator!r}: expected one of {INTEGRATORS}")
        for name in ("dt", "max_position", "max_speed", "max_rate", "max_pitch_deg"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise PlantError(f"{name}={value!r}: expected a finite number > 0")
        if self.max_pitch_deg >= 90.0:
            raise PlantError(f"max_pitch_deg={self.max_pitch_deg!r}: expected < 90 (ZYX is singular at 90 deg)")


def paper_generalized_force(q, wrench, arm_torque):
    """Eqs. 21-22: generalized force from ``[F, tau_phi, tau_theta, tau_psi]`` (body) and arm torques.

    ``tau = [N F; T^T R_B tau_B; tau_arm]`` with the small-angle thrust
    direction ``N = [theta cos psi + phi sin psi, theta sin psi - phi cos psi, 1]``
    (Eq. 22). Accepts CasADi or NumPy values; returns a CasADi column (8).
    """
    psi, theta, phi = q[Q_INDEX["psi"]], q[Q_INDEX["theta"]], q[Q_INDEX["phi"]]
    N = ca.vertcat(theta * ca.cos(psi) + phi * ca.sin(psi), theta * ca.sin(psi) - phi * ca.cos(psi), 1)
    tau_B = ca.vertcat(wrench[1], wrench[2], wrench[3])
    T = euler_rate_matrix(psi, theta, phi)
    R = rotation_zyx(psi, theta, phi)
    arm = ca.DM(np.asarray(arm_torque, dtype=float)) if isinstance(arm_torque, (list, tuple, np.ndarray)) \
        else arm_torque
    return ca.vertcat(N * wrench[0], ca.mtimes([T.T, R, tau_B]), arm)


@dataclass(frozen=True)
class Plant:
    """The plant of one robot, as CasADi functions.

    Build with ``Plant.build(robot, options)``.

    Attributes
    ----------
    robot : Robot
    options : PlantOptions
    ode : casadi.Function
        ``ode(x, u) -> dx/dt``.
    step : casadi.Function
        ``step(x, u) -> x_next`` over ``options.dt``.
    generalized_force : casadi.Function
        ``generalized_force(x, u) -> tau`` (8): everything but the rigid-body terms.
    in_bounds : casadi.Function
        ``in_bounds(x) -> 1`` when ``x`` is finite and inside the options' bounds, else 0
        (NaN-safe: every comparison with NaN is false).
    """

    robot: Robot
    options: PlantOptions
    ode: ca.Function = field(repr=False)
    step: ca.Function = field(repr=False)
    generalized_force: ca.Function = field(repr=False)
    in_bounds: ca.Function = field(repr=False)
    layout: PlantLayout = field(repr=False, default=PAPER_LAYOUT)

    @staticmethod
    def build(robot: Robot, options: PlantOptions | None = None) -> "Plant":
        options = options or PlantOptions()
        if robot.root != "euler":
            raise PlantError(f"root={robot.root!r}: the plant integrates the Euler root "
                             "(load_robot(root='euler'))")
        L = PlantLayout.of(robot)
        STATE_INDEX, INPUT_INDEX, Q_INDEX, NX, NU, _NQ = L.state, L.input, L.q, L.nx, L.nu, L.nq  # noqa: N806
        model = robot.model.copy()
        if not options.gravity:
            model.gravity = type(model.gravity)(np.zeros(3), np.zeros(3))
        x = ca.SX.sym("x", NX)
        u = ca.SX.sym("u", NU)
        q, v, f = x[STATE_INDEX["q"]], x[STATE_INDEX["v"]], x[STATE_INDEX["thrust"]]
        mp = u[INPUT_INDEX["payload_mass"]][0]
        # the payload mass is an input: remove what the robot's model holds, add the symbolic one
        joint, inertia = payload_inertia(model, robot.payload_frame, 1.0)
        cmodel = twin.Model(model, [(joint, inertia.lever, mp - robot.payload_mass)],
                            mass_scale=u[INPUT_INDEX["mass_scale"]][0], inertia_scale=u[INPUT_INDEX["inertia_scale"]][0])
        data = cmodel.createData()

        r = robot.rotors
        f_lo, f_hi = r.limits()
        f_cmd = clip(u[INPUT_INDEX["thrust_cmd"]], ca.DM(f_lo), ca.DM(f_hi)) if np.ndim(f_lo) else \
            clip(u[INPUT_INDEX["thrust_cmd"]], f_lo, f_hi)
        tau_m = r.lag()
        lag = options.motor_lag and bool(np.all(r.motor_time_constant > 0.0))
        thrust = f if lag else f_cmd
        W = ca.DM(r.wrench)
        body = robot.body_frame_id
        # Nothing in the dynamics depends on where the robot is (uniform gravity, forces at the hub):
        # evaluate them at x = y = z = 0, so the generated code carries no position terms at all.
        q_dyn = ca.vertcat(0, 0, 0, q[Q_INDEX["attitude"].start:])
        J_B = twin.computeFrameJacobian(cmodel, data, q_dyn, body, twin.ReferenceFrame.LOCAL)
        J_W = twin.computeFrameJacobian(cmodel, data, q_dyn, body, twin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        tau = ca.mtimes(J_B.T, ca.mtimes(W, thrust))                       # rotors, exact
        tau += ca.mtimes(J_W[0:3, :].T, u[INPUT_INDEX["wind"]])            # wind on the hub CoM
        tau += u[INPUT_INDEX["tau_D"]]                                     # Eq. 10's tau_D
        n_base = Q_INDEX["joints"].start
        tau += ca.vertcat(*([0] * n_base), u[INPUT_INDEX["arm_torque"]])
        if options.joint_limits:
            j = robot.joints
            limits = []
            for k in range(j.count):
                qk, vk = q[n_base + k], v[n_base + k]
                above = -j.limit_stiffness * (qk - j.upper[k]) - j.limit_damping * vk
                below = -j.limit_stiffness * (qk - j.lower[k]) - j.limit_damping * vk
                limits.append(ca.if_else(qk > j.upper[k], above, ca.if_else(qk < j.lower[k], below, 0.0)))
            tau += ca.vertcat(*([0] * n_base), *limits)
        ddq = twin.aba(cmodel, data, q_dyn, v, tau)
        df = ((f_cmd - f) / (ca.DM(tau_m) if np.ndim(tau_m) else tau_m)) if lag else ca.SX.zeros(r.count, 1)
        xdot = ca.vertcat(v, ddq, df)
        ode = ca.Function("plant_ode", [x, u], [xdot], ["x", "u"], ["xdot"])
        gforce = ca.Function("generalized_force", [x, u], [tau], ["x", "u"], ["tau"])

        h = options.dt
        if options.integrator == "rk4":
            k1 = ode(x, u)
            k2 = ode(x + h / 2 * k1, u)
            k3 = ode(x + h / 2 * k2, u)
            k4 = ode(x + h * k3, u)
            x_next = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        else:  # semi-implicit Euler: velocities first, positions with the new velocities
            a = ode(x, u)
            v_next = v + h * a[STATE_INDEX["v"]]
            x_next = ca.vertcat(q + h * v_next, v_next, f + h * a[STATE_INDEX["thrust"]])
        if not lag:
            x_next[STATE_INDEX["thrust"]] = f_cmd
        step = ca.Function("plant_step", [x, u], [x_next], ["x", "u"], ["x_next"])

        tilt = math.radians(options.max_pitch_deg)
        pos, att, th = Q_INDEX["position"], Q_INDEX["attitude"], Q_INDEX["theta"]
        checks = ([ca.fabs(q[k]) < options.max_position for k in range(pos.start, pos.stop)]
                  + [ca.fabs(q[th]) < tilt]
                  + [ca.fabs(q[k]) < 1e3 for k in range(att.start, _NQ) if k != th]
                  + [ca.fabs(v[k]) < options.max_speed for k in range(pos.start, pos.stop)]
                  + [ca.fabs(v[k]) < options.max_rate for k in range(att.start, _NQ)]
                  + [ca.fabs(f[k]) < 1e6 for k in range(r.count)])
        ok = checks[0]
        for c in checks[1:]:
            ok = ca.logic_and(ok, c)
        in_bounds = ca.Function("in_bounds", [x], [ca.if_else(ok, 1.0, 0.0)], ["x"], ["ok"])
        return Plant(robot=robot, options=options, ode=ode, step=step, generalized_force=gforce,
                     in_bounds=in_bounds, layout=L)

    def hover_state(self, z: float = HOVER_HEIGHT, payload_mass: float = 0.0, mass_scale: float = 1.0) -> np.ndarray:
        """State (NX) at rest at height ``z`` (m; the hover start by default), level, arm at zero, rotors at the
        hover thrust with this payload."""
        L = self.layout
        x = np.zeros(L.nx)
        x[L.state["q"]] = L.hover_pose()
        x[L.state["q"]][L.q["position"].start + 2] = z
        x[L.state["thrust"]] = self.hover_thrust(payload_mass, mass_scale)
        return x

    def hover_thrust(self, payload_mass: float = 0.0, mass_scale: float = 1.0) -> np.ndarray:
        """Per-rotor thrust (n_rotors, N) that holds the level robot with the arm at zero
        (:meth:`uar_pin.robot.model.Robot.hover_thrust`; zero with gravity off)."""
        return self.robot.hover_thrust(payload_mass, mass_scale, gravity=self.options.gravity)
