"""The closed loop -- cascade + allocation + plant -- as one compiled C rollout.

State (``nx = NX + n_controller + n_sensors + n_unwrapped + 1``): the plant state, the controller state
(:class:`uar_pin.control.cascade.Cascade`), the sensors' (with a :class:`uar_pin.sim.sensing.Sensing`; else
none), on the free-flyer root the last measured yaw and roll (:attr:`ClosedLoop.unwrap_index`; none on the
Euler root) and a counter of attitude updates at which some limit acted (for ``saturation_fraction``).

Inputs per plant step (:data:`W_INDEX`, defaults in :data:`W_DEFAULTS`):

* ``reference`` (one per channel, ``loop.channels``): x, y, z (m), yaw, pitch, roll, the joints (rad) --
  continuous angles on both roots (see the free-flyer root below); with
  ``horizontal = 1`` the pitch and roll entries are *added* to the position
  loop's references, with ``horizontal = 0`` they are the references;
* ``reference_rate``, ``reference_accel`` (one per channel each): their time derivatives,
  for the controllers' feed-forward (zero for steps and holds);
* ``tau_D`` (one per coordinate), ``wind`` (3), ``payload_mass``, ``mass_scale``,
  ``inertia_scale``: as for the plant (:mod:`uar_pin.sim.plant`);
* ``input_noise`` (4 + joints; :data:`NOISE_INDEX`): added to the actuator commands ``[F (N), tau_x,
  tau_y, tau_z (N m, body), the joint torques (N m)]`` after the controller
  (mapped to the rotors through the mixer's inverse) -- an unknown input
  disturbance, as the paper's "noise in the input ports";
* ``measurement_noise`` (one per coordinate): added to the measured q;
* ``horizontal`` (1 or 0): position hold in x and y on or off.

The controller sees only the measured q (plus noise): its observers estimate
the rates. With a :class:`uar_pin.sim.sensing.Sensing` (flight conditions) it sees it late and at the
sensors' rates: a delay line and a sample-and-hold per group of coordinates, in the closed-loop state
between the controller's state and the saturation counter (:attr:`ClosedLoop.sensor_index`); what it read
at each step is :attr:`ClosedLoopResult.measured`.

With a plant built with flight-condition options (:attr:`uar_pin.sim.plant.PlantOptions.conditions`) the
inputs end with ``thrust_scale`` (rotors, 1) and ``wind_velocity`` (3, m/s), passed to the plant; without
them the layout is the one above.

On the free-flyer root (``robot.root == "freeflyer"``) the plant integrates the
quaternion state (:mod:`uar_pin.sim.plant`) and the controller measures its
Euler view (:attr:`uar_pin.sim.plant.Plant.euler`): ``y`` holds the Euler-root
coordinates ``[x, y, z, psi, theta, phi, joints]`` (``len(robot.channels)``
entries), so the cascade is the same on both roots; ``tau_D`` is in the
plant's nv coordinates (the body wrench at the hub on this root). Initial
poses are Euler-root poses.

**Continuous angles.** The view's yaw and roll wrap at +-pi (its pitch stays in
[-pi/2, pi/2]); fed to the controllers as they are, a heading crossing 180 deg
would be a 2 pi step of the measurement -- into PID's and the geometric kind's
derivative filters and LADRC's observer, a violent turn. So the closed loop
keeps the last measured yaw and roll in its state (:attr:`ClosedLoop.unwrap_index`)
and measures ``y = prev + remainder(view - prev, 2 pi)``, written as
:func:`uar_pin.dynamics.integrate.unwrap_near`: the continuous angle, exact while
the vehicle turns less than pi per plant step (the view of the true state,
before noise and the sensors' delay, as an attitude estimator integrating the
gyros reports it). The count starts at the initial pose's angles as given
(``q0`` with a yaw of 190 deg starts at 190 deg, not at -170 deg).

The references are continuous angles too, as on the Euler root (where the
angles are the state and never wrap): a yaw reference of 190 deg is 10 deg past
180 deg -- the heading of -170 deg, reached from 170 deg by a turn of +20 deg --
while -170 deg asked from 170 deg is a turn of -340 deg, and a ramp to
``2 pi`` a full pirouette. The reference's rate and acceleration are then its
derivatives with no jump, and the two roots fly the same trajectory from the same
inputs (``tests/sim/test_unwrap.py``); to ask for "the heading h by the shorter turn"
pass ``unwrap_near(h, current yaw)``.

:attr:`ClosedLoopResult.q` (and ``v``, :attr:`ClosedLoopResult.measured`) are in
those continuous angles: the Euler view with yaw and roll as the controller
measured them (before ``measurement_noise``), so that metrics and figures compare
like with like; the wrapped view is ``loop.plant.euler_states(result.x[:, :NX])``
and ``q_native`` the quaternion state. (Through pitch +-90 deg the ZYX view turns
yaw and roll by pi at once -- the singularity of the angles, not a wrap -- and
no unwrapping removes that; the controllers are Euler-angle ones there too.)
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import casadi as ca
import numpy as np
import pinocchio as pin

from ..control.cascade import Cascade, CascadeOptions
from ..control.gains import CascadeGains
from ..dynamics.integrate import unwrap_near
from ..robot.model import Robot, payload_inertia, reroot_euler
from .plant import CONDITION_INPUT_DEFAULTS, PAPER_LAYOUT, Plant, PlantOptions, layout
from .sensing import Sensing
from .rollout import CompiledRollout, RolloutResult, input_array, make_result

__all__ = ["ClosedLoop", "ClosedLoopResult", "input_layout", "controller_robot", "W_INDEX", "W_DEFAULTS", "NW",
           "NOISE_INDEX"]


def input_layout(n_channels: int, n_joints: int, condition_rotors: int = 0) -> tuple[dict, int, dict]:
    """``(w_index, nw, noise_index)`` of a closed loop with ``n_channels`` channels (one per coordinate of q)
    and ``n_joints`` arm joints: the inputs per plant step, and the blocks of the input noise -- on the
    controller's wrench ``[F, tau_x, tau_y, tau_z]`` and on the joint torques. ``condition_rotors`` > 0: the
    inputs end with the flight conditions' ``thrust_scale`` (that many rotors) and ``wind_velocity`` (3)."""
    noise, n_noise = layout([("wrench", 4), ("arm_torque", n_joints)])
    nc = n_channels
    extra = [("thrust_scale", condition_rotors), ("wind_velocity", 3)] if condition_rotors else []
    w, nw = layout([("reference", nc), ("reference_rate", nc), ("reference_accel", nc), ("tau_D", nc),
                    ("wind", 3), ("payload_mass", 1), ("mass_scale", 1), ("inertia_scale", 1),
                    ("input_noise", n_noise), ("measurement_noise", nc), ("horizontal", 1), *extra])
    return w, nw, noise


def controller_robot(robot: Robot) -> Robot:
    """The robot the controller is built on: ``robot`` itself on the Euler root, else the same robot on it.

    The cascade reads Euler-root coordinates (its channels) and takes the arm's gravity torque from
    ``robot.model`` at the measured Euler pose; on the free-flyer root it is handed the Euler-root model of
    the same URDF (:func:`uar_pin.robot.model.reroot_euler`, the same gravity and payload), every other fact
    unchanged (the nominal model is taken on the Euler root on both).
    """
    if robot.root == "euler":
        return robot
    model = reroot_euler(pin.buildModelFromXML(robot.urdf_text))
    model.gravity = pin.Motion(robot.model.gravity.vector.copy())
    if robot.payload_mass > 0.0:
        joint, inertia = payload_inertia(model, robot.payload_frame, robot.payload_mass)
        model.inertias[joint] = model.inertias[joint] + inertia
    return replace(robot, model=model, root="euler")


# the paper's robot's input layout; code handed a loop uses that loop's (loop.w_index, loop.noise_index)
W_INDEX, NW, NOISE_INDEX = input_layout(PAPER_LAYOUT.nq, PAPER_LAYOUT.n_joints)
W_DEFAULTS = {"mass_scale": 1.0, "inertia_scale": 1.0, "horizontal": 1.0, **CONDITION_INPUT_DEFAULTS}


@dataclass
class ClosedLoopResult(RolloutResult):
    """A closed-loop rollout: plant states plus the controller's (see :class:`RolloutResult`).

    Attributes
    ----------
    W : ndarray (n, NW)
        The inputs of the run (references, disturbances, noise).
    loop : ClosedLoop
        The closed loop that produced it (for the state layout).
    """

    W: np.ndarray | None = None
    loop: "ClosedLoop | None" = None

    @cached_property
    def _euler(self) -> tuple[np.ndarray, np.ndarray]:
        return self.loop.euler_states(self.x)

    @property
    def q(self) -> np.ndarray:
        """Euler-root coordinates (n + 1, 6 + joints) as the controller measured them (before noise and
        sensors): on the free-flyer root the Euler view with continuous yaw and roll (module docstring);
        ``q_native``: the quaternion state."""
        return super().q

    @property
    def xc(self) -> np.ndarray:
        """Controller states (n + 1, n_controller); row k + 1 holds what was computed at step k and applied
        over [t_k, t_k+1] (held commands, the inputs ``u_app`` fed to the observers at the next update)."""
        nx = self.loop.plant.layout.nx
        return self.x[:, nx:nx + self.loop.cascade.n_state]

    @property
    def reference(self) -> np.ndarray:
        """Reference input at each state's time (n + 1, channels); the last row repeats."""
        W = self.W[:len(self.t)] if len(self.t) <= len(self.W) else self.W
        ref = W[:, self.loop.w_index["reference"]]
        return np.vstack([ref, ref[-1:]])[:len(self.t)]

    @property
    def attitude_reference(self) -> np.ndarray:
        """Pitch and roll references the position loop sent (n + 1, 2), rad."""
        return self.xc[:, self.loop.cascade.index["ref_att"]]

    @property
    def thrust_cmd(self) -> np.ndarray:
        """Rotor thrust commands held over each step (n + 1, rotors), N (before input noise)."""
        return self.xc[:, self.loop.cascade.index["hold_thrust"]]

    @property
    def arm_torque(self) -> np.ndarray:
        """Joint torque commands (n + 1, joints), N m."""
        return self.xc[:, self.loop.cascade.index["hold_torque"]]

    @property
    def observer(self) -> np.ndarray:
        """Observer states (n + 1, channels, 3): LADRC ``z1, z2, z3`` per channel (PID: integral, derivative, last y)."""
        return self.loop.cascade.observer(self.xc)

    @property
    def measured(self) -> np.ndarray:
        """What the controller read (n + 1, channels): row k + 1 at step k, after the sensors' latency and
        sample-and-hold (:mod:`uar_pin.sim.sensing`; row 0 the initial measurement), in continuous angles as
        :attr:`q`. Only with a sensor model
        (:attr:`ClosedLoop.sensing`); without one the controller reads ``q + measurement_noise``."""
        if self.loop.sensing is None:
            raise ValueError("this closed loop has no sensor model: the controller reads q + measurement_noise")
        return self.x[:, self.loop.sensor_index["seen"]]

    @property
    def saturation_fraction(self) -> float:
        """Fraction of attitude updates at which a limit acted: allocation, total thrust, joint torque or tilt."""
        updates = max(1, int(np.ceil((len(self.t) - 1) / self.loop.cascade.options.attitude_divider)))
        return float(self.x[-1, -1]) / updates


class ClosedLoop:
    """Cascade + plant of one robot, compiled once; gains and vehicle changes need no recompile.

    Parameters
    ----------
    robot : Robot
        Either root; the controller's nominal model (always taken on the Euler root) and (scaled by the
        inputs) the plant. On the free-flyer the controller measures the Euler view of the state, with
        continuous yaw and roll (module docstring).
    kind : str
        A registered controller kind (:data:`uar_pin.control.kinds.KIND_NAMES`).
    plant_options : PlantOptions, optional
    cascade_options : CascadeOptions, optional
        Its ``dt`` is taken from the plant options.
    sensing : Sensing, optional
        Sensor latency and rates (:mod:`uar_pin.sim.sensing`); None, or an ideal one: the controller reads the
        measurement at every step, at once (the closed loop is then exactly the one without).
    plant_robot : Robot, optional
        The true vehicle the plant is built on when it differs from ``robot`` in a fact the inputs cannot
        change (the motor lag of a conditions profile); the controller keeps ``robot``. Same counts and root.
    """

    def __init__(self, robot: Robot, kind: str = "ladrc", plant_options: PlantOptions | None = None,
                 cascade_options: CascadeOptions | None = None, sensing: Sensing | None = None,
                 plant_robot: Robot | None = None):
        if cascade_options is not None and cascade_options.kind != kind:
            raise ValueError(f"cascade_options.kind = {cascade_options.kind!r} but kind = {kind!r}: expected the same")
        if plant_robot is not None and (plant_robot.root, plant_robot.channels, plant_robot.rotors.count) != \
                (robot.root, robot.channels, robot.rotors.count):
            raise ValueError("plant_robot: expected the same root, channels and rotors as robot")
        self.plant = Plant.build(plant_robot or robot, plant_options)
        self.sensing = None if sensing is None or sensing.ideal else sensing
        if self.sensing is not None and self.sensing.n_channels != len(robot.channels):
            raise ValueError(f"sensing.n_channels = {sensing.n_channels}: expected {len(robot.channels)}")
        base = cascade_options or CascadeOptions(kind=kind)
        self.cascade = Cascade.build(controller_robot(robot), replace(base, kind=kind, dt=self.plant.options.dt))
        self.kind = kind
        self.dt = self.plant.options.dt
        nc = self.cascade.n_state
        L = self.plant.layout
        NX = L.nx                                                                   # noqa: N806
        self.w_index, self.nw, self.noise_index = input_layout(len(robot.channels), L.n_joints,
                                                               L.n_rotors if "thrust_scale" in L.input else 0)
        W_INDEX, NW, NOISE_INDEX = self.w_index, self.nw, self.noise_index         # noqa: N806
        N_PARAM = self.cascade.n_param                                              # noqa: N806
        ns = 0 if self.sensing is None else self.sensing.n_state
        self.sensor_index = {} if self.sensing is None else \
            {k: slice(NX + nc + s.start, NX + nc + s.stop) for k, s in self.sensing.layout[0].items()}
        # the coordinates of the Euler view that wrap at +-pi (yaw, roll), kept continuous (module docstring)
        E = L.euler                                                                 # noqa: N806
        self.unwrapped = () if L.root == "euler" else (E.q["psi"], E.q["phi"])
        self.unwrap_index = slice(NX + nc + ns, NX + nc + ns + len(self.unwrapped))
        self.nx = self.unwrap_index.stop + 1
        # one function per controller case (position + attitude update, attitude update, hold) calling the one
        # plant step (its ode a call at every stage: Plant.outlined_step); the compiled rollouts pick each step's
        # case from the step counter in C (uar_pin.sim.rollout's driver, the lanes' run_case), so the C code does the
        # controller work only at the steps where a loop runs, and holds a single copy of the plant's code; the MX
        # switch ``step`` is the same step as one CasADi function
        cases = []
        for k, case in enumerate(self.cascade.cases):
            x, w, p = ca.MX.sym("x", self.nx), ca.MX.sym("w", NW), ca.MX.sym("p", N_PARAM)
            xp, xc, xs, sat_count = x[0:NX], x[NX:NX + nc], x[NX + nc:NX + nc + ns], x[self.nx - 1]
            q_measured = self.euler_q(x)                          # Euler-root coordinates, continuous angles
            y = q_measured + w[W_INDEX["measurement_noise"]]
            if self.sensing is not None:                          # late and at the sensors' rates
                xs_next, y = self.sensing.step(xs, y)
            refs = ca.vertcat(w[W_INDEX["reference"]], w[W_INDEX["reference_rate"]], w[W_INDEX["reference_accel"]])
            xc_next, f_cmd, tau_arm, sat = case(xc, y, refs, w[W_INDEX["horizontal"]], p)
            noise = w[W_INDEX["input_noise"]]
            parts = {"thrust_cmd": f_cmd + ca.mtimes(ca.DM(self.cascade.allocator.B_pinv), noise[NOISE_INDEX["wrench"]]),
                     "arm_torque": tau_arm + noise[NOISE_INDEX["arm_torque"]]}
            parts.update({name: w[W_INDEX[name]] for name in ("tau_D", "wind", "payload_mass", "mass_scale",
                                                               "inertia_scale", "thrust_scale", "wind_velocity")
                          if name in L.input})
            u = ca.vertcat(*[parts[name] for name in sorted(L.input, key=lambda n: L.input[n].start)])
            sensors = [] if self.sensing is None else [xs_next]
            angles = [q_measured[i] for i in self.unwrapped]
            x_next = ca.vertcat(self.plant.outlined_step(xp, u), xc_next, *sensors, *angles, sat_count + sat)
            cases.append(ca.Function(f"closed_loop_{kind}_case{k}", [x, w, p], [x_next]))
        self.cases = tuple(cases)
        switch = ca.Function.conditional(f"closed_loop_{kind}_switch", cases[:2], cases[2])
        xm, wm, pm = ca.MX.sym("x", self.nx), ca.MX.sym("w", NW), ca.MX.sym("p", N_PARAM)
        which = self.cascade.case_index(xm[NX + self.cascade.index["counter"].start])
        self.step = ca.Function(f"closed_loop_{kind}_step", [xm, wm, pm], [switch(which, xm, wm, pm)],
                                ["x", "w", "p"], ["x_next"])
        self.case_of = ca.Function(f"closed_loop_{kind}_case_of", [xm], [which])
        in_bounds = ca.Function("closed_loop_in_bounds", [xm], [self.plant.in_bounds(xm[:NX])])
        name = f"uar_closed_loop_{kind}" if L.root == "euler" else f"uar_closed_loop_{kind}_freeflyer"
        if self.sensing is not None or plant_options is not None and plant_options.conditions:
            name += "_conditions"
        self.engine = CompiledRollout(self.step, in_bounds, name, cases=self.cases, case_of=self.case_of)

    def euler_q(self, x):
        """The Euler-root coordinates ``[x, y, z, psi, theta, phi, joints]`` the controller measures in the
        closed-loop state ``x`` (nx; CasADi), before noise: on the Euler root the plant's q; on the free-flyer
        its Euler view with yaw and roll brought next to the last measured ones (module docstring)."""
        L = self.plant.layout
        xp = x[0:L.nx]
        if L.root == "euler":
            return xp[L.state["q"]]
        q = self.plant.euler(xp)[0]
        near = dict(zip(self.unwrapped, range(self.unwrap_index.start, self.unwrap_index.stop)))
        return ca.vertcat(*[unwrap_near(q[i], x[near[i]]) if i in near else q[i] for i in range(q.shape[0])])

    def euler_states(self, X) -> tuple[np.ndarray, np.ndarray]:
        """``(q (n, 6 + joints), v (n, 6 + joints))`` of closed-loop states ``X`` (n, nx): :meth:`euler_q` (the
        same doubles) and the Euler rates (:meth:`uar_pin.sim.plant.Plant.euler_states`)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[0] == 0:                                   # a rollout whose initial state was already bad
            n = self.plant.layout.nv
            return np.zeros((0, n)), np.zeros((0, n))
        q, v = self.plant.euler_states(X[:, :self.plant.layout.nx])
        for i, col in zip(self.unwrapped, range(self.unwrap_index.start, self.unwrap_index.stop)):
            q[:, i] = unwrap_near(q[:, i], X[:, col], np.floor)
        return q, v

    def inputs(self, n_steps: int, **signals) -> np.ndarray:
        """Input array (n_steps, nw) from named signals (``self.w_index``); others take :data:`W_DEFAULTS` or 0."""
        return input_array(n_steps, self.w_index, {k: v for k, v in W_DEFAULTS.items() if k in self.w_index},
                           signals)

    def initial_state(self, gains: CascadeGains, q0=None, payload_mass: float = 0.0,
                      mass_scale: float = 1.0) -> np.ndarray:
        """At rest at ``q0`` (default: the hover start, :func:`uar_pin.sim.plant.hover_pose`), rotors at hover
        thrust, controller initialised.

        ``q0`` is an Euler-root pose ``[x, y, z (m), psi, theta, phi, joints (rad)]`` on either root (the
        free-flyer state is made from it, :meth:`uar_pin.sim.plant.Plant.state`); there the continuous yaw and
        roll start at ``q0``'s (its view's, whole turns added: a yaw of 190 deg starts at 190 deg).
        """
        L = self.plant.layout
        xp = self.plant.hover_state(payload_mass=payload_mass, mass_scale=mass_scale)
        if L.root == "euler":
            if q0 is not None:
                xp[L.state["q"]] = q0
            y0 = xp[L.state["q"]]
        else:
            if q0 is not None:
                xp = self.plant.state(q0, thrust=xp[L.state["thrust"]])
            y0 = self.plant.euler_states(xp)[0][0]
            if q0 is not None:
                for i in self.unwrapped:
                    y0[i] = unwrap_near(y0[i], float(q0[i]), np.floor)
        xc = self.cascade.initial_state(y0, gains)
        xs = [] if self.sensing is None else [self.sensing.initial_state(y0)]
        return np.concatenate([xp, xc, *xs, y0[list(self.unwrapped)], [0.0]])

    def parameters(self, gains: CascadeGains) -> np.ndarray:
        """The parameter vector of a gain set (passed once per rollout)."""
        return self.cascade.parameters(gains)

    def run(self, x0: np.ndarray, W: np.ndarray, gains: CascadeGains, t0: float = 0.0) -> ClosedLoopResult:
        """One closed-loop rollout from ``x0`` under inputs ``W`` (n, NW) with ``gains``."""
        W = np.asarray(W, dtype=float)
        X, bad = self.engine.run(x0, W, self.parameters(gains))
        return make_result(X, bad, t0, self.dt, cls=ClosedLoopResult, W=W, loop=self, layout=self.plant.layout,
                           euler_view=self.plant.euler_states)

    def run_batch(self, X0: np.ndarray, W: np.ndarray, P: np.ndarray, t0: float = 0.0,
                  workers: int | None = None, dtype=np.float64) -> list[ClosedLoopResult]:
        """Many closed-loop rollouts on all cores (or ``workers`` threads, for this call only): ``X0`` (b, nx),
        ``W`` (b, n, NW), parameters ``P`` (b, N_PARAM); lane-parallel (:mod:`uar_pin.sim.lanes`), in ``dtype``
        (``float32``: single-precision states, :meth:`CompiledRollout.run_batch`)."""
        W = np.asarray(W, dtype=float)
        X, bad = self.engine.run_batch(X0, W, P, workers=workers, dtype=dtype)
        return [make_result(X[i], bad[i], t0, self.dt, cls=ClosedLoopResult, W=W[i], loop=self, layout=self.plant.layout,
                            euler_view=self.plant.euler_states) for i in range(X.shape[0])]

    @property
    def channels(self) -> tuple[str, ...]:
        return self.plant.robot.channels
