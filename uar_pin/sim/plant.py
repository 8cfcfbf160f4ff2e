"""The plant: rigid-body dynamics + rotor actuation + payload + disturbances, one CasADi definition.

Everything is sized from the robot (:class:`PlantLayout`, ``plant.layout``;
the paper's robot: nq = 8, six rotors, two joints, nx = nu = 22). State ``x``
(``layout.state``): ``q`` (nq), ``v`` (nv), and the rotor thrusts ``f`` (N)
that the first-order motor lag integrates. Two roots (``robot.root``):

* ``"euler"`` (the paper's, Eq. 1): ``q = [x, y, z, psi, theta, phi, joints]``
  (nq = 6 + joints, ZYX, ``R_B = Rz(psi) Ry(theta) Rx(phi)``) and ``v = dq/dt``
  (nv = nq);
* ``"freeflyer"``: ``q = [x, y, z, qx, qy, qz, qw, joints]`` (nq = 7 + joints,
  quaternion w last) and ``v = [v_B, omega_B, joint rates]`` (nv = 6 + joints;
  the hub's linear and angular velocity in **body** axes, Pinocchio's
  convention). No attitude is singular; :attr:`Plant.euler` gives the
  Euler-root view of a state (:func:`uar_pin.dynamics.integrate.euler_view`)
  for the controller, the metrics and the figures.

Input ``u`` per step (``layout.input``), held over the step:

* ``thrust_cmd`` (rotors, N): rotor thrust commands, clipped to each rotor's
  ``[thrust_min, thrust_max]`` (the rotors cannot do more);
* ``arm_torque`` (joints, N m): joint torques;
* ``tau_D`` (nv): the external generalized disturbance of Eq. 10, in the
  units of each velocity coordinate (Euler root: N on x, y, z, N m on psi,
  theta, phi; free-flyer: the body wrench ``[F_B (N), tau_B (N m)]`` at the
  hub's joint; N m on the joints);
* ``wind`` (3, N): a force on the hub's centre of mass, world axes;
* ``payload_mass`` (kg): the point mass held at ``ee`` (0 before a grasp);
* ``mass_scale``, ``inertia_scale`` (1): the true vehicle against the
  parameters -- every body's mass and rotational inertia multiplied by these
  (1 for the nominal robot), so that robustness studies need no recompile.

Flight conditions (:mod:`uar_pin.scenario.conditions`) add two blocks at the end of ``u``, only when the
plant is built with one of their options (``PlantOptions.conditions``; without them the plant, its layout and
its generated code are what they were):

* ``thrust_scale`` (rotors, 1): each rotor's thrust over its nominal -- a thrust coefficient off its
  datasheet value and the battery's fade -- applied to the thrust the motor makes (``rotor_scale``);
* ``wind_velocity`` (3, m/s): the air's velocity at the hub, world axes (mean wind plus turbulence), against
  which the hub drag acts (``hub_drag``).

Ground effect (``ground_effect``, Cheeseman & Bennett 1955) multiplies each rotor's thrust by
``1 / (1 - (R / 4 z)^2)``, ``R`` the rotor radius (``robot.spec.rotor_radius``) and ``z`` the rotor's height
above the ground plane ``z = ground_z``, clipped below at ``R / 2`` (the formula's pole is at ``R / 4``; at
``R / 2`` the ratio is 4/3). Hub drag (``hub_drag``): ``F = rho C_D A |v_air| v_air / 2`` on the hub's centre
of mass, world axes, with ``v_air = wind_velocity - dp/dt`` and ``C_D A = robot.spec.drag_area``.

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
generated from the CasADi twin. On the Euler root ZYX angles are singular at
pitch +-90 deg, which a rollout treats as divergence (``max_pitch_deg``). On
the free-flyer root both schemes step on the manifold (:func:`manifold_step`):
``q_next = q (+) dq`` with :func:`uar_pin.dynamics.integrate.integrate` (the
twin of ``pinocchio.integrate``, quaternion renormalised), and RK4 is
Munthe-Kaas's RKMK4 -- the stages in the tangent space at ``q_k`` with the two
commutators of the body twists that keep it 4th order when omega turns
(without them it is 2nd order; ``tests/sim/test_freeflyer.py`` measures both).
The free-flyer guard has no pitch limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..core.errors import UarError
from ..dynamics import twin
from ..core.ops import clip
from ..dynamics import spatial
from ..dynamics.integrate import euler_view, freeflyer_state, integrate
from ..dynamics.kinematics import euler_rate_matrix, rotation_zyx
from ..robot.model import EULER_COORDINATES, HUB_CHANNELS, ROOTS, Robot, payload_inertia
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
    "channel_hover_pose",
    "paper_generalized_force",
    "manifold_step",
    "CONDITION_INPUT_DEFAULTS",
    "ground_effect_ratio",
    "world_rotation",
]



def layout(sizes) -> tuple[dict, int]:
    """``({name: slice}, total)`` of consecutive blocks ``[(name, size), ...]`` of a flat vector."""
    index, k = {}, 0
    for name, n in sizes:
        index[name] = slice(k, k + n)
        k += n
    return index, k


class PlantError(UarError):
    """Invalid plant options or a robot the plant cannot simulate."""


HOVER_HEIGHT = 1.0   # m: the hover start -- level, arm at zero, at this height -- where every run begins unless told


@dataclass(frozen=True)
class PlantLayout:
    """Where everything sits in the plant's state and input vectors, sized from a robot's counts and root.

    Attributes
    ----------
    nq : int
        Coordinates: 6 + joints on the Euler root, 7 + joints on the free-flyer (quaternion).
    n_rotors, n_joints : int
    state : dict of slice
        ``q`` (nq), ``v`` (nv), ``thrust`` (rotors) in the state ``x`` (``nx`` entries).
    input : dict of slice
        ``thrust_cmd`` (rotors), ``arm_torque`` (joints), ``tau_D`` (nv), ``wind`` (3), ``payload_mass``,
        ``mass_scale``, ``inertia_scale`` in the input ``u`` (``nu`` entries).
    q : dict
        Blocks of q. Euler root: ``position`` (x, y, z), ``attitude`` (psi, theta, phi), ``tilt`` (theta, phi),
        ``joints``, and the indices ``psi``, ``theta``, ``phi``. Free-flyer: ``position``, ``quaternion``
        (qx, qy, qz, qw), ``joints``.
    root : {"euler", "freeflyer"}
    nv : int
        Velocity coordinates, 6 + joints on both roots (= nq on the Euler root).
    v : dict
        Blocks of v: ``linear`` (3: dx/dt world on the Euler root, v_B body on the free-flyer), ``angular``
        (3: Euler rates, or omega_B body), ``joints``; on the Euler root also every key of ``q`` (v = dq/dt).
    ndx : int
        Entries of the tangent ``dx`` the ODE returns: ``2 nv + rotors`` (= nx on the Euler root).
    """

    nq: int
    n_rotors: int
    n_joints: int
    state: dict = field(repr=False)
    nx: int = field(repr=False)
    input: dict = field(repr=False)
    nu: int = field(repr=False)
    q: dict = field(repr=False)
    root: str = "euler"
    nv: int = field(repr=False, default=0)
    v: dict = field(repr=False, default_factory=dict)
    ndx: int = field(repr=False, default=0)

    @staticmethod
    def sized(n_rotors: int, n_joints: int, root: str = "euler", conditions: bool = False) -> "PlantLayout":
        """The layout of a robot with ``n_rotors`` rotors and ``n_joints`` arm joints on ``root``; with
        ``conditions``, the inputs end with the flight conditions' ``thrust_scale`` and ``wind_velocity``."""
        if root not in ROOTS:
            raise PlantError(f"root={root!r}: expected one of {ROOTS}")
        nv = 6 + n_joints
        nq = nv if root == "euler" else nv + 1
        state, nx = layout([("q", nq), ("v", nv), ("thrust", n_rotors)])
        extra = [("thrust_scale", n_rotors), ("wind_velocity", 3)] if conditions else []
        inp, nu = layout([("thrust_cmd", n_rotors), ("arm_torque", n_joints), ("tau_D", nv), ("wind", 3),
                          ("payload_mass", 1), ("mass_scale", 1), ("inertia_scale", 1), *extra])
        if root == "euler":
            q = {"position": slice(0, 3), "attitude": slice(3, 6), "joints": slice(6, nq), "tilt": slice(4, 6),
                 "psi": 3, "theta": 4, "phi": 5}
            v = {"linear": slice(0, 3), "angular": slice(3, 6), **q}
        else:
            q = {"position": slice(0, 3), "quaternion": slice(3, 7), "joints": slice(7, nq)}
            v = {"linear": slice(0, 3), "angular": slice(3, 6), "joints": slice(6, nv)}
        return PlantLayout(nq=nq, n_rotors=n_rotors, n_joints=n_joints, state=state, nx=nx, input=inp, nu=nu, q=q,
                           root=root, nv=nv, v=v, ndx=2 * nv + n_rotors)

    @staticmethod
    def of(robot: Robot) -> "PlantLayout":
        """The layout of ``robot``'s plant (on ``robot.root``)."""
        return PlantLayout.sized(robot.rotors.count, robot.joints.count, robot.root)

    @property
    def euler(self) -> "PlantLayout":
        """The Euler-root layout of the same robot: where the Euler view (:attr:`Plant.euler`) puts things."""
        return self if self.root == "euler" else PlantLayout.sized(self.n_rotors, self.n_joints)

    def hover_pose(self) -> np.ndarray:
        """q (nq) of the hover start: level, arm at zero, at :data:`HOVER_HEIGHT` above the origin."""
        q = np.zeros(self.nq)
        q[self.q["position"].start + 2] = HOVER_HEIGHT
        if self.root == "freeflyer":
            q[self.q["quaternion"].stop - 1] = 1.0   # qw: level
        return q


# the paper's robot's layout (nq = nv = 8, six rotors, two joints), from its names in uar_pin.robot; code that is
# handed a robot or a plant uses that one's layout (plant.layout), never these
PAPER_LAYOUT = PlantLayout.sized(len(ROTOR_NAMES), len(ARM_JOINT_NAMES))
STATE_INDEX, NX, INPUT_INDEX, NU, Q_INDEX = (PAPER_LAYOUT.state, PAPER_LAYOUT.nx, PAPER_LAYOUT.input, PAPER_LAYOUT.nu,
                                             PAPER_LAYOUT.q)


def hover_pose(layout: PlantLayout | None = None) -> np.ndarray:
    """q of the hover start (:meth:`PlantLayout.hover_pose`; the paper's robot by default)."""
    return (layout or PAPER_LAYOUT).hover_pose()


def channel_hover_pose(channels) -> np.ndarray:
    """The hover start in the coordinates of the controller's ``channels`` (x, y, z, yaw, pitch, roll, then the
    joints): the Euler root's q, whichever root the plant flies."""
    return PlantLayout.sized(0, len(channels) - len(HUB_CHANNELS)).hover_pose()


INPUT_DEFAULTS = {"mass_scale": 1.0, "inertia_scale": 1.0}  # every other input defaults to 0
CONDITION_INPUT_DEFAULTS = {"thrust_scale": 1.0}              # of the conditions' blocks (wind_velocity: 0)
INTEGRATORS = ("rk4", "semi_implicit_euler")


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
        rad/s, on each Euler-angle rate (free-flyer: each component of omega_B) and joint rate.
    max_pitch_deg : float
        deg, on |pitch| (theta) on the Euler root: ZYX Euler angles are singular at 90 deg.
        Roll and yaw are free (a flip is a mission failure, not a numerical one). The
        free-flyer root has no such limit.
    rotor_scale : bool
        The ``thrust_scale`` input multiplies each rotor's thrust (flight conditions; off by default).
    ground_effect : bool
        Cheeseman-Bennett ground effect near the plane ``z = ground_z`` (off by default).
    hub_drag : bool
        Quadratic drag of the hub against ``wind_velocity`` (off by default).
    air_density : float
        kg/m^3, for the hub drag (1.225: ISA sea level).
    ground_z : float
        m, height of the ground plane in world z, for the ground effect.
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
    rotor_scale: bool = False
    ground_effect: bool = False
    hub_drag: bool = False
    air_density: float = 1.225
    ground_z: float = 0.0

    @property
    def conditions(self) -> bool:
        """Whether any flight-condition term is on (the layout then has the conditions' input blocks)."""
        return self.rotor_scale or self.ground_effect or self.hub_drag

    def __post_init__(self):
        if self.integrator not in INTEGRATORS:
            raise PlantError(f"integrator={self.integrator!r}: expected one of {INTEGRATORS}")
        for name in ("dt", "max_position", "max_speed", "max_rate", "max_pitch_deg", "air_density"):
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


def world_rotation(layout: PlantLayout, q):
    """``R_B`` (3 x 3, body to world) at the coordinates ``q`` of either root, as a CasADi expression."""
    if layout.root == "freeflyer":
        return spatial.quaternion_to_matrix(*[q[k] for k in range(layout.q["quaternion"].start,
                                                                 layout.q["quaternion"].stop)])
    return rotation_zyx(q[layout.q["psi"]], q[layout.q["theta"]], q[layout.q["phi"]])


def ground_effect_ratio(height, radius: float):
    """Cheeseman-Bennett thrust ratio ``T / T_inf = 1 / (1 - (R / 4 z)^2)`` at rotor heights ``height`` (m)
    above the ground, rotor radius ``radius`` (m); the height clipped below at ``R / 2`` (ratio <= 4/3).
    CasADi or NumPy values."""
    if isinstance(height, (ca.SX, ca.MX, ca.DM)):
        z = ca.fmax(height, 0.5 * radius)
    else:
        z = np.maximum(np.asarray(height, dtype=float), 0.5 * radius)
    return 1.0 / (1.0 - (radius / (4.0 * z)) ** 2)


def condition_thrust(robot: Robot, options: PlantOptions, layout: PlantLayout, q, u, thrust):
    """Rotor thrusts (rotors, N) after the flight conditions: times ``thrust_scale`` (``rotor_scale``) and the
    ground-effect ratio at each rotor's height (``ground_effect``); ``thrust`` itself when both are off."""
    made = thrust
    if options.rotor_scale:
        made = made * u[layout.input["thrust_scale"]]
    if options.ground_effect:
        R = world_rotation(layout, q)
        p = ca.DM(robot.rotors.geometry.positions)                                   # body axes, m
        heights = q[layout.q["position"].start + 2] + ca.mtimes(p, R[2, :].T) - options.ground_z
        made = made * ground_effect_ratio(heights, robot.spec.rotor_radius)
    return made


def hub_drag(robot: Robot, options: PlantOptions, layout: PlantLayout, q, v, u):
    """Drag on the hub (3, N, world axes): ``rho C_D A |v_air| v_air / 2``, ``v_air = wind_velocity - dp/dt``."""
    linear = v[layout.v["linear"]]
    v_world = linear if layout.root == "euler" else ca.mtimes(world_rotation(layout, q), linear)
    v_air = u[layout.input["wind_velocity"]] - v_world
    return 0.5 * options.air_density * robot.spec.drag_area * ca.sqrt(ca.sumsqr(v_air)) * v_air


def manifold_step(ode: ca.Function, x, u, h: float, layout: PlantLayout, model, integrator: str = "rk4",
                  commutators: bool = True):
    """One step of a free-flyer plant on its manifold: ``x_next`` (nx) as a CasADi expression.

    Parameters
    ----------
    ode : casadi.Function
        ``ode(x, u) -> dx``: the tangent ``[v (nv), dv/dt (nv), df/dt (rotors)]`` at ``x`` (:attr:`Plant.ode`).
    x, u : casadi (nx,), (nu,)
        State ``[q (nq), v (nv), f]`` and the input held over the step.
    h : float
        Step, s.
    layout : PlantLayout
        A free-flyer layout.
    model : pinocchio.Model
        The free-flyer model (its joints tell :func:`uar_pin.dynamics.integrate.integrate` how to step q).
    integrator : {"rk4", "semi_implicit_euler"}
    commutators : bool
        RK4 only: RKMK4's two commutators (default). Off, every stage is taken in the tangent space at q_k
        as plain RK4 would be -- only 2nd order when omega_B turns; kept for the test that measures it.

    Returns
    -------
    casadi (nx, 1)
        ``q (+) dq`` (quaternion renormalised), ``v + dv``, ``f + df``.

    Notes
    -----
    ``q(t) = q_k (+) Theta(t)`` with ``dTheta/dt = dexp^-1_{-Theta}(v) = v + [Theta, v] / 2 + ...`` (body
    twists, ``[a, b] = a x b``, Pinocchio's ``Motion.cross``); RKMK4 (Munthe-Kaas 1999) with the cheap
    commutators, in this (body) convention::

        k1 = h F(x_k)
        k2 = h F(x_k (+) k1 / 2)
        k3 = h F(x_k (+) (k2 / 2 + [k1, k2] / 8))
        k4 = h F(x_k (+) k3)
        x_k+1 = x_k (+) ((k1 + 2 k2 + 2 k3 + k4) / 6 + [k1, k4] / 12)

    where the bracket acts on the hub's twist (the first six entries of dq) and is zero on the joints and
    on the vector part (v, f): there it is classical RK4. Semi-implicit Euler: ``v+ = v + h dv/dt``,
    ``q+ = q (+) h v+``.
    """
    if layout.root != "freeflyer":
        raise PlantError(f"layout.root = {layout.root!r}: expected 'freeflyer' (the Euler root steps in R^n)")
    nv = layout.nv
    q, v, f = x[layout.state["q"]], x[layout.state["v"]], x[layout.state["thrust"]]

    def at(d):   # the state reached from x along the tangent d = [dq (nv), dv (nv), df]
        return ca.vertcat(integrate(model, q, d[0:nv]), v + d[nv:2 * nv], f + d[2 * nv:])

    if integrator == "semi_implicit_euler":
        a = ode(x, u)
        v_next = v + h * a[nv:2 * nv]
        return ca.vertcat(integrate(model, q, h * v_next), v_next, f + h * a[2 * nv:])
    if integrator != "rk4":
        raise PlantError(f"integrator={integrator!r}: expected one of {INTEGRATORS}")

    def bracket(a, b):   # [a, b] on the hub's twist, zero elsewhere
        return ca.vertcat(spatial.motion_cross(a[0:6], b[0:6]), 0 * a[6:])

    k1 = h * ode(x, u)
    k2 = h * ode(at(k1 / 2), u)
    k3 = h * ode(at(k2 / 2 + bracket(k1, k2) / 8 if commutators else k2 / 2), u)
    k4 = h * ode(at(k3), u)
    d = (k1 + 2 * k2 + 2 * k3 + k4) / 6
    return at(d + bracket(k1, k4) / 12 if commutators else d)


@dataclass(frozen=True)
class Plant:
    """The plant of one robot, as CasADi functions.

    Build with ``Plant.build(robot, options)``.

    Attributes
    ----------
    robot : Robot
        On either root (``robot.root``).
    options : PlantOptions
    ode : casadi.Function
        ``ode(x, u) -> dx`` (``layout.ndx``): ``[v, dv/dt, df/dt]``. On the Euler root this is dx/dt; on the
        free-flyer it is the tangent (q's rate is the body twist v, nv entries, not dq/dt).
    step : casadi.Function
        ``step(x, u) -> x_next`` over ``options.dt``.
    generalized_force : casadi.Function
        ``generalized_force(x, u) -> tau`` (nv): everything but the rigid-body terms.
    in_bounds : casadi.Function
        ``in_bounds(x) -> 1`` when ``x`` is finite and inside the options' bounds, else 0
        (NaN-safe: every comparison with NaN is false).
    layout : PlantLayout
    euler : casadi.Function
        ``euler(x) -> (q_euler, v_euler)``: the Euler-root coordinates of a state (``layout.euler``'s nq and
        nv entries; :func:`uar_pin.dynamics.integrate.euler_view`; the identity on the Euler root).
    from_euler : casadi.Function
        ``from_euler(q_euler, v_euler) -> (q, v)``: its inverse (:func:`uar_pin.dynamics.integrate.freeflyer_state`).
    outlined_step : casadi.Function
        :attr:`step` with the ode a call node (``never_inline``) at each stage rather than inlined: the same
        operations on the same values, the step the compiled rollouts run (:class:`uar_pin.sim.rollout.Simulator`,
        :class:`uar_pin.sim.closedloop.ClosedLoop`, their lanes: bitwise :attr:`step`'s rollouts, tested).
    """

    robot: Robot
    options: PlantOptions
    ode: ca.Function = field(repr=False)
    step: ca.Function = field(repr=False)
    generalized_force: ca.Function = field(repr=False)
    in_bounds: ca.Function = field(repr=False)
    layout: PlantLayout = field(repr=False, default=PAPER_LAYOUT)
    euler: ca.Function | None = field(repr=False, default=None)
    from_euler: ca.Function | None = field(repr=False, default=None)
    outlined_step: ca.Function | None = field(repr=False, default=None)

    @staticmethod
    def build(robot: Robot, options: PlantOptions | None = None) -> "Plant":
        options = options or PlantOptions()
        if robot.root not in ROOTS:
            raise PlantError(f"root={robot.root!r}: expected one of {ROOTS}")
        L = PlantLayout.sized(robot.rotors.count, robot.joints.count, robot.root, options.conditions)
        STATE_INDEX, INPUT_INDEX, Q_INDEX, NX, NU, _NQ = L.state, L.input, L.q, L.nx, L.nu, L.nq  # noqa: N806
        free = L.root == "freeflyer"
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
        q_dyn = ca.vertcat(0, 0, 0, q[Q_INDEX["position"].stop:])
        J_B = twin.computeFrameJacobian(cmodel, data, q_dyn, body, twin.ReferenceFrame.LOCAL)
        J_W = twin.computeFrameJacobian(cmodel, data, q_dyn, body, twin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        made = condition_thrust(robot, options, L, q, u, thrust)         # thrust as the conditions make it
        wrench = ca.mtimes(W, made)                                        # rotors, exact (body frame)
        force = u[INPUT_INDEX["wind"]]                                     # wind on the hub CoM (world axes)
        if options.hub_drag:                                               # drag against the air, hub CoM
            force = force + hub_drag(robot, options, L, q, v, u)
        tau = u[INPUT_INDEX["tau_D"]]                                      # Eq. 10's tau_D (nv coordinates)
        nq_base, n_base = Q_INDEX["joints"].start, L.v["joints"].start     # the first joint in q and in v
        tau += ca.vertcat(*([0] * n_base), u[INPUT_INDEX["arm_torque"]])
        if options.joint_limits:
            j = robot.joints
            limits = []
            for k in range(j.count):
                qk, vk = q[nq_base + k], v[n_base + k]
                above = -j.limit_stiffness * (qk - j.upper[k]) - j.limit_damping * vk
                below = -j.limit_stiffness * (qk - j.lower[k]) - j.limit_damping * vk
                limits.append(ca.if_else(qk > j.upper[k], above, ca.if_else(qk < j.lower[k], below, 0.0)))
            tau += ca.vertcat(*([0] * n_base), *limits)
        # the rotors' wrench and the hub's forces enter the ABA as a wrench on the hub (its joint's frame), once;
        # generalized_force maps them through the body frame's Jacobians as Eq. 10 states them
        twin.forwardKinematics(cmodel, data, q_dyn)
        _, hub, R_f, p_f = cmodel.frames[body]
        R_world = ca.mtimes(data.oMi[hub][0], R_f)                       # body frame to world
        on_hub = wrench + ca.vertcat(ca.mtimes(R_world.T, force), ca.SX.zeros(3, 1))
        ddq = twin.aba(cmodel, data, q_dyn, v, tau, fext={hub: spatial.act_force((R_f, p_f), on_hub)})
        tau = tau + ca.mtimes(J_B.T, wrench) + ca.mtimes(J_W[0:3, :].T, force)
        df = ((f_cmd - f) / (ca.DM(tau_m) if np.ndim(tau_m) else tau_m)) if lag else ca.SX.zeros(r.count, 1)
        xdot = ca.vertcat(v, ddq, df)
        # cse: the kinematics the wrench on the hub and the ABA both build (the joint placements) computed once
        ode = ca.Function("plant_ode", [x, u], [xdot], ["x", "u"], ["xdot"], {"cse": True})
        gforce = ca.Function("generalized_force", [x, u], [tau], ["x", "u"], ["tau"])

        h = options.dt

        def integrated(stage: ca.Function):          # x_next of one step, the stages evaluated by ``stage``
            if free:
                x_next = manifold_step(stage, x, u, h, L, robot.model, options.integrator)
            elif options.integrator == "rk4":
                k1 = stage(x, u)
                k2 = stage(x + h / 2 * k1, u)
                k3 = stage(x + h / 2 * k2, u)
                k4 = stage(x + h * k3, u)
                x_next = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            else:  # semi-implicit Euler: velocities first, positions with the new velocities
                a = stage(x, u)
                v_next = v + h * a[STATE_INDEX["v"]]
                x_next = ca.vertcat(q + h * v_next, v_next, f + h * a[STATE_INDEX["thrust"]])
            if not lag:
                x_next[STATE_INDEX["thrust"]] = f_cmd
            return x_next

        step = ca.Function("plant_step", [x, u], [integrated(ode)], ["x", "u"], ["x_next"])
        # the same step with the ode kept as one function called at every stage (a call node, never inlined):
        # what the compiled rollouts run (uar_pin.sim.rollout, uar_pin.sim.lanes) -- one copy of the ode's code
        # called four times rather than four copies: the C compiles ~4x faster and the scalar step runs ~1.1x
        # faster (measured interleaved), the same operations on the same values (bitwise, tested)
        ode_call = ca.Function("plant_ode_call", [x, u], [xdot], ["x", "u"], ["xdot"], {"never_inline": True, "cse": True})
        outlined_step = ca.Function("plant_outlined_step", [x, u], [integrated(ode_call)], ["x", "u"], ["x_next"])

        pos = Q_INDEX["position"]
        if free:
            # no attitude limit (no singularity): finite quaternion and joints, world velocity, body rates
            v_world = ca.mtimes(spatial.quaternion_to_matrix(*[q[k] for k in range(3, 7)]), v[L.v["linear"]])
            checks = ([ca.fabs(q[k]) < options.max_position for k in range(pos.start, pos.stop)]
                      + [ca.fabs(q[k]) < 1e3 for k in range(pos.stop, _NQ)]
                      + [ca.fabs(v_world[k]) < options.max_speed for k in range(3)]
                      + [ca.fabs(v[k]) < options.max_rate for k in range(L.v["angular"].start, L.nv)]
                      + [ca.fabs(f[k]) < 1e6 for k in range(r.count)])
        else:
            tilt = math.radians(options.max_pitch_deg)
            att, th = Q_INDEX["attitude"], Q_INDEX["theta"]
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

        E = L.euler                                                                         # noqa: N806
        q_e, v_e = ca.SX.sym("q_euler", E.nq), ca.SX.sym("v_euler", E.nv)
        if free:
            view, native = euler_view(robot.model, q, v), freeflyer_state(robot.model, q_e, v_e)
        else:
            view, native = (q, v), (q_e, v_e)
        to_euler = ca.Function("plant_euler_view", [x], list(view), ["x"], ["q_euler", "v_euler"])
        from_euler = ca.Function("plant_from_euler", [q_e, v_e], list(native), ["q_euler", "v_euler"], ["q", "v"])
        return Plant(robot=robot, options=options, ode=ode, step=step, generalized_force=gforce,
                     in_bounds=in_bounds, layout=L, euler=to_euler, from_euler=from_euler,
                     outlined_step=outlined_step)

    def hover_state(self, z: float = HOVER_HEIGHT, payload_mass: float = 0.0, mass_scale: float = 1.0) -> np.ndarray:
        """State (nx) at rest at height ``z`` (m; the hover start by default), level, arm at zero, rotors at the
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

    def state(self, q_euler, v_euler=None, thrust=None) -> np.ndarray:
        """The plant state (nx) at an Euler-root pose.

        Parameters
        ----------
        q_euler : (6 + joints,) array
            ``[x, y, z (m), psi, theta, phi, joints (rad)]`` (ZYX).
        v_euler : (6 + joints,) array, optional
            Its rate ``dq_euler/dt`` (m/s, rad/s); zero by default.
        thrust : (rotors,) array, optional
            N; the hover thrust by default.
        """
        E, L = self.layout.euler, self.layout                                      # noqa: N806
        q_euler = np.asarray(q_euler, dtype=float).ravel()
        v_euler = np.zeros(E.nv) if v_euler is None else np.asarray(v_euler, dtype=float).ravel()
        for name, value, n in (("q_euler", q_euler, E.nq), ("v_euler", v_euler, E.nv)):
            if value.shape != (n,):
                raise PlantError(f"{name} has shape {value.shape}: expected ({n},) (the Euler root's coordinates)")
        q, v = self.from_euler(q_euler, v_euler)
        x = np.zeros(L.nx)
        x[L.state["q"]] = np.asarray(q).ravel()
        x[L.state["v"]] = np.asarray(v).ravel()
        x[L.state["thrust"]] = self.hover_thrust() if thrust is None else thrust
        return x

    def euler_states(self, X) -> tuple[np.ndarray, np.ndarray]:
        """The Euler view ``(q_euler (n, 6 + joints), v_euler (n, 6 + joints))`` of states ``X`` (n, nx)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if self.layout.root == "euler":
            return X[:, self.layout.state["q"]].copy(), X[:, self.layout.state["v"]].copy()
        qe, ve = self.euler.map(X.shape[0])(X.T)
        return np.asarray(qe).T, np.asarray(ve).T
